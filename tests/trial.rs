//! The one trial door (issue «One door into a trial»): every command's trial goes through
//! `trial::run`/`run_against`; sweep specs set and sweep physics/controller parameters; the
//! committed results are exactly what the code computes (so a change in behaviour must come
//! with regenerated results). Before the door, a trial was assembled in five places and a sweep
//! could not vary any parameter.
use super::util::*;
use graspmap::execute::{ObjectError, TrialSpec};
use graspmap::sweep::{run_sweep, SweepConfig, SweepSpec};
use graspmap::trial::{Params, Status, TrialRecord};
use std::path::{Path, PathBuf};

fn cfg(spec: SweepSpec, out: PathBuf, logs: bool) -> SweepConfig {
    SweepConfig {
        spec,
        hands_dir: repo().join("hands"),
        scenes_dir: repo().join("scenes"),
        out,
        threads: 2,
        shard: None,
        resume: false,
        logs,
        progress: graspmap::sweep::run::Progress::Off,
    }
}

fn grid_spec() -> SweepSpec {
    let text = serde_json::json!({
        "version": 1, "name": "grid", "hands": ["barrett"], "scenes": ["pinch", "large_diameter"],
        "include_no_error": true, "hold_test": true,
        "params": { "close_timeout_s": 2.5 },
        "param_grid": { "hand_friction": [0.3, 0.8] }
    })
    .to_string();
    SweepSpec::parse(&text, Path::new("grid.json")).unwrap_or_else(|e| panic!("{e}"))
}

fn read_records(dir: &Path) -> Vec<TrialRecord> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir.join("trials"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    files
        .iter()
        .map(|f| serde_json::from_slice(&std::fs::read(f).unwrap()).unwrap())
        .collect()
}

/// The physics part of a record (what the trial did), without its identity.
fn physics(r: &TrialRecord) -> String {
    let mut v = serde_json::to_value(r).unwrap();
    let o = v.as_object_mut().unwrap();
    o.remove("plan");
    o.remove("config_hash");
    v.to_string()
}

#[test]
fn param_grid_sweep_names_groups_and_changes_the_physics() {
    let spec = grid_spec();
    let trials = spec.trials();
    let ids: Vec<&str> = trials.iter().map(|t| t.id.as_str()).collect();
    assert_eq!(
        ids,
        [
            "barrett/pinch/none/hand_friction=0.3/r0",
            "barrett/pinch/none/hand_friction=0.8/r0",
            "barrett/large_diameter/none/hand_friction=0.3/r0",
            "barrett/large_diameter/none/hand_friction=0.8/r0",
        ]
    );
    let p = spec.params_for(&trials[0]).unwrap();
    assert_eq!((p.sim.hand_friction, p.sim.close_timeout_s), (0.3, 2.5));

    let a = setup("grid_a");
    let o = run_sweep(&cfg(spec.clone(), a.clone(), true)).unwrap();
    assert_eq!((o.planned, o.failed), (4, 0));
    let recs = read_records(&a);
    assert_eq!(recs.len(), 4);
    // Changing the parameter changes the physics, in both scenes.
    for scene in ["pinch", "large_diameter"] {
        let of: Vec<&TrialRecord> = recs.iter().filter(|r| r.plan.scene == scene).collect();
        assert_eq!(of.len(), 2);
        assert_ne!(
            physics(of[0]),
            physics(of[1]),
            "{scene}: friction 0.3 and 0.8 gave the same trial"
        );
    }
    // The logs record the parameters each trial ran with.
    let log = graspmap::replay::read_log(
        &a.join("logs")
            .join("barrett__pinch__none__hand_friction=0.3__r0.mcap"),
    )
    .unwrap();
    let sim: serde_json::Value = serde_json::from_str(&log.metadata["sim_params"]).unwrap();
    assert_eq!(sim["hand_friction"].as_f64().unwrap() as f32, 0.3);
    assert_eq!(sim["close_timeout_s"].as_f64().unwrap() as f32, 2.5);
    // Reports group by the parameter value.
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("summary.json")).unwrap()).unwrap();
    let groups: Vec<String> = summary["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| format!("{}/{}", r["grasp"], r["params"].as_str().unwrap()))
        .collect();
    assert_eq!(
        groups,
        [
            "1/hand_friction=0.3",
            "1/hand_friction=0.8",
            "9/hand_friction=0.3",
            "9/hand_friction=0.8"
        ]
    );
    let csv = std::fs::read_to_string(a.join("trials.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(
        header.ends_with(
            ",object_shift_before_close_mm,first_object_link,approach_wrist_departure_n,hand_friction"
        ),
        "{header}"
    );
    assert!(
        csv.lines().nth(1).unwrap().ends_with(",0.3"),
        "{}",
        csv.lines().nth(1).unwrap()
    );
    let md = std::fs::read_to_string(a.join("report.md")).unwrap();
    assert!(
        md.contains("| parameters |") && md.contains("| hand_friction=0.8 |"),
        "{md}"
    );
    let svg = std::fs::read_to_string(a.join("errors.svg")).unwrap();
    assert!(
        svg.contains("barrett hand_friction=0.3"),
        "legend names the series"
    );
    // The same values reproduce the same bytes.
    let b = setup("grid_b");
    run_sweep(&cfg(spec, b.clone(), true)).unwrap();
    for f in ["trials.csv", "summary.json", "report.md", "errors.svg"] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f} differs between two runs of the same grid"
        );
    }
    let la = std::fs::read(
        a.join("logs")
            .join("barrett__large_diameter__none__hand_friction=0.8__r0.mcap"),
    )
    .unwrap();
    let lb = std::fs::read(
        b.join("logs")
            .join("barrett__large_diameter__none__hand_friction=0.8__r0.mcap"),
    )
    .unwrap();
    assert_eq!(la, lb, "logs of the same trial differ");
}

#[test]
fn bad_parameters_in_a_spec_name_the_file_and_field() {
    let cases = [
        (r#""params": {"frictionn": 0.5}"#, "params.frictionn"),
        (r#""params": {"dt": -1}"#, "params.dt"),
        (r#""params": {"speed_m_s": "fast"}"#, "params.speed_m_s"),
        (r#""param_grid": {"dt": [0.002, 0.5]}"#, "param_grid.dt[1]"),
        (r#""param_grid": {"alpha0": []}"#, "param_grid.alpha0"),
        (
            r#""param_grid": {"lift_speed_m_s": [0]}"#,
            "param_grid.lift_speed_m_s[0]",
        ),
        (
            r#""params": {"dt": 0.002}, "param_grid": {"dt": [0.001]}"#,
            "param_grid.dt",
        ),
    ];
    for (extra, field) in cases {
        let text = format!(
            r#"{{"version": 1, "name": "x", "hands": ["barrett"], "scenes": ["pinch"], {extra}}}"#
        );
        let e = SweepSpec::parse(&text, Path::new("my_sweep.json"))
            .err()
            .unwrap_or_else(|| panic!("{extra} accepted"))
            .to_string();
        assert!(
            e.starts_with("my_sweep.json: ") && e.contains(field),
            "{extra}: {e}"
        );
    }
}

#[test]
fn the_door_gives_what_the_sweep_records() {
    let d = setup("door_vs_sweep");
    let text = serde_json::json!({
        "version": 1, "name": "one", "hands": ["karlsruhe"], "scenes": ["small_diameter"],
        "include_no_error": false, "rho_m": [0.05], "directions": 1, "hold_test": false
    })
    .to_string();
    let spec = SweepSpec::parse(&text, Path::new("one.json")).unwrap();
    run_sweep(&cfg(spec.clone(), d.clone(), false)).unwrap();
    let rec = &read_records(&d)[0];
    let models = repo_models(&spec.hands, &spec.scenes);
    let t = &spec.trials()[0];
    let o = graspmap::trial::run(&models, t, &Params::default()).unwrap();
    assert_eq!(o.status, Status::Ok);
    assert_eq!(physics(&TrialRecord::of(&o, "x")), physics(rec));
    // The outcome carries the comparison the record was made from.
    let c = o.comparison.as_ref().unwrap();
    assert_eq!(c.position_error_mm, rec.position_error_mm);
    assert_eq!(o.robot_vf.as_ref().unwrap().c_eff, rec.c_eff_robot);
}

#[test]
fn bad_parameters_and_unknown_models_are_errors_not_trials() {
    let models = repo_models(&["barrett".to_string()], &["pinch".to_string()]);
    let mut p = Params::default();
    assert!(p.set("hand_friction", &serde_json::json!(0.5)).is_ok());
    let e = p.set("no_such", &serde_json::json!(1)).unwrap_err();
    assert!(
        e.contains("unknown parameter 'no_such'") && e.contains("hand_friction"),
        "{e}"
    );
    p.controller.speed_m_s = 0.0;
    let spec = TrialSpec::single("barrett", "pinch", ObjectError::NONE, 0, false);
    let e = graspmap::trial::run(&models, &spec, &p)
        .unwrap_err()
        .to_string();
    assert!(e.contains("speed_m_s"), "{e}");
    let spec = TrialSpec::single("shadow", "pinch", ObjectError::NONE, 0, false);
    let e = graspmap::trial::run(&models, &spec, &Params::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("hand 'shadow' is not loaded"), "{e}");
}

#[test]
fn default_results_regenerate_byte_identically() {
    // `.ci/run` names the folder (GRASPMAP_DEFAULT_SWEEP_OUT) to drive its browser test over
    // this sweep's report.html instead of running the default sweep a second time.
    let d = match std::env::var_os("GRASPMAP_DEFAULT_SWEEP_OUT") {
        Some(p) => {
            let p = PathBuf::from(p);
            let _ = std::fs::remove_dir_all(&p);
            std::fs::create_dir_all(&p).unwrap();
            p
        }
        None => setup("default_results"),
    };
    let o = run_sweep(&cfg(SweepSpec::default_spec(), d.clone(), true)).unwrap();
    assert_eq!(o.planned, 84);
    for f in [
        "trials.csv",
        "summary.json",
        "report.md",
        "errors.svg",
        "sweep.json",
        "fig2.png",
    ] {
        let mut want = std::fs::read(repo().join("results/default").join(f)).unwrap();
        let mut got = std::fs::read(d.join(f)).unwrap();
        if f == "report.md" {
            let commit = report_commit(std::str::from_utf8(&got).unwrap());
            assert_eq!(commit, graspmap::GIT_COMMIT.unwrap_or("not recorded"));
            // The one line that names the commit the binary was built from (a later commit
            // that changes no result still changes it); the test below checks that line.
            want = without_commit(&want);
            got = without_commit(&got);
        }
        assert!(
            want == got,
            "results/default/{f} is not what the code computes: regenerate it with `cargo run --release -- sweep`"
        );
    }
}

/// The commit report.md's provenance line names ("graspmap V, git commit C, configuration H.").
fn report_commit(report: &str) -> String {
    let line = report
        .lines()
        .find(|l| l.starts_with("graspmap ") && l.contains(", git commit "))
        .expect("report.md names graspmap's version and commit");
    let rest = &line[line.find(", git commit ").unwrap() + ", git commit ".len()..];
    rest.split(", configuration ").next().unwrap().to_string()
}

/// report.md with the commit in its provenance line replaced by `<commit>`.
fn without_commit(report: &[u8]) -> Vec<u8> {
    let s = String::from_utf8(report.to_vec()).unwrap();
    let c = report_commit(&s);
    s.replacen(&format!("git commit {c},"), "git commit <commit>,", 1)
        .into_bytes()
}

#[test]
fn vision_results_regenerate_byte_identically() {
    let d = setup("vision_results");
    let db = d.join("db.bin");
    let bin = env!("CARGO_BIN_EXE_graspmap");
    for args in [
        vec!["vision", "build-db", "--per-grasp", "2000", "--out"],
        vec!["vision", "eval", "--per-grasp", "50", "--db"],
    ] {
        let out = std::process::Command::new(bin)
            .args(&args)
            .arg(&db)
            .current_dir(repo())
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    for f in ["eval.json", "confusion.svg"] {
        let want = std::fs::read(repo().join("results/vision").join(f)).unwrap();
        assert!(
            want == std::fs::read(d.join(f)).unwrap(),
            "results/vision/{f} is not what the code computes: regenerate it (README, Vision)"
        );
    }
}

/// Issue «Physically faithful grasps» #4: the study that decides whether the defaults are
/// converged runs every trial at dt, dt/2, dt/4 and 2x iterations through the trial door.
#[test]
fn convergence_study_compares_each_trial_across_settings() {
    use graspmap::sweep::convergence::{probe, settings, study, KNIFE_EDGE_REL_DT};
    let s = settings(Params::default());
    // The knife-edge probe changes the timestep by one part in a million, and nothing else.
    let pr = probe(Params::default()).params;
    let rel = (pr.sim.dt / Params::default().sim.dt - 1.0) / KNIFE_EDGE_REL_DT;
    assert!(
        pr.sim.dt != Params::default().sim.dt && (rel - 1.0).abs() < 0.2,
        "{rel}"
    );
    assert_eq!(
        pr.sim.solver_iterations,
        Params::default().sim.solver_iterations
    );
    let dts: Vec<f32> = s.iter().map(|x| x.params.sim.dt).collect();
    let d0 = Params::default().sim.dt;
    assert_eq!(dts, vec![d0, d0 / 2.0, d0 / 4.0, d0]);
    assert_eq!(
        s[3].params.sim.solver_iterations,
        2 * Params::default().sim.solver_iterations
    );
    let text = serde_json::json!({
        "version": 1, "name": "conv", "hands": ["barrett"], "scenes": ["small_diameter"],
        "include_no_error": true, "hold_test": false
    })
    .to_string();
    let spec = SweepSpec::parse(&text, Path::new("conv.json")).unwrap();
    let models = repo_models(&spec.hands, &spec.scenes);
    let st = study(&models, &spec).unwrap();
    assert_eq!(st.rows.len(), 1);
    let r = &st.rows[0];
    assert_eq!(r.classes.len(), 4);
    assert_eq!(r.same_class, r.classes.iter().all(|c| *c == r.classes[0]));
    // The defaults' row is the sweep's own trial.
    let o = graspmap::trial::run(&models, &spec.trials()[0], &Params::default()).unwrap();
    assert_eq!(r.position_mm[0], o.comparison.unwrap().position_error_mm);
    // The probe's row is a real run: its class is that trial's at dt×(1+1e-6).
    let mut p = Params::default();
    p.sim.dt = pr.sim.dt;
    let op = graspmap::trial::run(&models, &spec.trials()[0], &p).unwrap();
    assert_eq!(
        r.probe.position_mm,
        op.comparison.unwrap().position_error_mm
    );
    assert_eq!(
        r.knife_edge,
        r.probe.class != r.classes[0]
            || r.probe
                .position_mm
                .zip(r.position_mm[0])
                .is_some_and(|(a, b)| (a - b).abs() >= 3.0)
            || r.probe
                .orientation_deg
                .zip(r.orientation_deg[0])
                .is_some_and(|(a, b)| (a - b).abs() >= 5.0)
    );
    // Scored against the reference made at the defaults: at the defaults that is its own
    // reference; at dt/2 it is the dt/2 robot run scored against the defaults' reference.
    assert_eq!(r.fixed_reference_position_mm[0], r.position_mm[0]);
    let d = graspmap::trial::reference(&models, "small_diameter", &Params::default()).unwrap();
    let d: graspmap::trial::SharedReference = Ok(std::sync::Arc::new(d));
    let half = s[1].params;
    let oh = graspmap::trial::run_against(&models, &spec.trials()[0], &half, &d).unwrap();
    let ch = oh.comparison.unwrap();
    assert_eq!(r.fixed_reference_position_mm[1], ch.position_error_mm);
    assert_eq!(
        r.fixed_reference_orientation_deg[1],
        ch.orientation_error_deg
    );
    // The scene's reference row: the defaults' reference against itself is 0 / 0; at dt/2 the
    // reference made at dt/2 against it.
    assert_eq!(st.references.len(), 1);
    let rr = &st.references[0];
    assert_eq!((rr.scene.as_str(), rr.vfs.len()), ("small_diameter", 4));
    assert!(rr.position_mm[0] == Some(0.0) && rr.orientation_deg[0].unwrap() < 1e-3);
    let h = graspmap::trial::reference(&models, "small_diameter", &half).unwrap();
    let dh = d.as_ref().unwrap().vf.as_ref().unwrap();
    let c = graspmap::vf::compare(h.vf.as_ref().unwrap(), dh);
    assert_eq!(rr.position_mm[1], c.position_error_mm);
    assert_eq!(rr.vfs[1], Some(h.vf.as_ref().unwrap().vfs.len()));
    assert_eq!(rr.fingers[1], h.trial.fingers_in_contact());
    assert_eq!(
        rr.converged,
        rr.fingers.iter().all(|f| *f == rr.fingers[0])
            && rr.vfs.iter().all(|v| *v == rr.vfs[0])
            && rr.position_mm.iter().all(|p| p.unwrap() < 3.0)
            && rr.orientation_deg.iter().all(|o| o.unwrap() < 5.0)
    );
    // The hand x scene group counts the rows it holds: one trial, held where its class says.
    let hs = st.hand_scenes();
    assert_eq!(
        (hs.len(), hs[0].key.as_str(), hs[0].runs),
        (1, "barrett/small_diameter", 1)
    );
    let held: Vec<usize> = r
        .classes
        .iter()
        .map(|c| (c.outcome == "held") as usize)
        .collect();
    assert_eq!(hs[0].held, held);
    assert!(st.ensembles().is_empty(), "one repeat is no ensemble");
    let md = st.markdown();
    assert!(
        md.contains("By hand × scene") && !md.contains("Ensembles:"),
        "{md}"
    );
    assert!(
        md.contains("| barrett/small_diameter/none/r0 |")
            && md.contains("dt/4")
            && md.contains("knife edge")
            && md.contains("robot alone")
            && md.contains("Human references:")
            && md.contains("| small_diameter |"),
        "{md}"
    );
}

#[test]
fn the_phase_clock_accounts_for_every_step_of_a_trial() {
    let models = repo_models(&["barrett".to_string()], &["large_diameter".to_string()]);
    let spec = TrialSpec::single("barrett", "large_diameter", ObjectError::NONE, 0, true);
    let o = graspmap::trial::run(&models, &spec, &Params::default()).unwrap();
    let t = o.trial.as_ref().unwrap();
    let c = o.clock.as_ref().expect("a robot trial is timed");
    // Every physics step is counted in exactly one phase, and each phase ran.
    assert_eq!(c.steps.iter().sum::<u64>(), t.steps);
    use graspmap::sim::Phase;
    let settle = (Params::default().sim.settle_s / Params::default().sim.dt).round() as u64;
    assert_eq!(c.steps[Phase::Settle as usize], settle);
    let lift = Params::default().controller;
    let hold = (lift.lift_m / (lift.lift_speed_m_s * Params::default().sim.dt)).ceil() as u64
        + (lift.hold_s / Params::default().sim.dt).round() as u64;
    assert_eq!(c.steps[Phase::Hold as usize], hold);
    assert!(c.steps[Phase::Approach as usize] > 0 && c.steps[Phase::Close as usize] > 0);
    assert!(c.wall_s.iter().all(|w| *w > 0.0), "{c:?}");
}

/// A world with `hand` in its open preshape 0.8 m above the origin, in free space (the can
/// 0.5 m to the side, no table): what a free-space parameter test measures.
fn open_in_free_space(
    hand: &graspmap::model::HandModel,
    pre: &graspmap::model::hand::Preshape,
    sim: &graspmap::sim::SimParams,
) -> graspmap::sim::SimWorld {
    use graspmap::math::{Pose, Vec3};
    let obj =
        graspmap::model::ObjectModel::load(&repo().join("objects/large_cylinder.urdf")).unwrap();
    graspmap::sim::SimWorld::build(
        hand,
        Pose::from_translation(Vec3::new(0.0, 0.0, 0.8)),
        &hand.tree.expand(&pre.open),
        &obj,
        Pose::from_translation(Vec3::new(0.5, 0.0, 0.1)),
        &[],
        sim,
    )
    .unwrap()
}

#[test]
fn the_speculative_margin_is_a_checked_parameter_that_reaches_rapier() {
    use graspmap::math::{Pose, Vec3};
    use graspmap::model::HandModel;
    let mut p = Params::default();
    for bad in [0.0, -0.01, 0.2, f64::NAN] {
        let mut q = Params::default();
        let r = q
            .set("prediction_distance_m", &serde_json::json!(bad))
            .and_then(|_| q.validate());
        assert!(r.is_err(), "{bad} accepted");
    }
    p.set("prediction_distance_m", &serde_json::json!(0.004))
        .unwrap();
    p.validate().unwrap();
    // The Karlsruhe hand held open in free space: the speculative contacts between its
    // side-by-side fingers are what the margin decides (measured: 139 pairs at 20 mm).
    let hand = HandModel::load(&repo().join("hands/karlsruhe")).unwrap();
    let pre = hand.preshape("power").unwrap();
    let far = Pose::from_translation(Vec3::new(0.0, 0.0, 0.8));
    let pairs = |sim: &graspmap::sim::SimParams| {
        let mut w = open_in_free_space(&hand, pre, sim);
        assert!(
            (w.pw.integration_parameters.prediction_distance() - sim.prediction_distance_m).abs()
                < 1e-7
        );
        graspmap::sim::close::hold_open(&hand, &mut w, pre);
        for _ in 0..20 {
            w.drive_wrist(far);
            w.step();
        }
        w.pw.narrow_phase
            .contact_pairs()
            .filter(|c| c.manifolds().iter().any(|m| !m.points.is_empty()))
            .count()
    };
    let wide = pairs(&Params::default().sim);
    let narrow = pairs(&p.sim);
    assert!(wide > 50 && narrow * 4 < wide, "{wide} vs {narrow}");
}

/// The solver's passes per substep are checked parameters that reach Rapier's integration
/// parameters and change the physics (docs/convergence.md, "Tried 2026-12-24": each converged
/// fewer trials, so the defaults stay Rapier's).
#[test]
fn the_solver_passes_are_checked_parameters_that_reach_rapier() {
    use graspmap::model::HandModel;
    for (key, bad) in [
        ("internal_pgs_iterations", serde_json::json!(0)),
        ("internal_pgs_iterations", serde_json::json!(101)),
        ("internal_stabilization_iterations", serde_json::json!(101)),
        ("internal_stabilization_iterations", serde_json::json!(-1)),
        ("friction_in_bias_pass", serde_json::json!(1)),
    ] {
        let mut q = Params::default();
        let r = q.set(key, &bad).and_then(|_| q.validate());
        assert!(r.is_err(), "{key}={bad} accepted");
    }
    let mut p = Params::default();
    let changes = [
        ("internal_pgs_iterations", serde_json::json!(2)),
        ("internal_stabilization_iterations", serde_json::json!(0)),
        ("friction_in_bias_pass", serde_json::json!(true)),
    ];
    for (k, v) in &changes {
        p.set(k, v).unwrap();
    }
    p.validate().unwrap();
    let hand = HandModel::load(&repo().join("hands/barrett")).unwrap();
    let pre = hand.preshape("wrap").unwrap();
    let w = open_in_free_space(&hand, pre, &p.sim);
    let ip = &w.pw.integration_parameters;
    assert_eq!(
        (
            ip.num_internal_pgs_iterations,
            ip.num_internal_stabilization_iterations,
            ip.friction_in_bias_pass
        ),
        (2, 0, true)
    );
    // Rapier uses them: the trial computes something else (Barrett Large Diameter, perfect data).
    let models = repo_models(&["barrett".to_string()], &["large_diameter".to_string()]);
    let spec = TrialSpec::single("barrett", "large_diameter", ObjectError::NONE, 0, false);
    let trace = |p: &Params| {
        let o = graspmap::trial::run(&models, &spec, p).unwrap();
        serde_json::to_string(&o.trial.unwrap().trace).unwrap()
    };
    assert_ne!(trace(&p), trace(&Params::default()));
}

/// Issue «Physically faithful grasps», "what must hold afterwards": with perfect data every human
/// VF is matched by a robot VF in at least 10 of the 12 trials. Read from the committed
/// results/default/trials.csv, which `default_results_regenerate_byte_identically` pins to what
/// the code computes.
#[test]
fn with_perfect_data_every_human_vf_is_matched_in_ten_of_twelve() {
    let t = DefaultPerfectData::read();
    assert_eq!(t.rows.len(), 12);
    let matched: Vec<&str> = t
        .rows
        .iter()
        .filter(|r| {
            t.at(r, "unmatched_human").is_empty() && !t.at(r, "position_error_mm").is_empty()
        })
        .map(|r| t.at(r, "id"))
        .collect();
    assert!(
        matched.len() >= 10,
        "only {} of 12: {matched:?}",
        matched.len()
    );
}

/// The wrist force/torque sensor is in every trace sample (and so in the `/wrist` channel):
/// zeroed on the settled hand's weight, it weighs the can the hand holds at the top of the lift.
#[test]
fn the_wrist_sensor_weighs_the_hand_then_the_held_can() {
    let models = repo_models(&["barrett".to_string()], &["large_diameter".to_string()]);
    let spec = TrialSpec::single("barrett", "large_diameter", ObjectError::NONE, 0, true);
    let p = Params::default();
    let o = graspmap::trial::run(&models, &spec, &p).unwrap();
    let t = o.trial.as_ref().unwrap();
    assert!(
        t.hold.as_ref().unwrap().held,
        "the perfect-data can is held"
    );
    let g = p.sim.gravity;
    let hand_mass: f32 = models.hands["barrett"]
        .tree
        .links
        .iter()
        .filter_map(|l| l.inertial.as_ref().map(|i| i.mass))
        .sum();
    let can_mass = models.scenes["large_diameter"].object.mass;
    let tare = t.execution.as_ref().unwrap().wrist_tare.expect("a tare");
    assert_close(
        tare[2],
        hand_mass * g,
        0.02 * hand_mass * g,
        "tare = the hand's weight",
    );
    // The last 0.2 s of the dwell at the top: hand and can hang still on the wrist.
    let end = t.trace.last().unwrap().joints.t;
    let top: Vec<f32> = t
        .trace
        .iter()
        .filter(|s| s.joints.t > end - 0.2)
        .map(|s| s.wrist_force[2] - tare[2])
        .collect();
    assert!(top.len() >= 10, "{} samples", top.len());
    let mean = top.iter().sum::<f32>() / top.len() as f32;
    assert_close(
        mean,
        can_mass * g,
        0.1 * can_mass * g,
        "the held can's weight",
    );
    // Before the approach the reading is the tare.
    let first = &t.trace[0];
    assert!(
        first.wrist_force[2] > 0.9 * hand_mass * g,
        "{:?}",
        first.wrist_force
    );
}

/// An object held by friction climbs in a hand on the arm (docs/rapier-notes.md §5.21): Rapier
/// solves the arm's motors again after the positions were integrated. The climb is
/// proportional to the substep (it halves at dt/2), and with `arm_in_stabilization_pass` off
/// (the vendored option) it is gone: the Barrett Pinch block rises with a 100 mm lift and no
/// more.
#[test]
fn an_object_held_by_friction_climbs_with_the_substep_unless_the_arm_is_solved_once() {
    let models = repo_models(&["barrett".to_string()], &["pinch".to_string()]);
    let spec = TrialSpec::single("barrett", "pinch", ObjectError::NONE, 0, true);
    let climb = |p: &Params| {
        let o = graspmap::trial::run(&models, &spec, p).unwrap();
        let h = o.trial.unwrap().hold.unwrap();
        assert!(h.held, "the perfect-data block is held");
        (h.object_rise_m - h.lifted_m) * 1e3
    };
    let p = Params::default();
    let at_dt = climb(&p);
    let mut half = p;
    half.sim.dt = p.sim.dt / 2.0;
    let at_half = climb(&half);
    assert!(at_dt > 3.0, "climbs at dt: {at_dt} mm");
    assert!(
        at_half < 0.6 * at_dt,
        "the climb shrinks with the substep: {at_dt} mm at dt, {at_half} mm at dt/2"
    );
    let mut once = p;
    once.set("arm_in_stabilization_pass", &serde_json::json!(false))
        .unwrap();
    let d = climb(&once);
    assert!(
        (-2.0..=1.0).contains(&d),
        "solved once: rose {d} mm beyond the lift"
    );
}

/// Every parameter a spec's `params` or `--param` accepts has a row in sweeps/README.md's
/// table, the one place a user looks them up.
#[test]
fn every_parameter_is_documented_in_the_sweeps_readme() {
    let readme = std::fs::read_to_string(repo().join("sweeps/README.md")).unwrap();
    let rows: Vec<&str> = readme.lines().filter(|l| l.starts_with("| `")).collect();
    let missing: Vec<String> = Params::names()
        .into_iter()
        .filter(|n| !rows.iter().any(|r| r.starts_with(&format!("| `{n}` |"))))
        .collect();
    assert!(
        missing.is_empty(),
        "parameters without a row in sweeps/README.md: {missing:?}"
    );
    assert!(Params::names().len() >= 30, "{:?}", Params::names());
}
