//! `graspmap bench`: speed figures measured in-process (warm-up, then the median of batches).
//! Kept in the binary rather than criterion so CI does not build a benchmark framework.

use crate::error::Result;
use crate::execute::{ObjectError, TrialSpec};
use crate::math::Pose;
use crate::model::{HandModel, Models, ObjectModel};
use crate::sim::demo::{run_close, Placement};
use crate::trial::{Params, SharedReference};
use crate::vf::{compare, decompose, Contact, ContactSet, FingerContacts};
use std::path::Path;
use std::time::Instant;

/// Deterministic pseudo-random numbers in [-1, 1) (SplitMix64), for benchmark inputs.
fn rng(seed: &mut u64) -> f64 {
    crate::math::splitmix_unit(seed) * 2.0 - 1.0
}

/// A 6-finger contact set with `n` contacts spread over the fingers.
pub fn random_contact_set(n: usize, seed: u64) -> ContactSet {
    let mut s = seed;
    let names = ["palm", "thumb", "index", "middle", "ring", "little"];
    let mut fingers: Vec<FingerContacts> = names
        .iter()
        .map(|n| FingerContacts {
            finger: n.to_string(),
            contacts: vec![],
        })
        .collect();
    for i in 0..n {
        let c = Contact {
            position: [rng(&mut s) * 0.05, rng(&mut s) * 0.05, rng(&mut s) * 0.05],
            normal: [rng(&mut s), rng(&mut s), rng(&mut s) + 1.5],
            force: Some(1.0 + rng(&mut s).abs() * 5.0),
        };
        fingers[i % 6].contacts.push(c);
    }
    ContactSet {
        version: 1,
        frame: "object".into(),
        fingers,
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// What a hand's step cost grows with (docs/performance.md): its multibody DoF (the root's 6 and
/// one per moving joint) and its colliders.
pub fn hand_size(hand: &HandModel) -> (usize, usize) {
    let t = &hand.tree;
    let joints = t.joints.iter().filter(|j| j.is_movable()).count();
    let colliders = t.links.iter().map(|l| l.collisions.len()).sum();
    (6 + joints, colliders)
}

/// Times `f` in `batches` batches of `per_batch` calls after a warm-up; returns seconds per call.
pub fn time_per_call(batches: usize, per_batch: usize, mut f: impl FnMut()) -> f64 {
    for _ in 0..per_batch.max(1) {
        f();
    }
    let mut v = Vec::with_capacity(batches);
    for _ in 0..batches {
        let t = Instant::now();
        for _ in 0..per_batch {
            f();
        }
        v.push(t.elapsed().as_secs_f64() / per_batch as f64);
    }
    median(v)
}

/// Runs the benchmarks and prints their figures.
pub fn run(hands_dir: &Path, objects_dir: &Path, params: &Params) -> Result<()> {
    let a = random_contact_set(20, 1);
    let b = random_contact_set(20, 2);
    let hb = decompose(&b).map_err(|e| crate::Error::encode("the benchmark contact set", e))?;
    let per = time_per_call(20, 2000, || {
        let d = decompose(std::hint::black_box(&a)).expect("valid set");
        std::hint::black_box(compare(&d, &hb));
    });
    println!("vf: 6 fingers, 20 contacts, 203 partitions + matching: {:.2} µs per evaluation (target < 20 µs)", per * 1e6);
    let cyl = ObjectModel::load(&objects_dir.join("large_cylinder.urdf"))?;
    let table = vec![(
        ObjectModel::load(&objects_dir.join("table.urdf"))?,
        Pose::IDENTITY,
    )];
    for (h, p) in [("barrett", "wrap"), ("karlsruhe", "power")] {
        let hand = HandModel::load(&hands_dir.join(h))?;
        let params = params.sim;
        let mut steps = 0u64;
        let mut sim_s = 0.0;
        let per = time_per_call(5, 3, || {
            let r = run_close(&hand, p, &cyl, &table, Placement::Side, 0.002, &params)
                .expect("close runs");
            sim_s = params.settle_s + r.outcome.duration_s;
            steps = (sim_s / params.dt).round() as u64;
        });
        println!(
            "close: {h} '{p}' on the can: {:.1} ms per close ({steps} steps, {sim_s:.2} s simulated), {:.0} steps/s, {:.1} closes/s",
            per * 1e3,
            steps as f64 / per,
            1.0 / per
        );
    }
    // Vision: one query against a 100 000-sample database (random descriptors of the real size).
    {
        let dim = crate::vision::hog::HogParams::default().len(48, 48);
        let mut s = 3u64;
        let feats: Vec<f32> = (0..100_000 * dim)
            .map(|_| rng(&mut s).abs() as f32)
            .collect();
        let t0 = Instant::now();
        let lsh = crate::vision::knn::Lsh::build(&feats, dim, 16, 8, 7);
        let build_s = t0.elapsed().as_secs_f64();
        let q: Vec<f32> = feats[5 * dim..6 * dim].iter().map(|v| v + 0.01).collect();
        let exact = time_per_call(5, 2, || {
            std::hint::black_box(crate::vision::knn::knn_exact(&feats, dim, &q, 5));
        });
        let approx = time_per_call(5, 20, || {
            std::hint::black_box(lsh.query(&feats, &q, 5));
        });
        println!("vision: 100 000 x {dim} database: LSH build {build_s:.1} s; query exact {:.2} ms, LSH {:.3} ms (target < 5 ms)", exact * 1e3, approx * 1e3);
    }
    // Full trials through the trial door (approach + close + hold, perfect data, human
    // reference made once per scene), and the logging cost against the trial cost.
    let scenes_dir = objects_dir
        .parent()
        .unwrap_or(Path::new("."))
        .join("scenes");
    let hands = ["barrett".to_string(), "karlsruhe".to_string()];
    let scenes = ["large_diameter".to_string(), "pinch".to_string()];
    let models = Models::load(hands_dir, &scenes_dir, &hands, &scenes)?;
    // The human references, timed once per scene (a sweep makes one per scene and setting) and
    // shared by both hands' trials below.
    let mut refs: Vec<SharedReference> = Vec::with_capacity(scenes.len());
    let (dof, colliders) = hand_size(&models.human);
    for sc in &scenes {
        let mut r = None;
        let per = time_per_call(2, 1, || {
            r = Some(crate::trial::reference(&models, sc, params))
        });
        let r = r.expect("ran")?;
        println!("human reference: {sc}: {:.1} ms ({} steps; {dof} DoF, {colliders} colliders, {} contacts at the end of closing) (target < 40 ms)", per * 1e3, r.trial.steps, r.trial.contacts.len());
        refs.push(Ok(std::sync::Arc::new(r)));
    }
    for h in &hands {
        for (sc, r) in scenes.iter().zip(&refs) {
            let spec = TrialSpec::single(h, sc, ObjectError::NONE, 0, true);
            let mut out = None;
            let mut clock = crate::sim::PhaseClock::default();
            let mut timed = 0u32;
            let per = time_per_call(5, 2, || {
                let o = crate::trial::run_against(&models, &spec, params, r);
                if let Ok(Some(c)) = o.as_ref().map(|o| o.clock.as_ref()) {
                    clock.add(c);
                    timed += 1;
                }
                out = Some(o);
            });
            let o = out.expect("ran")?;
            let steps = o.trial.as_ref().map(|t| t.steps).unwrap_or(0);
            // Issue «Speed»: 20 ms per Barrett trial, 40 ms per Karlsruhe trial.
            let target_ms = if h == "barrett" { 20 } else { 40 };
            let (dof, colliders) = hand_size(models.hand(h)?);
            let contacts = o.trial.as_ref().map(|t| t.contacts.len()).unwrap_or(0);
            println!("trial: {h} {sc}: {:.1} ms per trial ({steps} steps; {dof} DoF, {colliders} colliders, {contacts} contacts at the end of closing), {:.0} steps/s, {:.1} trials/s (target < {target_ms} ms for {h})", per * 1e3, steps as f64 / per, 1.0 / per);
            let runs = f64::from(timed.max(1));
            let phases: Vec<String> = crate::sim::Phase::ALL
                .iter()
                .map(|&p| {
                    let i = p as usize;
                    let n = clock.steps[i] as f64 / runs;
                    let ms = clock.wall_s[i] * 1e3 / runs;
                    let skip = clock.skipped[i] as f64 / runs;
                    format!(
                        "{} {n:.0} steps{} {ms:.1} ms ({:.0} µs/step)",
                        p.name(),
                        if skip > 0.0 {
                            format!(" (+{skip:.0} skipped)")
                        } else {
                            String::new()
                        },
                        if n > 0.0 { ms * 1e3 / n } else { 0.0 }
                    )
                })
                .collect();
            println!("  phases: {}", phases.join(", "));
            if h == "barrett" && sc == "large_diameter" {
                let meta = crate::log::LogMeta::default();
                let mut size = 0;
                let log_s = time_per_call(5, 4, || {
                    size = crate::log::write(&o, &models, &meta)
                        .map(|b| b.len())
                        .unwrap_or(0)
                });
                println!("log: one trial's MCAP ({:.0} KB) in {:.1} ms = {:.1} % of the {:.1} ms trial (target < 15 %)", size as f64 / 1e3, log_s * 1e3, 100.0 * log_s / per, per * 1e3);
                // Pictures: read the log, load its models, draw the report's strip.
                let bytes = crate::log::write(&o, &models, &meta)?;
                let path = Path::new("bench.mcap");
                let (mut read_s, mut frames) = (0.0, 0);
                let draw_s = time_per_call(3, 2, || {
                    let t0 = Instant::now();
                    let Ok(t) = crate::log::read::parse_log(&bytes, path)
                        .and_then(|l| crate::render::LoggedTrial::from_log(&l))
                    else {
                        return;
                    };
                    read_s = t0.elapsed().as_secs_f64();
                    let k = t.key_frames();
                    frames = k.len();
                    let (w, h) = crate::sweep::html::STRIP_FRAME;
                    let _ = crate::render::strip(&t, &k, w, h).png();
                    let _ = t.comparison(w, h);
                });
                println!("render: the report's strip of one trial ({frames} key frames + comparison, {}x{} px each) in {:.1} ms, of which reading the log and its models {:.1} ms; 84 trials ≈ {:.1} s of one core", crate::sweep::html::STRIP_FRAME.0, crate::sweep::html::STRIP_FRAME.1, draw_s * 1e3, read_s * 1e3, 84.0 * draw_s);
            }
        }
    }
    Ok(())
}
