//! FK-measured dimensions of the shipped hands match the documented numbers (hands.md) within
//! 1 mm: Barrett datasheet, Schunk SVH lengths, Buchholz ratios at a 190 mm human hand.
use super::util::*;
use graspmap::model::report::{finger_dims, HandReport};

fn dims(hand: &str, finger: &str) -> graspmap::model::report::FingerDims {
    let h = load_hand(hand);
    let i = h
        .fingers
        .iter()
        .position(|f| f.name == finger)
        .unwrap_or_else(|| panic!("no finger {finger}"));
    finger_dims(&h, i)
}

const MM: f32 = 1e-3;

#[test]
fn barrett_fk_matches_datasheet() {
    for f in ["f1", "f2"] {
        let d = dims("barrett", f);
        assert_close(d.base_offset_m, 0.025, MM, "spread axis offset");
        assert_close(d.segments_m[0], 0.050, MM, "knuckle");
        assert_close(d.segments_m[1], 0.070, MM, "proximal");
        assert_close(d.tip_reach_m, 0.057, MM, "distal tip reach");
    }
    let d = dims("barrett", "f3");
    assert_close(
        d.base_offset_m,
        0.050,
        MM,
        "F3 flexion axis from palm centre",
    );
    assert_close(d.segments_m[0], 0.070, MM, "F3 proximal");
    let h = load_hand("barrett");
    let r = HandReport::new(&h);
    assert_eq!(r.actuated_dof, 4);
    assert_close(r.total_mass_kg, 1.2, 0.05, "total mass");
}

#[test]
fn barrett_spread_moves_f1_f2_symmetrically() {
    // At spread s the F1 flexion axis sits at (-25 - 50 sin s, -50 cos s) mm (hands.md §1.4).
    let h = load_hand("barrett");
    let t = &h.tree;
    let s = 0.794f32;
    let q = t.expand(&[(t.joint("f1_j1").unwrap(), s)]);
    let poses = t.forward_kinematics(&q, graspmap::math::Pose::IDENTITY);
    let p1 = poses[t.link("f1_prox").unwrap().0].translation;
    let p2 = poses[t.link("f2_prox").unwrap().0].translation;
    assert_close(p1.x, -0.025 - 0.050 * s.sin(), MM, "F1 x");
    assert_close(p1.y, -0.050 * s.cos(), MM, "F1 y");
    assert_close(p2.x, -p1.x, MM, "F2 mirrors F1 in x");
    assert_close(p2.y, p1.y, MM, "F2 y");
}

#[test]
fn karlsruhe_fk_matches_svh_lengths() {
    let h = load_hand("karlsruhe");
    assert_eq!(
        h.tree.actuated().count(),
        8,
        "Karlsruhe hand has 8 actuated DOF"
    );
    for (f, a, b) in [
        ("index", 0.04804, 0.026),
        ("middle", 0.05004, 0.032),
        ("ring", 0.05004, 0.032),
        ("pinky", 0.04454, 0.022),
    ] {
        let d = dims("karlsruhe", f);
        assert_close(d.segments_m[0], a, MM, f);
        assert_close(d.segments_m[1], b, MM, f);
    }
    let d = dims("karlsruhe", "thumb");
    assert_close(d.segments_m[0], 0.04596, MM, "thumb base");
    assert_close(d.segments_m[1], 0.0485, MM, "thumb proximal");
    assert_close(d.segments_m[2], 0.030, MM, "thumb middle");
}

#[test]
fn human_fk_matches_buchholz_at_190mm() {
    let l = 0.190;
    let h = load_hand("human");
    assert_eq!(
        h.tree.joints.iter().filter(|j| j.is_movable()).count(),
        22,
        "22 joints (the thumb's CMC has two axes besides its opposition)"
    );
    for (f, p, m) in [
        ("index", 0.265, 0.143),
        ("middle", 0.277, 0.170),
        ("ring", 0.259, 0.165),
        ("little", 0.206, 0.117),
    ] {
        let d = dims("human", f);
        // abduction and MCP flexion share the MCP centre, so segments = [0, proximal, middle].
        assert_close(d.segments_m[0], 0.0, MM, "abduction/flexion share the MCP");
        assert_close(d.segments_m[1], p * l, MM, f);
        assert_close(d.segments_m[2], m * l, MM, f);
    }
    let d = dims("human", "thumb");
    // The CMC's flexion-adduction, palmar abduction and opposition axes meet at the CMC.
    assert_close(
        d.segments_m[0],
        0.0,
        MM,
        "CMC flexion-adduction/abduction share the CMC",
    );
    assert_close(
        d.segments_m[1],
        0.0,
        MM,
        "CMC abduction/opposition share the CMC",
    );
    assert_close(d.segments_m[2], 0.251 * l, MM, "thumb metacarpal");
    assert_close(d.segments_m[4], 0.196 * l, MM, "thumb proximal");
}
