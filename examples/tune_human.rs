// Places a human reference palm (development aid, not part of the harness): a grid of palm
// offsets (palm frame, m) around the scene's `human_palm_in_object`, each run at dt, dt/2, dt/4
// and 2x iterations (each at the hand–hand margins MARGINS) and scored by hands/human/references.json (required link groups, forbidden
// links, least force), by whether the links and VF count stay the same at every setting, and by
// whether its VFs stay within 3 mm / 5° of the first setting's (`graspmap converge`'s
// "Human references" table).
//   XS=.. YS=.. ZS=.. cargo run --release --example tune_human SCENE
use graspmap::execute::references::References;
use graspmap::execute::run_human_reference;
use graspmap::math::{Pose, Vec3};
use graspmap::model::{HandModel, Scene};
use graspmap::sim::SimParams;
use std::collections::BTreeSet;
use std::path::Path;

fn list(var: &str, dflt: &str) -> Vec<f32> {
    std::env::var(var)
        .unwrap_or(dflt.into())
        .split(',')
        .map(|s| s.parse().unwrap())
        .collect()
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let human = HandModel::load(Path::new("hands/human")).unwrap();
    let scene0 = Scene::load(Path::new(&format!("scenes/{}.json", a[1]))).unwrap();
    let refs = References::load(Path::new("hands/human/references.json")).unwrap();
    let req = refs
        .of(scene0.grasp)
        .expect("the grasp has requirements")
        .clone();
    let base = SimParams::default();
    let mut half = base;
    half.dt /= 2.0;
    let mut quarter = base;
    quarter.dt /= 4.0;
    let mut iters = base;
    iters.solver_iterations *= 2;
    let n_set: usize = std::env::var("SETTINGS")
        .map(|v| v.parse().unwrap())
        .unwrap_or(4);
    // Each setting at every hand–hand speculative margin (MARGINS, m): the margin changes only
    // the solver's constraint order, so a reference that needs one of them is on a knife edge.
    let settings = [base, half, quarter, iters];
    let all: Vec<SimParams> = list("MARGINS", "0.004,0.02")
        .into_iter()
        .flat_map(|m| {
            settings[..n_set].iter().map(move |s| SimParams {
                self_contact_margin_m: m,
                ..*s
            })
        })
        .collect();
    let mut results = vec![];
    for &x in &list("XS", "0") {
        for &y in &list("YS", "0") {
            for &z in &list("ZS", "0") {
                let mut sc = scene0.clone();
                sc.object_t_palm =
                    scene0.object_t_palm * Pose::from_translation(Vec3::new(x, y, z));
                let mut score = 0i32;
                let mut seen: Vec<(BTreeSet<String>, usize)> = vec![];
                let mut notes = String::new();
                let mut base_dec: Option<graspmap::vf::VfDecomposition> = None;
                let (mut drift_mm, mut drift_deg) = (0.0f64, 0.0f64);
                for sim in &all {
                    let Ok(t) = run_human_reference(&human, &sc, sim) else {
                        score -= 100;
                        continue;
                    };
                    if t.physics.start_penetration_m > 0.0005 {
                        score -= 100;
                    }
                    let links: BTreeSet<String> = t
                        .contacts
                        .iter()
                        .filter(|c| c.force_n > 0.0)
                        .map(|c| c.link.clone())
                        .collect();
                    let unmet = req.unmet(&t);
                    let met = req.require.len() - unmet.groups.len();
                    score += 2 * met as i32
                        - 3 * unmet.violations.len() as i32
                        - 2 * t.close.timed_out as i32;
                    let dec = graspmap::vf::decompose(&t.contact_set).ok();
                    let vfs = dec.as_ref().map(|d| d.vfs.len()).unwrap_or(0);
                    let parts: Vec<String> = dec
                        .iter()
                        .flat_map(|d| d.vfs.iter().map(|v| v.fingers.join("+")))
                        .collect();
                    if !seen.is_empty() && seen[0] != (links.clone(), vfs) {
                        score -= 4;
                    }
                    match (&base_dec, &dec) {
                        (None, Some(d)) => base_dec = Some(d.clone()),
                        (Some(b), Some(d)) => {
                            let c = graspmap::vf::compare(d, b);
                            drift_mm = drift_mm.max(c.position_error_mm.unwrap_or(f64::INFINITY));
                            drift_deg =
                                drift_deg.max(c.orientation_error_deg.unwrap_or(f64::INFINITY));
                        }
                        _ => {}
                    }
                    notes += &format!(
                        " | {}/{} missing {:?} {:?} vf{} {:?} pen{:.1}{}",
                        met,
                        req.require.len(),
                        unmet.groups,
                        unmet.violations,
                        vfs,
                        parts,
                        t.physics.start_penetration_m * 1e3,
                        if t.close.timed_out {
                            " TO".to_string()
                        } else {
                            format!(" {:.2}s", t.close.duration_s)
                        }
                    );
                    seen.push((links, vfs));
                }
                if drift_mm >= 3.0 || drift_deg >= 5.0 {
                    score -= 4;
                }
                notes += &format!(" | VF drift {drift_mm:.1} mm / {drift_deg:.1} deg");
                let l: Vec<String> = seen
                    .first()
                    .map(|s| s.0.iter().cloned().collect())
                    .unwrap_or_default();
                results.push((score, x, y, z, notes, l.join(",")));
            }
        }
    }
    results.sort_by_key(|r| std::cmp::Reverse(r.0));
    for r in results.iter().take(10) {
        println!(
            "score {:3} offset [{:.4}, {:.4}, {:.4}]{}\n      {}",
            r.0, r.1, r.2, r.3, r.4, r.5
        );
    }
}
