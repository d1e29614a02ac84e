//! URDFs as people write them: STL (binary, ASCII) and OBJ collision meshes with scale, found by
//! relative path, `package://` (through `--package-path` and `ROS_PACKAGE_PATH`) or the name a
//! log keeps them under; clear errors for meshes that cannot be used; an object made of a mesh
//! is grasped, and its log replays bit-identically from the log alone.
use super::util::*;
use graspmap::execute::{ObjectError, TrialSpec};
use graspmap::log::LogMeta;
use graspmap::math::Vec3;
use graspmap::model::mesh::write_stl;
use graspmap::model::urdf::Geometry;
use graspmap::model::Models;
use graspmap::replay::{compare_logs, parse_log, replay, Changes};
use graspmap::trial::Params;
use std::path::Path;
use std::process::Command;

/// A prism of `n` sides, radius `r`, height `h`, base at z = 0 (scaled by `s`).
fn prism(n: usize, r: f32, h: f32, s: f32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let mut v = Vec::new();
    for z in [0.0, h] {
        for i in 0..n {
            let a = i as f32 / n as f32 * std::f32::consts::TAU;
            v.push(Vec3::new(r * a.cos(), r * a.sin(), z) * s);
        }
    }
    let mut t = Vec::new();
    let n32 = n as u32;
    for i in 0..n32 {
        let j = (i + 1) % n32;
        t.push([i, j, n32 + j]);
        t.push([i, n32 + j, n32 + i]);
        if i > 0 && i + 1 < n32 {
            t.push([0, i + 1, i]);
            t.push([n32, n32 + i, n32 + i + 1]);
        }
    }
    (v, t)
}

fn object_urdf(collisions: &str) -> String {
    format!(
        r#"<?xml version="1.0"?>
<robot name="meshy">
  <link name="body">
    <inertial><origin xyz="0 0 0.05"/><mass value="0.3"/><inertia ixx="4e-4" iyy="4e-4" izz="1.6e-4" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><mesh filename="package://nowhere/visual_only.dae"/></geometry></visual>
    {collisions}
  </link>
</robot>
"#
    )
}

fn graspmap(args: &[&str], env: &[(&str, &Path)]) -> (i32, String, String) {
    let mut c = Command::new(env!("CARGO_BIN_EXE_graspmap"));
    c.args(args).env_remove("ROS_PACKAGE_PATH");
    for (k, v) in env {
        c.env(k, v);
    }
    let o = c.output().unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn stl_and_obj_collision_meshes_become_their_convex_hulls() {
    let d = setup("mesh_formats");
    std::fs::create_dir_all(d.join("meshes")).unwrap();
    // Binary STL: a 12-sided prism, r 30 mm, 100 mm tall.
    let (v, t) = prism(12, 0.03, 0.1, 1.0);
    write_stl(&d.join("meshes/can.stl"), &v, &t).unwrap();
    // ASCII STL: a tetrahedron.
    let tet = [
        [0.0, 0.0, 0.0],
        [0.02, 0.0, 0.0],
        [0.0, 0.02, 0.0],
        [0.0, 0.0, 0.02],
    ];
    let faces = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
    let mut a = String::from("solid tet\n");
    for f in faces {
        a += "facet normal 0 0 0\nouter loop\n";
        for i in f {
            let p: [f32; 3] = tet[i];
            a += &format!("vertex {} {} {}\n", p[0], p[1], p[2]);
        }
        a += "endloop\nendfacet\n";
    }
    a += "endsolid tet\n";
    write(&d, "meshes/tet_ascii.stl", &a);
    // OBJ in millimetres: an octahedron of half-diagonal 15 mm, scale 0.001.
    write(
        &d,
        "meshes/octa_mm.obj",
        "v 15 0 0\nv -15 0 0\nv 0 15 0\nv 0 -15 0\nv 0 0 15\nv 0 0 -15\nf 1 3 5\nf 3 2 5\nf 2 4 5\nf 4 1 5\nf 3 1 6\nf 2 3 6\nf 4 2 6\nf 1 4 6\n",
    );
    let urdf = write(
        &d,
        "meshy.urdf",
        &object_urdf(
            r#"<collision><geometry><mesh filename="meshes/can.stl"/></geometry></collision>
    <collision><origin xyz="0 0 0.2"/><geometry><mesh filename="file://meshes/tet_ascii.stl"/></geometry></collision>
    <collision><origin xyz="0.1 0 0"/><geometry><mesh filename="meshes/octa_mm.obj" scale="0.001 0.001 0.001"/></geometry></collision>"#,
        ),
    );
    let tree = graspmap::model::urdf::load(&urdf).unwrap_or_else(|e| panic!("{e}"));
    let shapes = &tree.links[0].collisions;
    assert_eq!(shapes.len(), 3);
    let hull = |i: usize| match &shapes[i].geometry {
        Geometry::Mesh { mesh } => mesh.clone(),
        g => panic!("collision {i} is {g:?}"),
    };
    assert_eq!(hull(0).points.len(), 24, "the prism's 24 corners");
    assert_eq!(hull(1).points.len(), 4);
    assert_eq!(hull(2).points.len(), 6);
    assert_eq!(hull(0).attach_as, "meshes/can.stl");
    let b = |i: usize| graspmap::model::object::shape_bounds(&shapes[i]);
    let (lo, hi) = b(0);
    assert_close(hi.z - lo.z, 0.1, 1e-6, "prism height");
    assert_close(hi.x, 0.03, 1e-6, "prism radius");
    let (lo, hi) = b(2);
    assert_close(hi.x, 0.115, 1e-6, "octahedron scaled to 15 mm, at x 0.1");
    assert_close(lo.z, -0.015, 1e-6, "octahedron in mm, scaled");
    let (lo, _) = b(1);
    assert_close(lo.z, 0.2, 1e-6, "tetrahedron at its origin");
    // The hull is what the physics collides with: its volume, by parry.
    let (shape, _) = graspmap::model::urdf::shape_of(&shapes[0].geometry);
    let vol = shape.mass_properties(1.0).mass();
    let want = 0.5 * 12.0 * 0.03f32.powi(2) * (std::f32::consts::TAU / 12.0).sin() * 0.1;
    assert_close(vol, want, want * 1e-3, "prism volume");
    // validate reads it too.
    let (code, out, err) = graspmap(&["validate", urdf.to_str().unwrap()], &[]);
    assert_eq!(code, 0, "{out}{err}");
}

#[test]
fn package_paths_resolve_through_the_option_and_ros_package_path() {
    let d = setup("mesh_packages");
    let ws = d.join("ws");
    std::fs::create_dir_all(ws.join("my_hand_description/meshes")).unwrap();
    let (v, t) = prism(8, 0.02, 0.05, 1.0);
    write_stl(&ws.join("my_hand_description/meshes/link.stl"), &v, &t).unwrap();
    let urdf = write(
        &d,
        "pkg.urdf",
        &object_urdf(
            r#"<collision><geometry><mesh filename="package://my_hand_description/meshes/link.stl"/></geometry></collision>"#,
        ),
    );
    let u = urdf.to_str().unwrap();
    let (code, _, err) = graspmap(&["validate", u], &[]);
    assert_eq!(code, 2);
    for want in [
        "pkg.urdf",
        "link 'body' collision 0",
        "package://my_hand_description/meshes/link.stl",
        "ROS_PACKAGE_PATH",
    ] {
        assert!(err.contains(want), "missing '{want}' in: {err}");
    }
    let ws_s = ws.to_str().unwrap();
    let (code, out, err) = graspmap(&["validate", u, "--package-path", ws_s], &[]);
    assert_eq!(code, 0, "--package-path: {out}{err}");
    let (code, out, err) = graspmap(&["validate", u], &[("ROS_PACKAGE_PATH", &ws)]);
    assert_eq!(code, 0, "ROS_PACKAGE_PATH: {out}{err}");
    // A root that is the package itself.
    let pkg = ws.join("my_hand_description");
    let (code, out, err) = graspmap(
        &["validate", u, "--package-path", pkg.to_str().unwrap()],
        &[],
    );
    assert_eq!(code, 0, "package folder as root: {out}{err}");
}

#[test]
fn meshes_that_cannot_be_used_are_errors_naming_the_urdf_link_and_file() {
    let d = setup("mesh_errors");
    std::fs::create_dir_all(d.join("m")).unwrap();
    write(&d, "m/garbage.stl", "this is not an stl file at all\n");
    write(&d, "m/arm.dae", "<COLLADA/>");
    write(&d, "m/three.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    write(
        &d,
        "m/flat.obj",
        "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0.1 0.1 0\nf 1 2 3\nf 2 4 3\n",
    );
    let (v, t) = prism(6, 30.0, 100.0, 1.0);
    write_stl(&d.join("m/in_mm.stl"), &v, &t).unwrap();
    let cases = [
        ("m/missing.stl", vec!["not found", "m/missing.stl"]),
        ("m/garbage.stl", vec!["garbage.stl", "STL"]),
        ("m/arm.dae", vec!["arm.dae", "COLLADA", "STL or OBJ"]),
        ("m/three.obj", vec!["three.obj", "3 vertices"]),
        ("m/flat.obj", vec!["flat.obj", "plane"]),
        (
            "m/in_mm.stl",
            vec!["in_mm.stl", "scale=\"0.001 0.001 0.001\""],
        ),
    ];
    for (file, want) in cases {
        let urdf = write(
            &d,
            "bad.urdf",
            &object_urdf(&format!(
                r#"<collision><geometry><mesh filename="{file}"/></geometry></collision>"#
            )),
        );
        let e = graspmap::model::urdf::load(&urdf).unwrap_err().to_string();
        assert!(
            e.contains("bad.urdf") && e.contains("link 'body' collision 0"),
            "{e}"
        );
        for w in want {
            assert!(e.contains(w), "{file}: missing '{w}' in: {e}");
        }
        let (code, _, err) = graspmap(&["validate", urdf.to_str().unwrap()], &[]);
        assert_eq!(code, 2, "{file}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

#[test]
fn a_mesh_object_is_grasped_and_its_log_replays_from_the_log_alone() {
    let d = setup("mesh_trial");
    let (objects, scenes) = (d.join("objects"), d.join("scenes"));
    std::fs::create_dir_all(objects.join("meshes")).unwrap();
    std::fs::create_dir_all(&scenes).unwrap();
    // A 16-sided can, the size of the shipped one (r 33 mm, 115 mm), as a mesh.
    let (v, t) = prism(16, 0.033, 0.115, 1.0);
    write_stl(&objects.join("meshes/can16.stl"), &v, &t).unwrap();
    let urdf = std::fs::read_to_string(repo().join("objects/large_cylinder.urdf"))
        .unwrap()
        .replace(
            r#"<collision><origin xyz="0 0 0.0575" rpy="0 0 0"/><geometry><cylinder radius="0.033" length="0.115"/></geometry></collision>"#,
            r#"<collision><geometry><mesh filename="meshes/can16.stl"/></geometry></collision>"#,
        );
    assert!(urdf.contains("can16.stl"));
    write(&objects, "can16.urdf", &urdf);
    for f in ["table.urdf", "table.json"] {
        std::fs::copy(repo().join("objects").join(f), objects.join(f)).unwrap();
    }
    std::fs::copy(
        repo().join("objects/large_cylinder.json"),
        objects.join("can16.json"),
    )
    .unwrap();
    let scene = std::fs::read_to_string(repo().join("scenes/large_diameter.json"))
        .unwrap()
        .replace("../objects/large_cylinder.urdf", "../objects/can16.urdf");
    write(&scenes, "large_diameter.json", &scene);
    let models = Models::load(
        &repo().join("hands"),
        &scenes,
        &["barrett".to_string()],
        &["large_diameter".to_string()],
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert!(
        models
            .input_files()
            .any(|f| f.ends_with("meshes/can16.stl")),
        "the mesh is an input of the configuration"
    );
    let spec = TrialSpec::single("barrett", "large_diameter", ObjectError::NONE, 0, true);
    let out = graspmap::trial::run(&models, &spec, &Params::default()).unwrap();
    let t = out.trial.as_ref().unwrap();
    let fingers: std::collections::BTreeSet<&str> =
        t.contacts.iter().map(|c| c.finger.as_str()).collect();
    assert!(
        fingers.len() >= 3,
        "Barrett wraps the mesh can: {fingers:?}"
    );
    assert!(
        out.comparison.is_some(),
        "scored against the human reference"
    );
    let meta = LogMeta {
        sweep_spec: serde_json::to_string(&graspmap::sweep::SweepSpec::default_spec()).unwrap(),
        ..Default::default()
    };
    let bytes = graspmap::log::write(&out, &models, &meta).unwrap();
    let log = parse_log(&bytes, Path::new("can16.mcap")).unwrap();
    assert!(log
        .attachments
        .iter()
        .any(|(n, _)| n == "objects/meshes/can16.stl"));
    let scene_msg = log.messages.iter().find(|m| m.topic == "/scene").unwrap();
    let v: serde_json::Value = serde_json::from_slice(&scene_msg.data).unwrap();
    let tris = v["entities"][0]["triangles"][0]["points"]
        .as_array()
        .unwrap();
    assert_eq!(tris.len() % 3, 0);
    assert!(
        tris.len() >= 3 * 28,
        "the hull's triangles are drawn in Foxglove"
    );
    // Nothing of the user's folder is needed any more.
    std::fs::remove_dir_all(&d).unwrap();
    let r = replay(&log, &Changes::default()).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(compare_logs(&log, &r.log), None, "bit-identical replay");
}

#[test]
fn a_concave_mesh_keeps_its_notch_when_the_model_asks_for_a_convex_decomposition() {
    let d = setup("mesh_decomposition");
    std::fs::create_dir_all(d.join("m")).unwrap();
    // An L-shaped prism (a 60 x 60 mm square with a 40 x 40 mm notch), 20 mm thick.
    let l = [
        (0.0, 0.0),
        (0.06, 0.0),
        (0.06, 0.02),
        (0.02, 0.02),
        (0.02, 0.06),
        (0.0, 0.06),
    ];
    let mut v = Vec::new();
    for z in [0.0f32, 0.02] {
        for (x, y) in l {
            v.push(Vec3::new(x, y, z));
        }
    }
    // Side quads and the two caps (the L split into two rectangles' worth of triangles).
    let mut t: Vec<[u32; 3]> = Vec::new();
    for i in 0..6u32 {
        let j = (i + 1) % 6;
        t.push([i, j, 6 + j]);
        t.push([i, 6 + j, 6 + i]);
    }
    for [a, b, c] in [[0u32, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]] {
        t.push([a, c, b]);
        t.push([6 + a, 6 + b, 6 + c]);
    }
    write_stl(&d.join("m/l.stl"), &v, &t).unwrap();
    let urdf = write(
        &d,
        "l.urdf",
        &object_urdf(r#"<collision><geometry><mesh filename="m/l.stl"/></geometry></collision>"#),
    );
    let vol = |decomp: bool| {
        let tree = graspmap::model::urdf::load_with(
            &urdf,
            &graspmap::model::urdf::UrdfOptions {
                mesh_decomposition: decomp,
            },
        )
        .unwrap_or_else(|e| panic!("{e}"));
        let g = tree.links[0].collisions[0].geometry.clone();
        let parts = match &g {
            Geometry::Mesh { mesh } => mesh.parts.len(),
            _ => unreachable!(),
        };
        let (shape, _) = graspmap::model::urdf::shape_of(&g);
        // A point in the notch: inside the hull, outside the L.
        let notch = Vec3::new(0.035, 0.035, 0.01);
        let inside = shape.contains_point(&graspmap::math::Pose::IDENTITY, notch);
        (shape.mass_properties(1.0).mass(), parts, inside)
    };
    let (hull_v, hull_parts, hull_in) = vol(false);
    let (dec_v, dec_parts, dec_in) = vol(true);
    let l_volume = (0.06 * 0.06 - 0.04 * 0.04) * 0.02;
    assert_eq!(hull_parts, 0);
    assert!(hull_in, "the hull fills the notch");
    assert!(dec_parts >= 2, "{dec_parts} parts");
    assert!(!dec_in, "the decomposition keeps the notch empty");
    assert!(hull_v > l_volume * 1.2, "hull {hull_v} vs L {l_volume}");
    assert!(
        (dec_v - l_volume).abs() < 0.15 * l_volume,
        "decomposition {dec_v} vs L {l_volume}"
    );
}
