//! Malformed URDF, hand, scene and object files give errors that name the file and the
//! element; nothing panics.
use super::util::*;
use graspmap::model::urdf::compile_str;
use graspmap::model::{HandModel, Scene};
use std::path::Path;

const GOOD: &str = r#"<robot name="r">
  <link name="a"><inertial><origin xyz="0 0 0"/><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <link name="b"><inertial><origin xyz="0 0 0"/><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
    <collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>
  <joint name="j" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0 0 0.1"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="1" effort="1" velocity="1"/></joint>
</robot>"#;

fn err(text: &str) -> String {
    match compile_str(text, Path::new("t.urdf")) {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn good_urdf_compiles() {
    let t = compile_str(GOOD, Path::new("t.urdf")).unwrap();
    assert_eq!(t.actuated().count(), 1);
    assert_eq!(t.link_ref(t.root).name, "a");
}

#[test]
fn bad_xml_is_rejected_with_the_file_name() {
    let e = err("<robot name='r'><link name='a'>");
    assert!(e.starts_with("t.urdf:"), "{e}");
}

#[test]
fn joint_lower_above_upper_is_rejected() {
    let e = err(&GOOD.replace(r#"lower="0" upper="1""#, r#"lower="1.2" upper="0.4""#));
    assert!(
        e.contains("joint 'j'") && e.contains("lower 1.2 > upper 0.4"),
        "{e}"
    );
}

#[test]
fn missing_link_is_rejected() {
    let e = err(&GOOD.replace(r#"<child link="b"/>"#, r#"<child link="nope"/>"#));
    assert!(
        e.contains("joint 'j'") && e.contains("missing link 'nope'"),
        "{e}"
    );
}

#[test]
fn joint_loop_is_rejected() {
    let looped = GOOD.replace(
        "</robot>",
        r#"<joint name="back" type="fixed"><parent link="b"/><child link="a"/></joint></robot>"#,
    );
    let e = err(&looped);
    assert!(e.contains("loop"), "{e}");
}

#[test]
fn negative_mass_is_rejected() {
    let e = err(&GOOD.replacen(r#"<mass value="1"/>"#, r#"<mass value="-2"/>"#, 1));
    assert!(e.contains("link 'a'") && e.contains("mass"), "{e}");
}

#[test]
fn nan_origin_is_rejected() {
    let e = err(&GOOD.replace(r#"<origin xyz="0 0 0.1"/>"#, r#"<origin xyz="0 NaN 0.1"/>"#));
    assert!(e.contains("joint 'j'") && e.contains("non-finite"), "{e}");
}

#[test]
fn unknown_mesh_is_rejected() {
    let e = err(&GOOD.replace(
        r#"<box size="0.1 0.1 0.1"/>"#,
        r#"<mesh filename="meshes/none.stl"/>"#,
    ));
    assert!(
        e.contains("link 'b' collision 0") && e.contains("not found"),
        "{e}"
    );
}

#[test]
fn mimic_of_missing_joint_is_rejected() {
    let e = err(&GOOD.replace(
        "</joint>",
        r#"<mimic joint="ghost" multiplier="0.5"/></joint>"#,
    ));
    assert!(
        e.contains("joint 'j'") && e.contains("missing joint 'ghost'"),
        "{e}"
    );
}

#[test]
fn nonstandard_capsule_is_rejected() {
    let e = err(&GOOD.replace(
        r#"<box size="0.1 0.1 0.1"/>"#,
        r#"<capsule radius="0.01" length="0.1"/>"#,
    ));
    assert!(e.contains("not standard URDF"), "{e}");
}

#[test]
fn moving_link_without_mass_is_rejected() {
    let e = err(&GOOD
        .replacen(r#"<mass value="1"/>"#, r#"<mass value="0"/>"#, 2)
        .replacen(r#"<mass value="0"/>"#, r#"<mass value="1"/>"#, 1));
    assert!(e.contains("link 'b'") && e.contains("no <inertial>"), "{e}");
}

/// Copies a shipped hand, replaces the first `from` in one of its files and returns the load error.
fn broken_hand_error(test: &str, hand: &str, file: &str, from: &str, to: &str) -> String {
    let d = setup(test);
    let h = copy_hand(hand, &d);
    let text = std::fs::read_to_string(h.join(file)).unwrap();
    assert!(text.contains(from), "{file} has no '{from}'");
    std::fs::write(h.join(file), text.replacen(from, to, 1)).unwrap();
    HandModel::load(&h).unwrap_err().to_string()
}

#[test]
fn hand_json_unknown_field_is_rejected() {
    let e = broken_hand_error(
        "hand_unknown_field",
        "barrett",
        "hand.json",
        "{",
        "{\n  \"colour\": \"red\",",
    );
    assert!(
        e.contains("hand.json") && e.contains("unknown field `colour`"),
        "{e}"
    );
}

/// A negative joint damping in hand.json is named with its field, hand-level and per joint.
#[test]
fn hand_json_negative_damping_is_rejected() {
    let e = broken_hand_error(
        "hand_negative_damping",
        "barrett",
        "hand.json",
        "\"close_damping\": 2.0,\n    \"damping\": 0.3",
        "\"close_damping\": 2.0,\n    \"damping\": -0.3",
    );
    assert!(
        e.contains("hand.json") && e.contains("gains.damping"),
        "{e}"
    );
    let e = broken_hand_error(
        "joint_negative_damping",
        "barrett",
        "hand.json",
        "\"close_damping\": 5.0,\n      \"damping\": 0.3",
        "\"close_damping\": 5.0,\n      \"damping\": -1",
    );
    assert!(e.contains("joint_gains 'f1_j1'.damping"), "{e}");
}

#[test]
fn mapping_to_unknown_preshape_is_rejected() {
    let e = broken_hand_error(
        "mapping_unknown_preshape",
        "barrett",
        "mapping.json",
        "\"wrap\"",
        "\"hook\"",
    );
    assert!(
        e.contains("mapping.json") && e.contains("unknown preshape 'hook'"),
        "{e}"
    );
}

#[test]
fn preshape_value_outside_limits_is_rejected() {
    let e = broken_hand_error(
        "preshape_limits",
        "barrett",
        "preshapes.json",
        "\"f1_j1\": 0.0",
        "\"f1_j1\": 9.0",
    );
    assert!(
        e.contains("preshapes.json") && e.contains("outside the joint limits"),
        "{e}"
    );
}

fn scene_with(dir: &Path, edit: impl Fn(String) -> String) -> String {
    let text = std::fs::read_to_string(repo().join("scenes/pinch.json")).unwrap();
    let text = edit(text).replace("../objects/", &format!("{}/objects/", repo().display()));
    let p = write(dir, "s.json", &text);
    Scene::load(&p).unwrap_err().to_string()
}

#[test]
fn scene_unknown_field_is_rejected() {
    let d = setup("scene_unknown");
    let e = scene_with(&d, |t| {
        t.replacen("\"version\": 1,", "\"version\": 1, \"lighting\": 3,", 1)
    });
    assert!(
        e.contains("s.json") && e.contains("unknown field `lighting`"),
        "{e}"
    );
}

#[test]
fn scene_unknown_grasp_is_rejected() {
    let d = setup("scene_grasp");
    let e = scene_with(&d, |t| t.replacen("\"grasp\": 9", "\"grasp\": 3", 1));
    assert!(
        e.contains("grasp") && e.contains("unknown grasp type 3"),
        "{e}"
    );
}

#[test]
fn scene_infinite_pose_is_rejected() {
    let d = setup("scene_inf");
    let e = scene_with(&d, |t| {
        t.replacen("\"xyz\": [\n        0,", "\"xyz\": [\n        1e999,", 1)
    });
    assert!(e.contains("s.json"), "{e}");
}

#[test]
fn scene_missing_object_file_names_the_file() {
    let d = setup("scene_missing_obj");
    let e = scene_with(&d, |t| {
        t.replacen("small_block.urdf", "no_such_object.urdf", 1)
    });
    assert!(e.contains("no_such_object.urdf"), "{e}");
}

#[test]
fn every_shipped_file_validates() {
    for h in ["barrett", "karlsruhe", "human"] {
        let m = load_hand(h);
        assert!(
            m.palm_is_rigid(),
            "{h}: palm frame must be rigid with the base"
        );
        assert_eq!(m.mapping.len(), 6, "{h}: mapping must cover the six grasps");
    }
    for e in std::fs::read_dir(repo().join("scenes")).unwrap() {
        let p = e.unwrap().path();
        Scene::load(&p).unwrap_or_else(|e| panic!("{e}"));
    }
}

#[test]
fn preshape_target_that_breaks_a_mimic_limit_is_rejected() {
    // SVH middle DIP = 1.0454 × middle_distal with a 1.334 rad limit: 1.334 is unreachable.
    let e = broken_hand_error(
        "preshape_mimic_limit",
        "karlsruhe",
        "preshapes.json",
        "\"target\": 1.276",
        "\"target\": 1.334",
    );
    assert!(e.contains("mimic joint 'middle_dip'"), "{e}");
}

/// Issue «Physically faithful grasps» #9: the ball started 5.4 mm inside its solid stand. A
/// scene whose object starts inside a fixture is now an error naming the fixture and depth.
#[test]
fn scene_whose_object_starts_inside_a_fixture_is_rejected() {
    let d = setup("scene_in_fixture");
    let text = std::fs::read_to_string(repo().join("scenes/power_sphere.json"))
        .unwrap()
        .replace("../objects/", &format!("{}/objects/", repo().display()));
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let mut sunk = v.clone();
    sunk["object"]["pose"]["xyz"][2] = serde_json::json!(0.02464);
    let p = write(&d, "sunk.json", &sunk.to_string());
    let e = Scene::load(&p).unwrap_err().to_string();
    assert!(
        e.contains("sunk.json") && e.contains("fixtures[1]") && e.contains("ball_stand.urdf"),
        "{e}"
    );
    let ok = write(&d, "ok.json", &v.to_string());
    Scene::load(&ok).unwrap_or_else(|e| panic!("{e}"));
}
