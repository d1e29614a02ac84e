//! `graspmap hand init`: from a bare URDF to a hand folder that loads, validates (naming what
//! needs review) and closes on an object. Checked against the shipped hands' own hand.json (the
//! answers a human gave) and on a mesh gripper found through package://.
use super::util::*;
use graspmap::math::Vec3;
use graspmap::model::init::{scaffold, PALM_FRAME};
use graspmap::model::mesh::write_stl;
use graspmap::model::HandModel;
use std::collections::BTreeSet;
use std::process::Command;

fn graspmap(args: &[&str]) -> (i32, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_graspmap"))
        .args(args)
        .env_remove("ROS_PACKAGE_PATH")
        .current_dir(repo())
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// Real fingers in contact, from `close`'s "contacts: N points on fingers [a, b]" line.
fn fingers_in_contact(out: &str) -> BTreeSet<String> {
    let l = out
        .lines()
        .find(|l| l.contains("points on fingers"))
        .unwrap();
    let inner = &l[l.find('[').unwrap() + 1..l.find(']').unwrap()];
    inner
        .split(',')
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .collect()
}

#[test]
fn the_barrett_scaffold_matches_the_shipped_hand_and_closes_on_the_can() {
    let s = scaffold(&hand_dir("barrett").join("barrett.urdf")).unwrap();
    assert_eq!(s.palm_link, "base");
    assert_eq!(s.abduction, vec!["f1_j1".to_string()]);
    let closing: BTreeSet<&str> = s.closing.iter().map(|(j, _)| j.as_str()).collect();
    assert_eq!(closing, BTreeSet::from(["f1_j2", "f2_j2", "f3_j2"]));
    for (j, t) in &s.closing {
        assert_close(*t, 2.443, 1e-3, j);
    }
    // Each inferred finger holds the links of one shipped finger.
    let shipped = load_hand("barrett");
    let d = setup("init_barrett");
    let out = d.join("barrett_scaffold");
    let (code, text, err) = graspmap(&[
        "hand",
        "init",
        "hands/barrett/barrett.urdf",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{text}{err}");
    let h = HandModel::load(&out).unwrap();
    assert_eq!(h.fingers.len(), 4, "palm + three fingers");
    for f in shipped.fingers.iter().filter(|f| f.name != "palm") {
        let want: BTreeSet<String> = f
            .links
            .iter()
            .map(|l| shipped.tree.links[l.0].name.clone())
            .collect();
        assert!(
            h.fingers.iter().any(|g| {
                let got: BTreeSet<String> = g
                    .links
                    .iter()
                    .map(|l| h.tree.links[l.0].name.clone())
                    .collect();
                got == want
            }),
            "no scaffold finger holds exactly {want:?}"
        );
    }
    // The proposed palm frame is the one a human chose for the shipped hand.
    let (a, b) = (shipped.base_t_palm(), h.base_t_palm());
    assert!(
        (a.translation - b.translation).length() < 1e-3,
        "palm origin {:?} vs shipped {:?}",
        b.translation,
        a.translation
    );
    assert!(
        (a.rotation * Vec3::Z).dot(b.rotation * Vec3::Z) > 0.999,
        "palm normal"
    );
    assert_eq!(h.tree.links[h.palm.0].name, PALM_FRAME);
    // validate names what needs review; close wraps the can with all three fingers and the palm.
    let (code, text, _) = graspmap(&["validate", out.to_str().unwrap()]);
    assert_eq!(code, 0);
    assert!(
        text.contains("NEEDS REVIEW") && text.contains("palm frame"),
        "{text}"
    );
    let (code, text, err) = graspmap(&[
        "close",
        "--hand",
        out.to_str().unwrap(),
        "--preshape",
        "power",
        "--object",
        "objects/large_cylinder.urdf",
    ]);
    assert_eq!(code, 0, "{text}{err}");
    let f = fingers_in_contact(&text);
    assert!(f.len() >= 4 && f.contains("palm"), "{f:?}");
    // A second init into the same folder is refused and changes nothing.
    let before = std::fs::read(out.join("hand.json")).unwrap();
    let (code, _, err) = graspmap(&[
        "hand",
        "init",
        "hands/barrett/barrett.urdf",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("not empty"), "{err}");
    assert_eq!(std::fs::read(out.join("hand.json")).unwrap(), before);
}

#[test]
fn the_karlsruhe_scaffold_finds_five_fingers_and_the_palm_normal() {
    let s = scaffold(&hand_dir("karlsruhe").join("karlsruhe.urdf")).unwrap();
    assert_eq!(s.fingers.len(), 6, "palm + five digits: {:?}", s.fingers);
    let shipped = load_hand("karlsruhe");
    let d = setup("init_karlsruhe");
    let out = d.join("k");
    let (code, text, err) = graspmap(&[
        "hand",
        "init",
        "hands/karlsruhe/karlsruhe.urdf",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{text}{err}");
    let h = HandModel::load(&out).unwrap();
    let (a, b) = (shipped.base_t_palm(), h.base_t_palm());
    let cos = (a.rotation * Vec3::Z).dot(b.rotation * Vec3::Z);
    assert!(
        cos > 0.98,
        "palm normal within 11° of the shipped one: cos {cos}"
    );
    // The flexion joints close towards their upper limits (the SVH's flexion convention).
    for j in ["index_proximal", "middle_proximal", "ring", "pinky"] {
        let (_, t) = s.closing.iter().find(|(n, _)| n == j).unwrap();
        let lim = shipped.tree.joints[shipped.tree.joint(j).unwrap().0]
            .limit
            .unwrap();
        assert!(
            *t > lim.lower + 0.5 * (lim.upper - lim.lower),
            "{j} closes up: {t}"
        );
    }
}

fn box_mesh(dir: &std::path::Path, name: &str, lo: Vec3, hi: Vec3) {
    let v: Vec<Vec3> = (0..8)
        .map(|i| {
            Vec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            )
        })
        .collect();
    let t = [
        [0, 2, 1],
        [1, 2, 3],
        [4, 5, 6],
        [5, 7, 6],
        [0, 1, 4],
        [1, 5, 4],
        [2, 6, 3],
        [3, 6, 7],
        [0, 4, 2],
        [2, 4, 6],
        [1, 3, 5],
        [3, 7, 5],
    ];
    write_stl(&dir.join(name), &v, &t).unwrap();
}

#[test]
fn a_mesh_gripper_from_a_ros_package_is_scaffolded_and_grips() {
    let d = setup("init_gripper");
    let pkg = d.join("ws/toy_gripper_description");
    let meshes = pkg.join("meshes");
    std::fs::create_dir_all(&meshes).unwrap();
    std::fs::create_dir_all(pkg.join("urdf")).unwrap();
    box_mesh(
        &meshes,
        "base.stl",
        Vec3::new(-0.05, -0.06, -0.02),
        Vec3::new(0.05, 0.06, 0.0),
    );
    box_mesh(
        &meshes,
        "finger.stl",
        Vec3::new(-0.01, -0.006, 0.0),
        Vec3::new(0.01, 0.006, 0.09),
    );
    let inertial = r#"<inertial><mass value="0.05"/><inertia ixx="2e-5" iyy="2e-5" izz="2e-6" ixy="0" ixz="0" iyz="0"/></inertial>"#;
    let urdf = format!(
        r#"<?xml version="1.0"?>
<robot name="toy_gripper">
  <link name="hand"><inertial><mass value="0.5"/><inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><mesh filename="package://toy_gripper_description/meshes/base.dae"/></geometry></visual>
    <collision><geometry><mesh filename="package://toy_gripper_description/meshes/base.stl"/></geometry></collision></link>
  <link name="left_finger">{inertial}<collision><geometry><mesh filename="package://toy_gripper_description/meshes/finger.stl"/></geometry></collision></link>
  <link name="right_finger">{inertial}<collision><geometry><mesh filename="package://toy_gripper_description/meshes/finger.stl"/></geometry></collision></link>
  <joint name="left_joint" type="prismatic"><parent link="hand"/><child link="left_finger"/>
    <origin xyz="0 0.05 0"/><axis xyz="0 -1 0"/><limit lower="0" upper="0.045" effort="40" velocity="0.1"/></joint>
  <joint name="right_joint" type="prismatic"><parent link="hand"/><child link="right_finger"/>
    <origin xyz="0 -0.05 0"/><axis xyz="0 1 0"/><limit lower="0" upper="0.045" effort="40" velocity="0.1"/>
    <mimic joint="left_joint" multiplier="1" offset="0"/></joint>
</robot>
"#
    );
    let u = write(&pkg.join("urdf"), "toy_gripper.urdf", &urdf);
    let out = d.join("hands/toy");
    // Without the package root: the error names the URDF, the link and the mesh.
    let (code, _, err) = graspmap(&[
        "hand",
        "init",
        u.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("toy_gripper.urdf")
            && err.contains("link 'hand'")
            && err.contains("package://toy_gripper_description/meshes/base.stl"),
        "{err}"
    );
    assert!(!out.exists(), "nothing written on error");
    let ws = d.join("ws");
    let (code, text, err) = graspmap(&[
        "hand",
        "init",
        u.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--package-path",
        ws.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{text}{err}");
    assert!(
        text.contains("mean finger direction"),
        "two fingers: {text}"
    );
    let s = scaffold(&u);
    assert!(s.is_err(), "without the package path the library errs too");
    // The hand folder may ask for convex decompositions of its meshes; a wrong word is named.
    let hj = std::fs::read_to_string(out.join("hand.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&hj).unwrap();
    v["mesh_collision"] = "decompose_please".into();
    std::fs::write(out.join("hand.json"), v.to_string()).unwrap();
    let (code, _, err) = graspmap(&[
        "validate",
        out.to_str().unwrap(),
        "--package-path",
        d.join("ws").to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("hand.json") && err.contains("decompose_please"),
        "{err}"
    );
    v["mesh_collision"] = "decomposition".into();
    std::fs::write(out.join("hand.json"), v.to_string()).unwrap();
    // The scaffold loads (meshes through the package path) and the gripper closes on a block.
    let (code, text, err) = graspmap(&[
        "close",
        "--hand",
        out.to_str().unwrap(),
        "--preshape",
        "power",
        "--object",
        "objects/medium_cylinder.urdf",
        "--package-path",
        ws.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{text}{err}");
    let f = fingers_in_contact(&text);
    assert!(
        f.contains("left_finger") && f.contains("right_finger"),
        "both jaws touch: {f:?}\n{text}"
    );
}

#[test]
fn the_shipped_franka_gripper_loads_its_stl_meshes_and_grips_with_both_jaws() {
    let h = load_hand("franka");
    let meshes = h.tree.meshes();
    assert_eq!(meshes.len(), 2, "hand.stl and finger.stl");
    assert!(meshes.iter().all(|m| m.file.extension().unwrap() == "stl"));
    assert_eq!(h.fingers.len(), 3);
    let (code, text, err) = graspmap(&[
        "close",
        "--hand",
        "franka",
        "--preshape",
        "open",
        "--object",
        "objects/large_cylinder.urdf",
    ]);
    assert_eq!(code, 0, "{text}{err}");
    assert_eq!(
        fingers_in_contact(&text),
        BTreeSet::from(["left".to_string(), "right".to_string()])
    );
    // The jaws stop on the 66 mm can: 33 mm each side of the palm axis.
    let ys: Vec<f32> = text
        .lines()
        .filter(|l| l.contains("_finger p ["))
        .map(|l| {
            let inner = &l[l.find("p [").unwrap() + 3..];
            inner
                .split_whitespace()
                .nth(1)
                .unwrap()
                .parse::<f32>()
                .unwrap()
        })
        .collect();
    assert!(!ys.is_empty());
    for y in ys {
        assert!((y.abs() - 33.0).abs() < 1.5, "jaw contact at y = {y} mm");
    }
    // A mapped trial of the handle holds (the 25 mm handle between the jaws).
    let (code, text, err) = graspmap(&[
        "run",
        "--scene",
        "scenes/small_diameter.json",
        "--hand",
        "franka",
    ]);
    assert_eq!(code, 0, "{text}{err}");
    assert!(text.contains("-> held"), "{text}");
}

/// The third dexterous hand: an OBJ palm found through its folder's `packages/` by
/// `package://`, 16 joints, and a mapped Large Diameter trial that wraps and holds the can
/// with palm, thumb and fingers — with a contact on the mesh link itself.
#[test]
fn the_shipped_allegro_loads_its_obj_palm_by_package_path_and_holds_the_can() {
    let h = load_hand("allegro");
    let meshes = h.tree.meshes();
    assert_eq!(meshes.len(), 1, "the palm mesh");
    assert!(
        meshes[0]
            .file
            .ends_with("packages/allegro_hand_description/meshes/palm.obj"),
        "{:?}",
        meshes[0].file
    );
    assert_eq!(h.fingers.len(), 5, "palm + thumb + three fingers");
    assert_eq!(h.tree.joints.iter().filter(|j| j.is_actuated()).count(), 16);
    let (code, text, err) = graspmap(&[
        "run",
        "--scene",
        "scenes/large_diameter.json",
        "--hand",
        "allegro",
    ]);
    assert_eq!(code, 0, "{text}{err}");
    assert!(text.contains("-> held"), "{text}");
    for f in ["palm", "thumb", "middle", "ring"] {
        assert!(
            text.lines()
                .any(|l| l.trim_start().starts_with(f) && l.contains("patches,")),
            "{f} touches the can:\n{text}"
        );
    }
    assert!(
        text.lines().any(|l| l.contains("palm_base    p [")),
        "a contact on the OBJ palm itself:\n{text}"
    );
    assert!(text.contains("(force closure)"), "{text}");
}

/// `hand init` on the Allegro (fingers lying along the palm, a base joint that turns each
/// finger about its own axis, a thumb folded beside the palm): the palm normal comes from where
/// the fingers flex, the base joints are not in the closing synergy, the flexion joints close
/// to their upper limits.
#[test]
fn the_allegro_scaffold_finds_the_palm_normal_from_the_flexion_and_leaves_the_base_turns_open() {
    let s = scaffold(&hand_dir("allegro").join("allegro.urdf")).unwrap();
    let fingers: BTreeSet<&str> = s.fingers.iter().map(|f| f.as_str()).collect();
    for f in ["palm", "th_base", "ff_base", "mf_base", "rf_base"] {
        assert!(fingers.contains(f), "{f} in {fingers:?}");
    }
    for j in ["ffj0", "mfj0", "rfj0"] {
        assert!(
            s.abduction.iter().any(|a| a == j),
            "{j} in {:?}",
            s.abduction
        );
    }
    for j in ["ffj1", "ffj2", "ffj3", "mfj1", "rfj3"] {
        let (_, t) = s.closing.iter().find(|(n, _)| n == j).unwrap();
        assert!(*t > 1.5, "{j} closes to its upper limit: {t}");
    }
    let d = setup("init_allegro");
    let out = d.join("a");
    let (code, text, err) = graspmap(&[
        "hand",
        "init",
        "hands/allegro/allegro.urdf",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{text}{err}");
    // The copy finds the palm mesh of the source folder's package (made absolute).
    let h = HandModel::load(&out).unwrap();
    let shipped = load_hand("allegro");
    let cos = (shipped.base_t_palm().rotation * Vec3::Z).dot(h.base_t_palm().rotation * Vec3::Z);
    assert!(
        cos > 0.99,
        "palm normal within 8° of the shipped one: cos {cos}"
    );
    // The unedited scaffold runs in a sweep beside a shipped hand, and compare ranks both
    // (issue «Compare any hand»: no Rust edit between `hand init` and `compare`).
    let sweep_out = d.join("sweep");
    let spec = format!(
        r#"{{"version": 1, "name": "scaffolded", "hands": ["allegro", {:?}], "scenes": ["large_diameter"], "rho_m": [], "seed": 1}}"#,
        out.to_str().unwrap()
    );
    run_small_sweep(&spec, &sweep_out, false);
    let records = graspmap::sweep::compare::read_records(&sweep_out).unwrap();
    assert_eq!(records.len(), 2);
    assert!(records.iter().all(|r| r.status.is_ok()), "{records:?}");
    let (code, text, err) = graspmap(&["compare", sweep_out.to_str().unwrap()]);
    assert_eq!(code, 0, "{text}{err}");
    let md = std::fs::read_to_string(sweep_out.join("compare.md")).unwrap();
    let section = &md[md.find("## Condition `none`").unwrap()..];
    let ranked = section
        .lines()
        .filter(|l| l.starts_with("| 1 Large Diameter"))
        .count();
    assert_eq!(ranked, 2, "both hands ranked:\n{section}");
}

/// Issue «Physically faithful grasps»: a stalled slider presses with its rated force (the
/// multibody velocity motor alone gave 1.3 N of the Franka's 70 N, docs/rapier-notes.md
/// §5.13), and the jaw's reflected drive mass (`armature`) keeps it on the surface.
#[test]
fn a_stalled_franka_jaw_squeezes_with_its_rated_force_and_stays_on_the_surface() {
    let (code, text, err) = graspmap(&[
        "close",
        "--hand",
        "franka",
        "--preshape",
        "open",
        "--object",
        "objects/large_cylinder.urdf",
    ]);
    assert_eq!(code, 0, "{text}{err}");
    let mut per_jaw = std::collections::BTreeMap::<String, f32>::new();
    for l in text
        .lines()
        .filter(|l| l.contains("_finger ") && l.contains("p ["))
    {
        let w: Vec<&str> = l.split_whitespace().collect();
        let f: f32 = w[w.len() - 2].parse().unwrap();
        *per_jaw.entry(w[1].to_string()).or_default() += f;
        let y: f32 = l[l.find("p [").unwrap() + 3..]
            .split_whitespace()
            .nth(1)
            .unwrap()
            .parse()
            .unwrap();
        assert!(
            y.abs() > 32.0,
            "the jaw stays within 1 mm of the 33 mm surface: y = {y}\n{text}"
        );
    }
    assert_eq!(per_jaw.len(), 2, "{text}");
    for (jaw, f) in per_jaw {
        assert!(
            (50.0..=80.0).contains(&f),
            "{jaw} presses {f} N (rated 70 N)\n{text}"
        );
    }
}
