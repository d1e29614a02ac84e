//! Sweeps: valid self-contained MCAP logs, byte-identical reports for 1 vs 2 threads and for
//! reruns, resume after an interruption, shard + merge = single run, and bad inputs.
use super::util::*;
use graspmap::sweep::{merge, run_sweep, Shard, SweepConfig, SweepSpec};
use std::path::{Path, PathBuf};

fn spec(hands: &[&str], scenes: &[&str], directions: usize) -> SweepSpec {
    let text = serde_json::json!({
        "version": 1, "name": "test", "hands": hands, "scenes": scenes,
        "include_no_error": true, "rho_m": [0.05], "directions": directions, "seed": 11, "hold_test": false
    })
    .to_string();
    SweepSpec::parse(&text, Path::new("test.json")).unwrap()
}

fn cfg(spec: SweepSpec, out: PathBuf, threads: usize, logs: bool) -> SweepConfig {
    SweepConfig {
        spec,
        hands_dir: repo().join("hands"),
        scenes_dir: repo().join("scenes"),
        out,
        threads,
        shard: None,
        resume: false,
        logs,
        progress: graspmap::sweep::run::Progress::Off,
    }
}

fn outputs(dir: &Path) -> (String, String) {
    (
        std::fs::read_to_string(dir.join("summary.json")).unwrap(),
        std::fs::read_to_string(dir.join("trials.csv")).unwrap(),
    )
}

#[test]
fn small_sweep_writes_valid_self_contained_mcap() {
    let d = setup("sweep_mcap");
    let s = spec(&["barrett", "karlsruhe"], &["small_diameter", "pinch"], 2);
    assert_eq!(s.trials().len(), 12, "2 hands x 2 scenes x 3 conditions");
    let o = run_sweep(&cfg(s, d.clone(), 2, true)).unwrap();
    assert_eq!((o.planned, o.ran, o.failed), (12, 12, 0));
    let logs: Vec<PathBuf> = std::fs::read_dir(d.join("logs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(logs.len(), 12);
    for p in logs {
        let bytes = std::fs::read(&p).unwrap();
        let summary = mcap::Summary::read(&bytes)
            .unwrap()
            .expect("summary section");
        let mut counts = std::collections::BTreeMap::new();
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            let schema = m
                .channel
                .schema
                .as_ref()
                .expect("every channel has a schema");
            let s: serde_json::Value = serde_json::from_slice(&schema.data).unwrap();
            assert_eq!(
                s["type"],
                "object",
                "{}: schema {}",
                p.display(),
                schema.name
            );
            let _: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
            *counts.entry(m.channel.topic.clone()).or_insert(0usize) += 1;
        }
        for one in ["/trial", "/vf", "/contacts"] {
            assert_eq!(counts.get(one), Some(&1), "{}: {one}", p.display());
        }
        assert!(
            counts["/joint_states"] > 50
                && counts["/joint_states"] == counts["/tactile/palm"]
                && counts["/joint_states"] == counts["/wrist"],
            "{}: {counts:?}",
            p.display()
        );
        assert!(
            counts["/tf"] > counts["/joint_states"]
                && counts["/scene"] == 2
                && counts["/events"] >= 1
        );
        let names: Vec<String> = summary
            .attachment_indexes
            .iter()
            .map(|a| a.name.clone())
            .collect();
        for want in ["hands/human/human.urdf", "hands/human/hand.json"] {
            assert!(
                names.iter().any(|n| n == want),
                "{}: no attachment {want}: {names:?}",
                p.display()
            );
        }
        assert!(
            names.iter().any(|n| n.starts_with("scenes/"))
                && names.iter().any(|n| n.starts_with("objects/table"))
        );
        let md = summary
            .metadata_indexes
            .iter()
            .find(|m| m.name == "graspmap")
            .expect("graspmap metadata");
        let md = mcap::read::metadata(&bytes, md).unwrap();
        assert_eq!(md.metadata["rapier_version"], graspmap::log::RAPIER_VERSION);
        assert!(md.metadata.contains_key("sweep_spec") && md.metadata.contains_key("trial_seed"));
    }
}

#[test]
fn reports_are_identical_for_1_and_2_threads_and_reruns() {
    let s = spec(&["barrett"], &["small_diameter", "pinch"], 2);
    let (a, b, c) = (setup("sweep_t1"), setup("sweep_t2"), setup("sweep_t2b"));
    run_sweep(&cfg(s.clone(), a.clone(), 1, false)).unwrap();
    run_sweep(&cfg(s.clone(), b.clone(), 2, false)).unwrap();
    run_sweep(&cfg(s, c.clone(), 2, false)).unwrap();
    assert_eq!(outputs(&a), outputs(&b), "1 vs 2 threads");
    assert_eq!(outputs(&b), outputs(&c), "two runs");
    assert_eq!(
        std::fs::read(a.join("errors.svg")).unwrap(),
        std::fs::read(b.join("errors.svg")).unwrap()
    );
}

#[test]
fn killed_then_resumed_sweep_equals_an_uninterrupted_one() {
    let s = spec(&["barrett"], &["small_diameter", "pinch"], 2);
    let (full, cut) = (setup("sweep_full"), setup("sweep_cut"));
    run_sweep(&cfg(s.clone(), full.clone(), 2, false)).unwrap();
    run_sweep(&cfg(s.clone(), cut.clone(), 2, false)).unwrap();
    // Simulate a kill: two finished records gone, a half-written temp file left, no report.
    let mut recs: Vec<PathBuf> = std::fs::read_dir(cut.join("trials"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    recs.sort();
    for r in &recs[..2] {
        std::fs::remove_file(r).unwrap();
    }
    std::fs::write(cut.join("trials").join("x.json.tmp"), "{ half").unwrap();
    for f in ["summary.json", "trials.csv"] {
        std::fs::remove_file(cut.join(f)).unwrap();
    }
    let mut c = cfg(s, cut.clone(), 2, false);
    c.resume = true;
    let o = run_sweep(&c).unwrap();
    assert_eq!(
        (o.ran, o.skipped),
        (2, 4),
        "only the missing trials run again"
    );
    assert_eq!(outputs(&full), outputs(&cut));
}

#[test]
fn shards_merged_equal_a_single_run() {
    let s = spec(&["barrett"], &["small_diameter", "pinch"], 2);
    let (single, s1, s2, merged) = (
        setup("sweep_single"),
        setup("sweep_s1"),
        setup("sweep_s2"),
        setup("sweep_merged"),
    );
    run_sweep(&cfg(s.clone(), single.clone(), 2, false)).unwrap();
    for (k, d) in [(1, &s1), (2, &s2)] {
        let mut c = cfg(s.clone(), d.clone(), 1, false);
        c.shard = Some(Shard { k, n: 2 });
        let o = run_sweep(&c).unwrap();
        assert_eq!(o.planned, 3);
    }
    // Merging one shard alone is refused: trials are missing.
    let e = merge(std::slice::from_ref(&s1), &merged)
        .unwrap_err()
        .to_string();
    assert!(e.contains("is in no shard"), "{e}");
    merge(&[s1, s2], &merged).unwrap();
    assert_eq!(outputs(&single), outputs(&merged));
}

#[test]
fn seeds_depend_on_the_trial_identity_only() {
    let a = spec(&["barrett", "karlsruhe"], &["pinch"], 6).trials();
    let b = spec(&["karlsruhe", "barrett"], &["pinch"], 6).trials();
    for t in &a {
        let u = b.iter().find(|u| u.id == t.id).unwrap();
        assert_eq!(t.seed, u.seed, "{}", t.id);
    }
    let mut seeds: Vec<u64> = a.iter().map(|t| t.seed).collect();
    seeds.sort();
    seeds.dedup();
    assert_eq!(seeds.len(), a.len(), "distinct seeds");
    assert_eq!(Shard::parse("2/8"), Ok(Shard { k: 2, n: 8 }));
    assert!(Shard::parse("9/8").is_err() && Shard::parse("x").is_err());
}

#[test]
fn bad_sweep_inputs_give_clear_errors_and_leave_no_finished_trials() {
    let d = setup("sweep_bad");
    for (text, want) in [
        (
            r#"{"version": 2, "name": "x", "hands": ["barrett"], "scenes": ["pinch"]}"#,
            "unsupported version 2",
        ),
        (
            r#"{"version": 1, "name": "x", "hands": ["barrett"], "scenes": ["pinch"], "colour": 1}"#,
            "unknown field `colour`",
        ),
        (
            r#"{"version": 1, "name": "x", "hands": [], "scenes": ["pinch"]}"#,
            "at least one hand",
        ),
        (
            r#"{"version": 1, "name": "x", "hands": ["barrett"], "scenes": ["pinch"], "rho_m": [-1]}"#,
            "rho_m[0]: must be in [0, 1] m",
        ),
    ] {
        let p = write(&d, "bad.json", text);
        let e = SweepSpec::load(&p).unwrap_err().to_string();
        assert!(e.contains("bad.json") && e.contains(want), "{e}");
    }
    let out = d.join("out_unknown_hand");
    let e = run_sweep(&cfg(
        spec(&["shadow"], &["pinch"], 1),
        out.clone(),
        1,
        false,
    ))
    .unwrap_err()
    .to_string();
    assert!(e.contains("unknown hand 'shadow'"), "{e}");
    assert!(
        !out.join("trials").exists(),
        "nothing written for a bad configuration"
    );
    let e = run_sweep(&cfg(
        spec(&["barrett"], &["no_such_scene"], 1),
        d.join("o2"),
        1,
        false,
    ))
    .unwrap_err()
    .to_string();
    assert!(e.contains("unknown scene 'no_such_scene'"), "{e}");
    // Unwritable output: a file where the folder should be.
    let file = write(&d, "not_a_dir", "x");
    let e = run_sweep(&cfg(
        spec(&["barrett"], &["pinch"], 1),
        file.clone(),
        1,
        false,
    ))
    .unwrap_err()
    .to_string();
    assert!(e.contains("not_a_dir"), "{e}");
}

#[test]
fn rapier_version_constant_matches_the_lockfile() {
    let lock = std::fs::read_to_string(repo().join("Cargo.lock")).unwrap();
    let want = format!(
        "name = \"rapier3d\"\nversion = \"{}\"",
        graspmap::log::RAPIER_VERSION
    );
    assert!(lock.contains(&want), "update graspmap::log::RAPIER_VERSION");
}

/// Issue «Physically faithful grasps» #11: misses were "ok" and rows averaged a subset while
/// counting all. Now every row says scored/total, misses, drops and failures, and every figure
/// slot says how many trials it averages (an empty one is marked, never a blank).
#[test]
fn the_report_counts_what_it_averages() {
    let d = setup("report_counts");
    let text = serde_json::json!({
        "version": 1, "name": "counts", "hands": ["karlsruhe"], "scenes": ["pinch"],
        "include_no_error": true, "rho_m": [0.05], "directions": 2, "hold_test": true
    })
    .to_string();
    let spec = SweepSpec::parse(&text, Path::new("counts.json")).unwrap();
    run_sweep(&cfg(spec, d.clone(), 2, false)).unwrap();
    let csv = std::fs::read_to_string(d.join("trials.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<String>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    let outcome = col("outcome");
    let missed = rows.iter().filter(|r| r[outcome] == "missed").count();
    let scored = rows
        .iter()
        .filter(|r| !r[col("position_error_mm")].is_empty())
        .count();
    for r in &rows {
        let no_contact = r[col("flags")].contains("no_contact");
        if r[outcome] != "arm_limit" {
            assert_eq!(
                no_contact,
                r[outcome] == "missed" || r[outcome] == "pushed_away",
                "{r:?}"
            );
        }
        // Only a miss never touched the object; every other trial names the link that did first.
        assert_eq!(
            r[col("first_object_link")].is_empty(),
            r[outcome] == "missed",
            "{r:?}"
        );
        // The wrist sensor feels at least the hand's own inertia as the approach speeds up
        // (1.4 kg × 1.5 m/s²), measured every step.
        let felt: f64 = r[col("approach_wrist_departure_n")].parse().unwrap();
        assert!(felt > 1.5, "{r:?}");
        // A push is a touch: the hand exerted force on the object before losing it.
        if r[outcome] == "pushed_away" {
            let f: f64 = r[col("peak_object_force_n")].parse().unwrap();
            assert!(f > 0.0, "{r:?}");
        }
    }
    let md = std::fs::read_to_string(d.join("report.md")).unwrap();
    assert!(
        md.contains("configuration ") && md.contains("![VF errors](errors.svg)"),
        "{md}"
    );
    assert!(
        md.contains("| scored/trials | missed | pushed away | dropped | arm limit | failed |"),
        "{md}"
    );
    // The report ends with the physical-faithfulness audit of the same records.
    assert!(
        md.contains("## Physical faithfulness")
            && md.contains("| held the 10 cm lift | 1 (perfect data) |"),
        "{md}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
    let total_scored: u64 = summary["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            assert_eq!(r["scored"], r["position_error_mm"]["n"], "{r}");
            r["scored"].as_u64().unwrap()
        })
        .sum();
    assert_eq!(total_scored as usize, scored);
    let total_missed: usize = summary["outcomes"]["missed"].as_u64().unwrap_or(0) as usize;
    assert_eq!(total_missed, missed);
    // Each row counts the trials that shoved the object 10 mm or more before closing, as
    // trials.csv gives their shifts; a record made to have shoved is counted in its row.
    for r in summary["rows"].as_array().unwrap() {
        let shoved = rows
            .iter()
            .filter(|t| t[col("condition")] == r["condition"].as_str().unwrap())
            .filter(|t| {
                t[col("object_shift_before_close_mm")]
                    .parse::<f64>()
                    .unwrap()
                    >= 10.0
            })
            .count();
        assert_eq!(r["shoved_before_close"], shoved, "{r}");
    }
    assert!(
        md.contains("| failed | shoved before closing | position error (mm) |"),
        "{md}"
    );
    let mut records = graspmap::sweep::compare::read_records(&d).unwrap();
    let before = graspmap::sweep::report::summarize(&records);
    let r = (records.iter_mut())
        .find(|r| r.plan.class == "rho50mm" && !r.shoved_before_close())
        .unwrap();
    r.object_shift_before_close_m = 0.0234;
    let after = graspmap::sweep::report::summarize(&records);
    let row = |rows: &[graspmap::sweep::report::SummaryRow]| {
        rows.iter()
            .find(|r| r.condition == "rho50mm")
            .unwrap()
            .shoved_before_close
    };
    assert_eq!(row(&after), row(&before) + 1);
    // The rho row of the figure names n/total for its slot.
    let rho = summary["rows"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["condition"] == "rho50mm")
        .unwrap();
    let label = format!("{}/{}", rho["scored"], rho["trials"]);
    let svg: String = std::fs::read_to_string(d.join("errors.svg"))
        .unwrap()
        .split_whitespace()
        .collect();
    assert!(svg.contains(&format!(">{label}<")), "figure lacks {label}");
}

/// Repeats are copies of a deterministic trial unless `repeat_jitter` perturbs the believed
/// pose of repeats 1, 2, …: repeat 0 stays the condition itself, the others differ from it and
/// from each other within the jitter, drawn from the seed (the same spec, the same draws).
#[test]
fn repeat_jitter_perturbs_later_repeats_within_bounds_and_reaches_the_trial() {
    let parse = |jitter: serde_json::Value| {
        let text = serde_json::json!({
            "version": 1, "name": "jit", "hands": ["barrett"], "scenes": ["pinch"],
            "include_no_error": true, "rho_m": [0.05], "directions": 1, "seed": 5,
            "repeats": 3, "repeat_jitter": jitter, "hold_test": false
        })
        .to_string();
        SweepSpec::parse(&text, Path::new("jit.json")).unwrap()
    };
    let plain = parse(serde_json::json!({})).trials();
    assert!(plain
        .chunks(3)
        .all(|c| c.iter().all(|t| t.object_error == c[0].object_error)));
    let s = parse(serde_json::json!({"position_m": 0.001, "yaw_deg": 0.5}));
    let t = s.trials();
    assert_eq!(t, s.trials(), "the draws come from the seed");
    assert_eq!(t.len(), 6);
    for (c, p) in t.chunks(3).zip(plain.chunks(3)) {
        assert_eq!(
            c[0].object_error, p[0].object_error,
            "repeat 0 is the condition"
        );
        let xy = |e: &graspmap::execute::ObjectError| {
            (e.rho_m * e.beta_rad.cos(), e.rho_m * e.beta_rad.sin())
        };
        let (x0, y0) = xy(&p[0].object_error);
        for r in &c[1..] {
            let (x, y) = xy(&r.object_error);
            let d = (x - x0).hypot(y - y0);
            let dyaw = (r.object_error.yaw_rad - p[0].object_error.yaw_rad).to_degrees();
            assert!(d > 0.0 && d <= 0.001 + 1e-12, "{d}");
            assert!(dyaw.abs() <= 0.5 + 1e-9 && dyaw != 0.0, "{dyaw}");
        }
        assert_ne!(c[1].object_error, c[2].object_error);
    }
    // The jitter reaches the physics: a jittered perfect-data repeat ends elsewhere.
    let d = setup("sweep_jitter");
    let mut one = parse(serde_json::json!({"position_m": 0.002}));
    one.rho_m.clear();
    one.repeats = 2;
    run_sweep(&cfg(one, d.join("out"), 1, false)).unwrap();
    let mut recs = graspmap::sweep::compare::read_records(&d.join("out")).unwrap();
    recs.sort_by_key(|r| r.plan.repeat);
    assert_eq!(recs.len(), 2);
    assert_eq!(
        recs[0].plan.object_error,
        graspmap::execute::ObjectError::NONE
    );
    assert!(recs[1].plan.object_error.rho_m > 0.0);
    assert!(
        recs[0].position_error_mm != recs[1].position_error_mm || recs[0].steps != recs[1].steps,
        "{:?} vs {:?}",
        (recs[0].position_error_mm, recs[0].steps),
        (recs[1].position_error_mm, recs[1].steps)
    );
}

/// Every sweep shipped in sweeps/ loads, names hands and scenes that exist, and expands to
/// unique trial ids; the ensemble sweeps repeat every condition with its jitter.
#[test]
fn every_shipped_sweep_loads_and_expands() {
    let mut n = 0;
    for e in std::fs::read_dir(repo().join("sweeps")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().and_then(|x| x.to_str()) != Some("json") {
            continue;
        }
        let s = SweepSpec::load(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        for h in &s.hands {
            assert!(
                repo().join("hands").join(h).is_dir(),
                "{}: {h}",
                p.display()
            );
        }
        for sc in &s.scenes {
            let f = repo().join("scenes").join(format!("{sc}.json"));
            assert!(f.is_file(), "{}: {sc}", p.display());
        }
        let t = s.trials();
        assert!(!t.is_empty(), "{}", p.display());
        let mut ids: Vec<&str> = t.iter().map(|t| t.id.as_str()).collect();
        ids.sort_unstable();
        ids.dedup();
        assert_eq!(ids.len(), t.len(), "{}", p.display());
        if !s.repeat_jitter.is_none() {
            assert!(s.repeats >= 2, "{}", p.display());
            assert_eq!(t.len() % s.repeats as usize, 0);
        }
        n += 1;
    }
    assert!(n >= 6, "{n} sweeps");
    let e = SweepSpec::load(&repo().join("sweeps/ensemble_default.json")).unwrap();
    assert_eq!(e.trials().len(), 84 * 5);
}

/// SPEC §3 for the published experiment's perfect-data trials: each of the 12 holds and its
/// result survives halving the timestep (the audit's perfect-data row; Barrett Precision
/// Disc's F1 missed the lid's rim at dt only when it closed to 1.38 rad). Read from the committed
/// results/default/trials.csv, which `trial::default_results_regenerate_byte_identically` pins
/// to what the code computes (the checked default sweep runs each of them at dt and dt/2), so
/// the 12 trials are not simulated a second time here.
#[test]
fn every_perfect_data_result_survives_half_the_timestep() {
    let t = DefaultPerfectData::read();
    assert_eq!(t.rows.len(), 12);
    assert_eq!(
        t.rows.len(),
        SweepSpec::default_spec()
            .trials()
            .iter()
            .filter(|s| s.condition == "none")
            .count()
    );
    let bad: Vec<String> = t
        .rows
        .iter()
        .filter(|r| !(t.at(r, "half_dt_survives") == "true" && t.at(r, "held") == "true"))
        .map(|r| {
            let at = |n: &str| t.at(r, n);
            format!(
                "{}: {} {} {} mm at dt, {} {} {} mm at dt/2",
                at("id"),
                at("outcome"),
                at("fingers"),
                at("position_error_mm"),
                at("half_dt_outcome"),
                at("half_dt_fingers"),
                at("half_dt_position_error_mm")
            )
        })
        .collect();
    assert!(bad.is_empty(), "{bad:#?}");
}

/// SPEC §3: a result counts only if it survives halving the timestep. With `timestep_check`
/// every trial is run again at dt/2; its record keeps what that run came to (the same as running
/// the trial at dt/2 on its own), whether it survived, and the tables average only survivors.
#[test]
fn a_checked_sweep_averages_only_the_results_that_survive_half_the_timestep() {
    use graspmap::trial::{Params, TrialRecord};
    let d = setup("timestep_check");
    let text = serde_json::json!({
        "version": 1, "name": "checked", "hands": ["barrett"], "scenes": ["large_diameter"],
        "include_no_error": false, "rho_m": [0.05], "directions": 6, "hold_test": true,
        "timestep_check": true
    })
    .to_string();
    let spec = SweepSpec::parse(&text, Path::new("checked.json")).unwrap();
    run_sweep(&cfg(spec.clone(), d.clone(), 2, false)).unwrap();
    let records: Vec<TrialRecord> = spec
        .trials()
        .iter()
        .map(|t| {
            let p = d
                .join("trials")
                .join(format!("{}.json", TrialRecord::file_stem(&t.id)));
            serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap()
        })
        .collect();
    assert_eq!(records.len(), 6);
    // The check is the trial at dt/2 through the same door.
    let models = repo_models(&spec.hands, &spec.scenes);
    let t = &spec.trials()[1];
    let mut half = Params::default();
    half.sim.dt /= 2.0;
    let alone = TrialRecord::of(&graspmap::trial::run(&models, t, &half).unwrap(), "x");
    let h = records[1].half_timestep.as_ref().unwrap();
    assert_eq!(
        (
            h.outcome,
            &h.fingers,
            h.vfs,
            h.position_error_mm,
            h.orientation_error_deg
        ),
        (
            alone.outcome,
            &alone.fingers,
            (alone.robot_vfs, alone.human_vfs),
            alone.position_error_mm,
            alone.orientation_error_deg
        )
    );
    // Survival is the convergence study's criterion over dt and dt/2.
    for r in &records {
        let h = r.half_timestep.as_ref().unwrap();
        let within = |a: Option<f64>, b: Option<f64>, tol: f64| match (a, b) {
            (Some(a), Some(b)) => (a - b).abs() < tol,
            (None, None) => true,
            _ => false,
        };
        let expect = h.outcome == r.outcome
            && h.fingers == r.fingers
            && h.vfs == (r.robot_vfs, r.human_vfs)
            && within(h.position_error_mm, r.position_error_mm, 3.0)
            && within(h.orientation_error_deg, r.orientation_error_deg, 5.0);
        assert_eq!(h.survives, expect, "{}", r.plan.id);
    }
    // The table's n and mean are the survivors'; the others are counted as unresolved.
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
    let row = &summary["rows"][0];
    let kept: Vec<f64> = records
        .iter()
        .filter(|r| r.counts())
        .filter_map(|r| r.position_error_mm)
        .collect();
    let unresolved = records.iter().filter(|r| !r.counts()).count();
    assert_eq!(row["scored"].as_u64().unwrap() as usize, kept.len());
    assert_eq!(row["unresolved"].as_u64().unwrap() as usize, unresolved);
    if !kept.is_empty() {
        let mean = kept.iter().sum::<f64>() / kept.len() as f64;
        let m = row["position_error_mm"]["mean"].as_f64().unwrap();
        assert!((m - mean).abs() < 2e-6, "{m} vs {mean}");
    }
    // Whatever this physics makes of the six: a result marked unresolved leaves the means.
    let mut marked = records.clone();
    for (i, r) in marked.iter_mut().enumerate() {
        r.half_timestep.as_mut().unwrap().survives = i != 0;
    }
    let rows = graspmap::sweep::report::summarize(&marked);
    let rest: Vec<f64> = records[1..]
        .iter()
        .filter_map(|r| r.position_error_mm)
        .collect();
    assert_eq!(rows[0].unresolved, Some(1));
    assert_eq!(rows[0].scored, rest.len());
    assert_eq!(rows[0].position_error_mm.n, rest.len());
    let mean = rest.iter().sum::<f64>() / rest.len() as f64;
    assert!((rows[0].position_error_mm.mean.unwrap() - mean).abs() < 2e-6);
    let csv = std::fs::read_to_string(d.join("trials.csv")).unwrap();
    assert!(csv
        .lines()
        .next()
        .unwrap()
        .contains(",half_dt_survives,half_dt_outcome,"));
    // The audit names every unresolved result (SPEC §3 as a criterion of the checked sweep).
    let checks = graspmap::sweep::audit::of_sweep(&spec, &records);
    let c = checks
        .iter()
        .find(|c| c.criterion.contains("survives halving") && c.applies_to == "pose errors")
        .unwrap();
    assert_eq!((c.n, c.pass), (6, 6 - unresolved));
    for r in records.iter().filter(|r| !r.counts()) {
        assert!(
            c.violations.iter().any(|v| v.starts_with(&r.plan.id)),
            "{c:?}"
        );
    }
    let md = std::fs::read_to_string(d.join("report.md")).unwrap();
    assert!(
        md.contains(&format!("6 checked, **{unresolved} unresolved**"))
            && md.contains(&format!("{}/6 ({unresolved} unresolved)", kept.len())),
        "{md}"
    );
}
