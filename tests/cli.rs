//! The binary: exit codes and messages a user sees.
use super::util::*;
use std::path::{Path, PathBuf};
use std::process::Command;

fn graspmap(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_graspmap"))
        .args(args)
        .current_dir(repo())
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn version_names_the_commit_of_the_code_it_was_built_from() {
    // What build.rs should have found: the latest commit of the paths a run computes from,
    // `+modified` for uncommitted changes to them (asked of git here, independently).
    let repo = env!("CARGO_MANIFEST_DIR");
    let tracked: Vec<&str> = graspmap::PROVENANCE_PATHS.split(' ').collect();
    assert!(
        tracked.contains(&"src") && tracked.contains(&"hands"),
        "{tracked:?}"
    );
    let git = |args: &[&str]| {
        Command::new("git")
            .arg("--no-optional-locks")
            .arg("-C")
            .arg(repo)
            .args(args)
            .args(&tracked)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    let expected = match std::env::var("GRASPMAP_GIT_COMMIT") {
        Ok(c) if !c.is_empty() => Some(c),
        _ => git(&["log", "-1", "--format=%h", "--abbrev=12", "--"]).map(|c| {
            let dirty = git(&["status", "--porcelain", "--untracked-files=no", "--"])
                .is_some_and(|s| !s.is_empty());
            format!("{c}{}", if dirty { "+modified" } else { "" })
        }),
    };
    let (code, out, _) = graspmap(&["--version"]);
    assert_eq!(code, 0);
    let version = env!("CARGO_PKG_VERSION");
    match expected {
        Some(c) => {
            assert_eq!(out, format!("graspmap {version} (commit {c})\n"));
            assert_eq!(graspmap::GIT_COMMIT, Some(c.as_str()));
        }
        None => assert_eq!(out, format!("graspmap {version}\n")),
    }
}

#[test]
fn validate_barrett_prints_structure() {
    let (code, out, _) = graspmap(&["validate", "hands/barrett/barrett.urdf"]);
    assert_eq!(code, 0);
    assert!(
        out.contains("actuated DOF 4") && out.contains("joint-to-joint [50.0, 70.0] mm"),
        "{out}"
    );
}

#[test]
fn validate_missing_file_exits_2_naming_it() {
    let (code, _, err) = graspmap(&["validate", "nope/missing.urdf"]);
    assert_eq!(code, 2);
    assert!(err.contains("nope/missing.urdf"), "{err}");
}

#[test]
fn validate_bad_urdf_names_file_and_element() {
    let d = setup("cli_bad_urdf");
    let p = write(
        &d,
        "bad.urdf",
        r#"<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 0"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint></robot>"#,
    );
    let (code, _, err) = graspmap(&["validate", p.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(
        err.contains("bad.urdf") && err.contains("joint 'j'"),
        "{err}"
    );
}

#[test]
fn unknown_hand_lists_the_known_ones() {
    let (code, _, err) = graspmap(&[
        "close",
        "--hand",
        "shadow",
        "--preshape",
        "wrap",
        "--object",
        "objects/large_cylinder.urdf",
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("unknown hand 'shadow'") && err.contains("barrett"),
        "{err}"
    );
}

#[test]
fn unknown_preshape_lists_the_known_ones() {
    let (code, _, err) = graspmap(&[
        "close",
        "--hand",
        "barrett",
        "--preshape",
        "hook",
        "--object",
        "objects/large_cylinder.urdf",
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("no preshape 'hook'") && err.contains("wrap"),
        "{err}"
    );
}

#[test]
fn close_prints_contacts_per_finger() {
    let (code, out, err) = graspmap(&[
        "close",
        "--hand",
        "barrett",
        "--preshape",
        "wrap",
        "--object",
        "objects/large_cylinder.urdf",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("contacts:") && out.contains("fingers [f1, f2, f3, palm]"),
        "{out}"
    );
}

#[test]
fn cli_definition_is_consistent() {
    use clap::CommandFactory;
    graspmap::cli::Cli::command().debug_assert();
}

#[test]
fn vf_compares_shipped_examples() {
    let (code, out, err) = graspmap(&[
        "vf",
        "examples/vf/barrett_wrap.json",
        "--against",
        "examples/vf/human_power.json",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let c = &v["comparison"];
    assert!(c["position_error_mm"].as_f64().unwrap() > 0.0);
    assert_eq!(
        c["robot_vfs"].as_u64().unwrap() as usize,
        v["decomposition"]["vfs"].as_array().unwrap().len()
    );
}

#[test]
fn vf_bad_contact_file_names_it() {
    let d = setup("cli_vf_bad");
    let p = write(
        &d,
        "c.json",
        r#"{"version": 1, "fingers": [{"finger": "a", "contacts": [{"position": [0,0,0], "normal": [0,0,0]}]}]}"#,
    );
    let (code, _, err) = graspmap(&["vf", p.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(
        err.contains("c.json") && err.contains("zero length"),
        "{err}"
    );
    let p = write(&d, "u.json", r#"{"version": 1, "fingers": [], "extra": 1}"#);
    let (code, _, err) = graspmap(&["vf", p.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(
        err.contains("u.json") && err.contains("unknown field"),
        "{err}"
    );
}

#[test]
fn run_writes_trial_and_plan_and_prints_the_story() {
    let d = setup("cli_run");
    let out = d.join("out");
    let (code, text, err) = graspmap(&[
        "run",
        "--scene",
        "scenes/small_diameter.json",
        "--hand",
        "barrett",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    for s in [
        "preshape wrap (volar)",
        "Side approach",
        "first contact: palm_pad",
        "replans: 0",
        "hold:",
        "robot VFs",
    ] {
        assert!(text.contains(s), "missing '{s}' in:\n{text}");
    }
    let trial: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("trial.json")).unwrap()).unwrap();
    assert_eq!(trial["spec"]["hand"], "barrett");
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("plan.json")).unwrap()).unwrap();
    assert_eq!(plan["version"], 1);
    let kinds: Vec<&str> = plan["waypoints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w["kind"].as_str().unwrap())
        .collect();
    assert_eq!(kinds.first(), Some(&"start"));
    assert!(
        kinds.contains(&"close") && kinds.contains(&"lift"),
        "{kinds:?}"
    );
    assert_eq!(plan["close"].as_array().unwrap().len(), 3);
}

#[test]
fn run_with_bad_object_error_exits_2() {
    let (code, _, err) = graspmap(&[
        "run",
        "--scene",
        "scenes/pinch.json",
        "--hand",
        "barrett",
        "--object-error",
        "nan@0",
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("object error 'nan@0'"), "{err}");
}

#[test]
fn run_param_changes_the_timestep_and_rejects_bad_keys() {
    let d = setup("cli_run_param");
    let out = d.join("t");
    let (code, _, err) = graspmap(&[
        "run",
        "--scene",
        "scenes/pinch.json",
        "--hand",
        "barrett",
        "--no-hold",
        "--param",
        "dt=0.002",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let t: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("trial.json")).unwrap()).unwrap();
    let dt = t["sim_time_s"].as_f64().unwrap() / t["steps"].as_f64().unwrap();
    assert!((dt - 0.002).abs() < 1e-5, "simulated with dt {dt}");
    for (p, why) in [
        ("bogus=1", "unknown parameter 'bogus'"),
        ("dt=-1", "dt must be > 0"),
        ("dt", "expected KEY=VALUE"),
    ] {
        let (code, _, err) = graspmap(&[
            "run",
            "--scene",
            "scenes/pinch.json",
            "--hand",
            "barrett",
            "--param",
            p,
        ]);
        assert_eq!(code, 2, "{p}: {err}");
        assert!(err.contains(why), "{p}: {err}");
    }
}

#[test]
fn run_human_gives_the_reference() {
    let (code, text, err) = graspmap(&["run", "--scene", "scenes/pinch.json", "--hand", "human"]);
    assert_eq!(code, 0, "{err}");
    assert!(
        text.contains("human reference grasp") && text.contains("thumb") && text.contains("index"),
        "{text}"
    );
}

#[test]
fn vision_build_render_classify_and_bad_images() {
    let d = setup("cli_vision");
    let db = d.join("db.bin");
    let (code, out, err) = graspmap(&[
        "vision",
        "build-db",
        "--per-grasp",
        "60",
        "--out",
        db.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("360 samples"), "{out}");
    let renders = d.join("renders");
    let (code, _, err) = graspmap(&[
        "vision",
        "render",
        "--grasp",
        "pinch",
        "--n",
        "4",
        "--size",
        "48",
        "--out",
        renders.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(renders.join("sheet.png").is_file() && renders.join("grasp9_000.png").is_file());
    let (code, out, err) = graspmap(&[
        "classify",
        renders.join("grasp9_000.png").to_str().unwrap(),
        "--db",
        db.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.starts_with("grasp ") && out.contains("confidence") && out.contains("neighbour"),
        "{out}"
    );
    let not_image = write(&d, "notes.png", "hello");
    let (code, _, err) = graspmap(&[
        "classify",
        not_image.to_str().unwrap(),
        "--db",
        db.to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("notes.png") && err.contains("not a PNG/JPEG"),
        "{err}"
    );
    let empty = write(&d, "empty.png", "");
    let (code, _, err) = graspmap(&[
        "classify",
        empty.to_str().unwrap(),
        "--db",
        db.to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("empty file"), "{err}");
    let (code, _, err) = graspmap(&[
        "classify",
        renders.join("grasp9_000.png").to_str().unwrap(),
        "--db",
        not_image.to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("not a graspmap vision database"), "{err}");
    let (code, out, err) = graspmap(&[
        "pipeline",
        "--image",
        renders.join("grasp9_000.png").to_str().unwrap(),
        "--scene",
        "scenes/pinch.json",
        "--hand",
        "barrett",
        "--db",
        db.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("executed the recognised grasp") && out.contains("human VFs"),
        "{out}"
    );
}

#[test]
fn sweep_file_with_a_param_grid_runs_end_to_end() {
    let d = setup("cli_param_grid");
    let spec = write(
        &d,
        "my_sweep.json",
        r#"{"version": 1, "name": "speeds", "hands": ["barrett"], "scenes": ["small_diameter"],
            "hold_test": false, "param_grid": {"speed_m_s": [0.1, 0.2]}}"#,
    );
    let out = d.join("out");
    let (code, text, err) = graspmap(&[
        "sweep",
        spec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--no-logs",
    ]);
    assert_eq!(code, 0, "{text}{err}");
    assert!(text.contains("2 trials in this run"), "{text}");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        md.contains("| speed_m_s=0.1 |") && md.contains("| speed_m_s=0.2 |"),
        "{md}"
    );
    let csv = std::fs::read_to_string(out.join("trials.csv")).unwrap();
    assert!(
        csv.contains("barrett/small_diameter/none/speed_m_s=0.2/r0"),
        "{csv}"
    );
    // A bad value is refused before anything runs, naming the file and the field.
    let bad = write(
        &d,
        "bad.json",
        r#"{"version": 1, "name": "bad", "hands": ["barrett"], "scenes": ["pinch"], "param_grid": {"speed_m_s": [0]}}"#,
    );
    let (code, _, err) = graspmap(&[
        "sweep",
        bad.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("bad.json: param_grid.speed_m_s[0]: speed_m_s must be in (0, 5]"),
        "{err}"
    );
}

#[test]
fn list_names_hands_preshapes_and_scenes() {
    let (code, out, _) = graspmap(&["list"]);
    assert_eq!(code, 0);
    for want in [
        "hand barrett",
        "hand karlsruhe",
        "hand human",
        "wrap",
        "scene pinch",
        "grasp 9 Pinch",
    ] {
        assert!(out.contains(want), "{want}: {out}");
    }
}

/// A `scenes/` folder in `d` beside copies of the objects the Large Diameter scene names (its
/// `../objects/...` paths resolve there); returns the scenes folder.
fn large_diameter_scene_dir(d: &std::path::Path) -> std::path::PathBuf {
    let scenes = d.join("scenes");
    std::fs::create_dir_all(&scenes).unwrap();
    let objects = d.join("objects");
    std::fs::create_dir_all(&objects).unwrap();
    for f in [
        "table.urdf",
        "table.json",
        "large_cylinder.urdf",
        "large_cylinder.json",
    ] {
        std::fs::copy(repo().join("objects").join(f), objects.join(f)).unwrap();
    }
    scenes
}

/// Issue «Physically faithful grasps» #9: scenes started in penetration. `validate` of a scene
/// now checks every robot hand's start pose against the object and fixtures.
#[test]
fn validate_scene_reports_a_start_pose_in_collision() {
    let (code, out, err) = graspmap(&["validate", "scenes/large_diameter.json"]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(
        out.contains("start pose of barrett: clear")
            && out.contains("start pose of karlsruhe: clear"),
        "{out}"
    );
    // A slab where the Barrett's start pose is: the scene still loads (the object is clear of
    // it) but the approach would start in collision.
    let mut v: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(repo().join("scenes/large_diameter.json")).unwrap(),
    )
    .unwrap();
    v["fixtures"].as_array_mut().unwrap().push(
        serde_json::json!({"urdf": "../objects/table.urdf", "pose": {"xyz": [-0.75, 0, 0.06]}}),
    );
    let d = setup("cli_start_pose");
    let scenes = large_diameter_scene_dir(&d);
    let p = write(&scenes, "blocked.json", &v.to_string());
    let (code, _, err) = graspmap(&["validate", p.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("blocked.json: hand 'barrett'") && err.contains("mm inside"),
        "{err}"
    );
}

/// The human reference is built where the scene puts the palm, in its open preshape: a palm
/// placed inside the object is reported like a robot's start pose in collision.
#[test]
fn validate_scene_reports_a_human_reference_that_starts_inside_its_object() {
    let (code, out, err) = graspmap(&["validate", "scenes/large_diameter.json"]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(
        out.contains("start pose of the human reference: clear"),
        "{out}"
    );
    let mut v: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(repo().join("scenes/large_diameter.json")).unwrap(),
    )
    .unwrap();
    // 5 mm nearer the can's axis: the palm pad starts 5 mm inside the can.
    v["human_palm_in_object"]["xyz"][0] = serde_json::json!(-0.028);
    let d = setup("cli_human_start_pose");
    let scenes = large_diameter_scene_dir(&d);
    let p = write(&scenes, "pressed.json", &v.to_string());
    let (code, _, err) = graspmap(&["validate", p.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("pressed.json: the human reference: its start pose")
            && err.contains("5.0 mm inside"),
        "{err}"
    );
}

#[test]
fn reference_draws_the_human_grasp_and_never_over_its_inputs() {
    let d = setup("cli_reference");
    let png = d.join("ld.png");
    let (code, out, err) = graspmap(&[
        "reference",
        "scenes/large_diameter.json",
        "--size",
        "160x120",
        "--view",
        "270,0",
        "--view",
        "30,30",
        "--out",
        png.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{out}{err}");
    // The palm and the thumb of a Large Diameter wrap, with their forces.
    assert!(
        out.contains("palm_pad") && out.contains("thumb_dist"),
        "{out}"
    );
    let bytes = std::fs::read(&png).unwrap();
    let be = |i: usize| u32::from_be_bytes(bytes[i..i + 4].try_into().unwrap());
    assert_eq!(
        (be(16), be(20)),
        (2 * 160 + 2, 120),
        "two views side by side"
    );
    // Its input is never its output.
    let scenes = large_diameter_scene_dir(&d);
    let scene = scenes.join("ld.json");
    std::fs::copy(repo().join("scenes/large_diameter.json"), &scene).unwrap();
    let before = std::fs::read(&scene).unwrap();
    let (code, _, err) = graspmap(&[
        "reference",
        scene.to_str().unwrap(),
        "--out",
        scene.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("the scene"), "{err}");
    assert_eq!(std::fs::read(&scene).unwrap(), before);
    // A folder that is not there is named as the user wrote it (not our temp file).
    let nowhere = d.join("missing").join("x.png");
    let (code, _, err) = graspmap(&[
        "reference",
        "scenes/pinch.json",
        "--out",
        nowhere.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains(&format!("{}:", nowhere.display())) && !err.contains(".tmp"),
        "{err}"
    );
}

#[test]
fn converge_refuses_to_overwrite_its_spec() {
    let d = setup("cli_converge_out");
    let spec = write(
        &d,
        "s.json",
        r#"{"version": 1, "name": "s", "hands": ["barrett"], "scenes": ["pinch"]}"#,
    );
    let before = std::fs::read(&spec).unwrap();
    let (code, _, err) = graspmap(&[
        "converge",
        spec.to_str().unwrap(),
        "--out",
        spec.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("is the sweep spec"), "{err}");
    assert_eq!(std::fs::read(&spec).unwrap(), before);
    let (code, _, err) = graspmap(&[
        "converge",
        spec.to_str().unwrap(),
        "--json",
        spec.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--json") && err.contains("is the sweep spec"),
        "{err}"
    );
    let t = d.join("t.md");
    let (code, _, err) = graspmap(&[
        "converge",
        spec.to_str().unwrap(),
        "--out",
        t.to_str().unwrap(),
        "--json",
        t.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("is also --out"), "{err}");
    assert_eq!(std::fs::read(&spec).unwrap(), before);
    assert!(!t.exists());
}

/// `converge --json` writes the study a program can read: each trial's class per setting, the
/// verdicts, and the hand x scene group counting the same runs as the table.
#[test]
fn converge_writes_the_study_as_json() {
    let d = setup("cli_converge_json");
    let spec = write(
        &d,
        "s.json",
        r#"{"version": 1, "name": "s", "hands": ["barrett"], "scenes": ["pinch"],
            "rho_m": [], "hold_test": false}"#,
    );
    let (md, js) = (d.join("t.md"), d.join("t.json"));
    let (code, out, err) = graspmap(&[
        "converge",
        spec.to_str().unwrap(),
        "--out",
        md.to_str().unwrap(),
        "--json",
        js.to_str().unwrap(),
    ]);
    assert!(code == 0 || code == 1, "{err}");
    assert!(out.contains("hand x scene rows agree"), "{out}");
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&js).unwrap()).unwrap();
    let rows = v["study"]["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0]["id"], "barrett/pinch/none/r0");
    let classes = rows[0]["classes"].as_array().unwrap();
    assert_eq!(classes.len(), 4);
    assert_eq!(v["study"]["settings"].as_array().unwrap().len(), 4);
    assert_eq!(code, (rows[0]["converged"] != true) as i32);
    // One repeat: no ensembles; one hand x scene group over the one trial.
    assert_eq!(v["ensembles"].as_array().unwrap().len(), 0);
    let g = &v["hand_scenes"][0];
    assert_eq!(
        (g["key"].as_str(), g["runs"].as_u64()),
        (Some("barrett/pinch"), Some(1))
    );
    let scored: Vec<u64> = rows[0]["position_mm"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| !p.is_null() as u64)
        .collect();
    let gs: Vec<u64> = g["scored"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap())
        .collect();
    assert_eq!(gs, scored);
    assert!(std::fs::read_to_string(&md)
        .unwrap()
        .contains("By hand × scene"));
}

/// `converge --hand/--scene` studies a part of a spec: the same rows as a spec written with only
/// that hand and scene; a name the spec lacks is a usage error that writes nothing.
#[test]
fn converge_studies_the_hands_and_scenes_it_is_given() {
    let d = setup("cli_converge_only");
    let both = write(
        &d,
        "both.json",
        r#"{"version": 1, "name": "s", "hands": ["barrett", "karlsruhe"],
            "scenes": ["pinch", "power_sphere"], "rho_m": [], "hold_test": false}"#,
    );
    let one = write(
        &d,
        "one.json",
        r#"{"version": 1, "name": "s", "hands": ["barrett"], "scenes": ["pinch"],
            "rho_m": [], "hold_test": false}"#,
    );
    let (a, b) = (d.join("a.json"), d.join("b.json"));
    let (code, _, err) = graspmap(&[
        "converge",
        both.to_str().unwrap(),
        "--hand",
        "barrett",
        "--scene",
        "pinch",
        "--json",
        a.to_str().unwrap(),
    ]);
    assert!(code == 0 || code == 1, "{err}");
    let (code_one, _, err) = graspmap(&[
        "converge",
        one.to_str().unwrap(),
        "--json",
        b.to_str().unwrap(),
    ]);
    assert_eq!(code, code_one, "{err}");
    let rows = |p: &std::path::Path| {
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap();
        (v["study"]["rows"].clone(), v["hand_scenes"].clone())
    };
    let (ra, ga) = rows(&a);
    assert_eq!(ra.as_array().unwrap().len(), 1);
    assert_eq!(ra[0]["id"], "barrett/pinch/none/r0");
    assert_eq!((ra, ga), rows(&b));
    let c = d.join("c.json");
    let (code, _, err) = graspmap(&[
        "converge",
        both.to_str().unwrap(),
        "--scene",
        "precision_disc",
        "--json",
        c.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--scene precision_disc") && err.contains("pinch, power_sphere"),
        "{err}"
    );
    assert!(!c.exists());
}

/// `converge --param` studies the spec with a parameter changed: the same study as a spec whose
/// `params` set it, named in the table and the JSON; an unknown parameter is a usage error that
/// writes nothing.
#[test]
fn converge_studies_a_spec_with_a_parameter_changed() {
    let d = setup("cli_converge_param");
    let plain = write(
        &d,
        "plain.json",
        r#"{"version": 1, "name": "s", "hands": ["barrett"], "scenes": ["pinch"],
            "rho_m": [], "hold_test": false}"#,
    );
    let with = write(
        &d,
        "with.json",
        r#"{"version": 1, "name": "s", "hands": ["barrett"], "scenes": ["pinch"],
            "rho_m": [], "hold_test": false, "params": {"dt": 0.003}}"#,
    );
    let study = |args: &[&str], json: &std::path::Path| {
        let mut a = vec!["converge"];
        a.extend_from_slice(args);
        a.extend(["--json", json.to_str().unwrap()]);
        let (code, out, err) = graspmap(&a);
        assert!(code == 0 || code == 1, "{err}");
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(json).unwrap()).unwrap();
        (v, out)
    };
    let (flag, out) = study(
        &[plain.to_str().unwrap(), "--param", "dt=0.003"],
        &d.join("flag.json"),
    );
    assert!(
        out.contains("Parameters over the defaults: dt = 0.003."),
        "{out}"
    );
    assert_eq!(flag["params"]["dt"], 0.003);
    let (spec, _) = study(&[with.to_str().unwrap()], &d.join("spec.json"));
    assert_eq!(flag["study"], spec["study"]);
    let (none, _) = study(&[plain.to_str().unwrap()], &d.join("none.json"));
    assert_ne!(
        flag["study"]["rows"][0]["position_mm"], none["study"]["rows"][0]["position_mm"],
        "dt 3 ms is not the default 1/480 s"
    );
    let bad = d.join("bad.json");
    let (code, _, err) = graspmap(&[
        "converge",
        plain.to_str().unwrap(),
        "--param",
        "dtt=0.003",
        "--json",
        bad.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("unknown parameter 'dtt'"), "{err}");
    assert!(!bad.exists());
}

/// `converge --compare EARLIER.json` says which trials an earlier study converged that this one
/// does not (and the other way round), whose class at the defaults changed, and which trials
/// only one of them has; a file that is not a study is refused before any physics, naming it,
/// and the earlier study is never overwritten.
#[test]
fn converge_compares_with_an_earlier_study() {
    let d = setup("cli_converge_compare");
    let spec = write(
        &d,
        "s.json",
        r#"{"version": 1, "name": "s", "hands": ["barrett"], "scenes": ["pinch"],
            "rho_m": [], "hold_test": false}"#,
    );
    let first = d.join("first.json");
    let (code, _, err) = graspmap(&[
        "converge",
        spec.to_str().unwrap(),
        "--json",
        first.to_str().unwrap(),
    ]);
    assert!(code == 0 || code == 1, "{err}");
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&first).unwrap()).unwrap();
    let converged = v["study"]["rows"][0]["converged"].as_bool().unwrap();
    // An earlier study that differs: the trial's verdict flipped, its class at the defaults
    // another outcome, and a trial this spec does not have.
    let mut e = v.clone();
    let id = "barrett/pinch/none/r0";
    e["study"]["rows"][0]["converged"] = serde_json::json!(!converged);
    e["study"]["rows"][0]["classes"][0]["outcome"] = serde_json::json!("missed");
    let mut extra = e["study"]["rows"][0].clone();
    extra["id"] = serde_json::json!("karlsruhe/pinch/none/r0");
    e["study"]["rows"].as_array_mut().unwrap().push(extra);
    let earlier = write(&d, "earlier.json", &e.to_string());
    let before = std::fs::read(&earlier).unwrap();
    let second = d.join("second.json");
    let (code, out, err) = graspmap(&[
        "converge",
        spec.to_str().unwrap(),
        "--compare",
        earlier.to_str().unwrap(),
        "--json",
        second.to_str().unwrap(),
    ]);
    assert!(code == 0 || code == 1, "{err}");
    assert!(out.contains("(1 trial in both)"), "{out}");
    assert!(
        out.contains("only in") && out.contains("karlsruhe/pinch/none/r0"),
        "{out}"
    );
    let w: serde_json::Value = serde_json::from_slice(&std::fs::read(&second).unwrap()).unwrap();
    let diff = &w["compare"]["diff"];
    let ids = |k: &str| diff[k].clone();
    let (lost, gained) = if converged {
        (serde_json::json!([]), serde_json::json!([id]))
    } else {
        (serde_json::json!([id]), serde_json::json!([]))
    };
    assert_eq!((ids("lost"), ids("gained")), (lost, gained), "{diff}");
    assert_eq!(ids("class_changed"), serde_json::json!([id]));
    assert_eq!(
        ids("only_earlier"),
        serde_json::json!(["karlsruhe/pinch/none/r0"])
    );
    assert_eq!(
        diff["converged"],
        serde_json::json!([!converged as u8, converged as u8])
    );
    assert_eq!(std::fs::read(&earlier).unwrap(), before);
    // The same study against itself: nothing moved, and no "compare" key without --compare.
    let (code, _, err) = graspmap(&[
        "converge",
        spec.to_str().unwrap(),
        "--compare",
        first.to_str().unwrap(),
        "--json",
        second.to_str().unwrap(),
    ]);
    assert!(code == 0 || code == 1, "{err}");
    let w: serde_json::Value = serde_json::from_slice(&std::fs::read(&second).unwrap()).unwrap();
    for k in [
        "lost",
        "gained",
        "class_changed",
        "only_earlier",
        "only_now",
    ] {
        assert_eq!(w["compare"]["diff"][k], serde_json::json!([]), "{k}");
    }
    assert!(v.get("compare").is_none());
    // Not a study, a missing file, and the study as the output: refused, naming the file,
    // before the physics runs, writing nothing.
    let not_study = write(&d, "not.json", r#"{"study": {"settings": []}}"#);
    let bad_row = write(
        &d,
        "row.json",
        r#"{"study": {"rows": [{"id": "a/b/none/r0"}]}}"#,
    );
    let third = d.join("third.json");
    for (bad, says) in [
        (not_study.clone(), "no study.rows".to_string()),
        (
            bad_row,
            "study.rows[0] ('a/b/none/r0'): missing field".to_string(),
        ),
        (
            d.join("missing.json"),
            format!("{}:", d.join("missing.json").display()),
        ),
    ] {
        let (code, _, err) = graspmap(&[
            "converge",
            spec.to_str().unwrap(),
            "--compare",
            bad.to_str().unwrap(),
            "--json",
            third.to_str().unwrap(),
        ]);
        assert_eq!(code, 2, "{err}");
        assert!(
            err.contains(&says) && err.contains(bad.to_str().unwrap()),
            "{err}"
        );
        assert!(!third.exists());
    }
    let (code, _, err) = graspmap(&[
        "converge",
        spec.to_str().unwrap(),
        "--compare",
        earlier.to_str().unwrap(),
        "--json",
        earlier.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("is the --compare study"), "{err}");
    assert_eq!(std::fs::read(&earlier).unwrap(), before);
}

#[test]
fn data_folders_are_found_from_any_working_directory() {
    // From a directory without hands/ or scenes/, the binary finds the checkout it was built
    // from (or $GRASPMAP_HOME); a folder that exists nowhere is named in the error.
    let d = setup("cli_elsewhere");
    let out = Command::new(env!("CARGO_BIN_EXE_graspmap"))
        .args(["list"])
        .current_dir(&d)
        .env_remove("GRASPMAP_HOME")
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{text}");
    assert!(
        text.contains("hand barrett") && text.contains("scene pinch"),
        "{text}"
    );
    let out = Command::new(env!("CARGO_BIN_EXE_graspmap"))
        .args([
            "--hands-dir",
            "/no/such/hands",
            "run",
            "--scene",
            "x.json",
            "--hand",
            "barrett",
        ])
        .current_dir(&d)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("/no/such/hands") && err.contains("does not exist"),
        "{err}"
    );
    let (code, out, err) = graspmap(&[
        "close",
        "--hand",
        "barrett",
        "--preshape",
        "wrap",
        "--object",
        "objects/large_cylinder.urdf",
        "--gap-mm",
        "-1",
    ]);
    assert_eq!(code, 0, "negative numbers are values: {err}");
    assert!(out.contains("f3"), "{out}");
}

/// `graspmap run` of a shipped scene with the Barrett hand and an object error (`0`: none);
/// asserts it exits 0 and returns its text.
fn run_barrett(scene: &str, error: &str) -> String {
    let path = format!("scenes/{scene}.json");
    let (code, out, err) = graspmap(&[
        "run",
        "--scene",
        &path,
        "--hand",
        "barrett",
        "--object-error",
        error,
    ]);
    assert_eq!(code, 0, "{scene} {error}: {out}{err}");
    out
}

/// The number printed right after `label` in `run`'s text.
fn number_after(out: &str, label: &str) -> f32 {
    let l = out.lines().find(|l| l.contains(label)).unwrap();
    let t = &l[l.find(label).unwrap() + label.len()..];
    t.split_whitespace().next().unwrap().parse().unwrap()
}

/// A squeezed object that creeps up beyond the lift is flagged, not silently "held": Barrett
/// Power Sphere rises far more than the 10 cm lift (the arm's motors solved twice per substep,
/// docs/rapier-notes.md §5.21); a can held by Barrett Large Diameter follows the arm and is
/// not flagged.
#[test]
fn an_object_that_climbs_out_of_the_squeeze_is_flagged() {
    let rise = |out: &str| number_after(out, "object rose");
    // At the defaults Barrett Power Sphere 5 cm off at 120 deg rises ~18 mm beyond the lift;
    // Barrett Large Diameter follows the arm.
    for (scene, error, climbs) in [
        ("power_sphere", "5cm@120deg", true),
        ("large_diameter", "0", false),
    ] {
        let out = run_barrett(scene, error);
        assert!(out.contains("-> held"), "{scene}:\n{out}");
        assert_eq!(rise(&out) > 105.0, climbs, "{scene}:\n{out}");
        assert!(out.contains(&format!("object_climbed {climbs}")), "{out}");
    }
}

/// A miss is reported with how far it missed: the hand–object clearance at the end of closing
/// (issue «Physically faithful grasps»), 0 for a grasp that touches.
#[test]
fn a_miss_reports_its_closing_clearance() {
    let clearance = |out: &str| number_after(out, "clearance at the end");
    let out = run_barrett("small_diameter", "5cm@60deg");
    assert!(out.contains("no_contact true"), "{out}");
    assert!(clearance(&out) > 20.0, "{out}");
    // The class the sweep counts it in (trials.csv of results/default), not the hold test's
    // "dropped": the fingers shoved the handle away before the end of closing.
    assert!(out.contains("\n  outcome: pushed_away ("), "{out}");
    assert!(out.contains("-> nothing in the hand"), "{out}");
    // Never touched at all: a miss.
    let out = run_barrett("pinch", "5cm@0deg");
    assert!(out.contains("\n  outcome: missed ("), "{out}");
    assert!(clearance(&out) > 0.0, "{out}");
    let out = run_barrett("small_diameter", "0");
    assert!(out.contains("no_contact false"), "{out}");
    assert_eq!(clearance(&out), 0.0, "{out}");
    assert!(out.contains("\n  outcome: held ("), "{out}");
}

/// A shove the robot did not feel is on the record: with the believed can 43 mm to the side,
/// Barrett Large Diameter's approach passes it, F1's proximal link (no pad, and pushed along
/// the finger so its joint feels nothing; 0.3 kg on the table is far below the wrist guard)
/// drives the can along before closing when the arm's external-force touch is off
/// (`wrist_touch_n=0`); at the default it is felt and the can stays. On the approach line the
/// palm pad meets it first and the approach stops.
#[test]
fn an_unsensed_shove_before_closing_is_reported() {
    let (code, out, err) = graspmap(&[
        "run",
        "--scene",
        "scenes/large_diameter.json",
        "--hand",
        "barrett",
        "--object-error",
        "5cm@60deg",
        "--param",
        "wrist_touch_n=0",
    ]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(
        out.contains("first contact: none during the approach"),
        "{out}"
    );
    assert!(
        number_after(&out, "object before closing: moved") > 50.0,
        "{out}"
    );
    assert!(out.contains("first touched by f1_prox at t = "), "{out}");
    // The wrist felt the can push back, but less than its 30 N guard.
    let felt = number_after(&out, "wrist sensor on the approaches: at most");
    assert!(felt > 1.0 && felt < 30.0, "{out}");
    let out = run_barrett("large_diameter", "5cm@60deg");
    assert!(
        out.contains("first contact: wrist ((external force))"),
        "{out}"
    );
    assert!(
        number_after(&out, "object before closing: moved") < 1.0,
        "{out}"
    );
    let out = run_barrett("large_diameter", "0");
    assert!(out.contains("first contact: palm_pad (palm)"), "{out}");
    assert!(
        number_after(&out, "object before closing: moved") < 1.0,
        "{out}"
    );
    assert!(out.contains("first touched by palm_pad at t = "), "{out}");
}

/// `graspmap audit`: every physical-faithfulness criterion is computed from the records, a
/// violation is named with its trial and figure and makes the exit code 1, and a sweep whose
/// records meet every criterion exits 0.
#[test]
fn audit_names_each_violation_and_fails_on_it() {
    use graspmap::trial::{Outcome, TrialRecord};
    let d = setup("audit");
    let text = r#"{"version": 1, "name": "audit", "hands": ["barrett"], "scenes": ["small_diameter"], "include_no_error": true, "rho_m": [0.05], "directions": 1, "seed": 5}"#;
    run_small_sweep(text, &d, false);
    let records = graspmap::sweep::compare::read_records(&d).unwrap();
    assert_eq!(records.len(), 2);
    // Write a copy of the folder whose records are made to pass, or to fail one criterion.
    let variant = |name: &str, edit: &dyn Fn(&mut TrialRecord)| -> PathBuf {
        let v = d.join(name);
        std::fs::create_dir_all(v.join("trials")).unwrap();
        std::fs::copy(d.join("sweep.json"), v.join("sweep.json")).unwrap();
        for r in &records {
            let mut r = r.clone();
            // Benign figures everywhere, then the edit.
            r.outcome = if r.plan.class == "none" {
                Outcome::Held
            } else {
                Outcome::Dropped
            };
            r.peak_fixture_force_n = 10.0;
            r.max_penetration_m = 0.001;
            r.object_shift_close_m = 0.002;
            r.object_shift_before_close_m = 0.0;
            r.unmatched_human.clear();
            r.flags.clear();
            r.start_penetration_m = 0.0;
            edit(&mut r);
            let f = v
                .join("trials")
                .join(format!("{}.json", TrialRecord::file_stem(&r.plan.id)));
            std::fs::write(f, serde_json::to_string(&r).unwrap()).unwrap();
        }
        v
    };
    let s = |p: &Path| p.to_string_lossy().into_owned();
    let good = variant("good", &|_| {});
    let (code, out, err) = graspmap(&["audit", &s(&good)]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("Audit: 10 of 10 criteria hold"), "{out}");
    type Edit<'a> = &'a dyn Fn(&mut TrialRecord);
    let cases: [(&str, Edit, &str); 5] = [
        (
            "shove",
            &|r| {
                if r.plan.class == "none" {
                    r.object_shift_before_close_m = 0.0234
                }
            },
            "object moved < 10 mm before the hand closed (approach, replans) | 1 (perfect data) | 0 | 1 | **no** | barrett/small_diameter/none/r0: 23.4 mm",
        ),
        (
            "deep",
            &|r| {
                if r.plan.class == "none" {
                    r.max_penetration_m = 0.0051
                }
            },
            "no penetration deeper than 2 mm | 1 (perfect data) | 0 | 1 | **no** | barrett/small_diameter/none/r0: 5.1 mm",
        ),
        (
            "stand",
            &|r| {
                if r.plan.class == "none" {
                    r.peak_fixture_force_n = 412.0
                }
            },
            "barrett/small_diameter/none/r0: 412.0 N",
        ),
        (
            "drop",
            &|r| {
                if r.plan.class == "none" {
                    r.outcome = Outcome::PushedAway
                }
            },
            "held the 10 cm lift | 1 (perfect data) | 0 | 1 | **no** | barrett/small_diameter/none/r0: pushed_away",
        ),
        (
            "launch",
            &|r| {
                if r.plan.class != "none" {
                    r.flags = vec!["object_fell".into()];
                    r.object_peak_speed_close_m_s = 3.17;
                }
            },
            "left the table at 3.17 m/s",
        ),
    ];
    for (name, edit, want) in cases {
        let v = variant(name, edit);
        let (code, out, err) = graspmap(&["audit", &s(&v)]);
        assert_eq!(code, 1, "{name}: {out}{err}");
        assert!(out.contains(want), "{name}: {out}");
        assert!(
            out.contains("Audit: 9 of 10 criteria hold"),
            "{name}: {out}"
        );
    }
    // A folder without records is a usage error naming it.
    let (code, _, err) = graspmap(&["audit", &s(&d.join("good/trials"))]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("trials"), "{err}");
}

/// `run --check-timestep` runs the trial again at dt/2 (what that run gives on its own) and says
/// whether the result survives; the human hand, which has no reference to be scored against, is
/// refused.
#[test]
fn run_checks_a_trial_at_half_the_timestep() {
    let base: Vec<&str> = "run --scene scenes/pinch.json --hand barrett --no-hold"
        .split(' ')
        .collect();
    let with = |extra: &[&str]| {
        let args: Vec<&str> = base.iter().chain(extra).copied().collect();
        let (code, out, err) = graspmap(&args);
        assert_eq!(code, 0, "{out}{err}");
        out
    };
    // 0.002 s halves exactly to the f32 0.001 s.
    let checked = with(&["--param", "dt=0.002", "--check-timestep"]);
    let verdict = |text: &str| -> String {
        text.lines()
            .find_map(|l| l.strip_prefix("timestep check: "))
            .unwrap_or_else(|| panic!("{text}"))
            .to_string()
    };
    let line = verdict(&checked);
    // What the check found at dt/2 is what the trial gives when run at dt/2 itself.
    let half = verdict(&with(&["--param", "dt=0.001", "--check-timestep"]));
    let at_half = line.split(" at dt, ").nth(1).unwrap();
    let at_dt_of_half = half.split(" at dt, ").next().unwrap();
    assert!(
        at_half.starts_with(&format!("{at_dt_of_half} at dt/2")),
        "{line}\n{half}"
    );
    assert!(line.contains(" mm / "), "{line}");
    assert!(
        line.ends_with("-> survives (the result counts)")
            || line.ends_with("-> does not survive (unresolved: a table would leave it out)"),
        "{line}"
    );
    let human: Vec<&str> = "run --scene scenes/pinch.json --hand human --check-timestep"
        .split(' ')
        .collect();
    let (code, _, err) = graspmap(&human);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--check-timestep") && err.contains("human"),
        "{err}"
    );
}
