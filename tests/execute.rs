//! Mapped execution (SPEC §3) end to end in Rapier: every hand × grasp under perfect data, the
//! human references, the palm-tactile replanning loop under a 5 cm pose error, breakaway in a
//! trial trace, determinism of the serialized trial, and bad input.
use super::util::*;
use graspmap::execute::trial::human_grasp_centre;
use graspmap::execute::{run_human_reference, run_trial, ControllerParams, ObjectError, TrialSpec};
use graspmap::model::{HandModel, Scene};
use graspmap::sim::SimParams;
use graspmap::GraspType;

fn scene(name: &str) -> Scene {
    Scene::load(&repo().join("scenes").join(format!("{name}.json")))
        .unwrap_or_else(|e| panic!("{e}"))
}

const SCENES: [&str; 6] = [
    "large_diameter",
    "small_diameter",
    "abducted_thumb",
    "pinch",
    "power_sphere",
    "precision_disc",
];

fn trial(hand: &HandModel, sc: &Scene, err: ObjectError) -> graspmap::execute::Trial {
    let human = load_hand("human");
    let spec = TrialSpec::single(&hand.name, &sc.name, err, 7, true);
    run_trial(
        hand,
        sc,
        &spec,
        human_grasp_centre(Some(&human), sc.grasp),
        &SimParams::default(),
        &ControllerParams::default(),
    )
    .unwrap_or_else(|e| panic!("{}: {e}", sc.name))
}

fn perfect_data(hand_name: &str) {
    let hand = load_hand(hand_name);
    for s in SCENES {
        let sc = scene(s);
        let t = trial(&hand, &sc, ObjectError::NONE);
        let what = format!("{hand_name}/{s}");
        let fingers = t.fingers_in_contact();
        assert!(fingers.len() >= 2, "{what}: only {fingers:?} in contact");
        assert!(
            !t.flags.blow_up && !t.flags.self_contact && !t.flags.object_fell,
            "{what}: flags {:?}",
            t.flags
        );
        let e = t.execution.as_ref().unwrap();
        let volar = matches!(
            sc.grasp,
            GraspType::LargeDiameter | GraspType::SmallDiameter
        );
        assert_eq!(e.volar, volar, "{what}: SPEC §1 volar flag");
        if volar {
            assert!(
                e.palm_contact_on_approach,
                "{what}: the approach must end on a palm contact"
            );
            assert_eq!(
                e.first_touch.as_ref().map(|f| f.palm),
                Some(true),
                "{what}: perfect data: the palm touches first"
            );
            assert!(
                fingers.contains(&"palm".to_string()),
                "{what}: palm in the final grasp"
            );
        } else {
            assert!(
                e.replans.is_empty() && e.first_touch.is_none(),
                "{what}: non-volar grasps use no feedback"
            );
        }
    }
}

#[test]
fn barrett_perfect_data_every_grasp() {
    perfect_data("barrett");
}

#[test]
fn karlsruhe_perfect_data_every_grasp() {
    perfect_data("karlsruhe");
}

#[test]
fn human_references_touch_with_the_fingers_the_grasp_implies() {
    let human = load_hand("human");
    let all = ["index", "little", "middle", "palm", "ring", "thumb"];
    for s in SCENES {
        let sc = scene(s);
        let t = run_human_reference(&human, &sc, &SimParams::default()).unwrap();
        let f = t.fingers_in_contact();
        match sc.grasp {
            GraspType::Pinch => {
                assert_eq!(
                    f,
                    vec!["index", "thumb"],
                    "{s}: pinch is thumb and index only"
                );
                for c in &t.contacts {
                    assert!(
                        c.link == "index_dist" || c.link == "thumb_dist",
                        "{s}: pinch contact on {}, not a distal pad",
                        c.link
                    );
                }
            }
            GraspType::PrecisionDisc => {
                assert!(
                    !f.contains(&"palm".to_string()),
                    "{s}: no palm in a precision disc: {f:?}"
                );
                assert!(
                    f.contains(&"thumb".to_string()) && f.len() >= 4,
                    "{s}: thumb and fingertips around the rim: {f:?}"
                );
            }
            _ => assert_eq!(f, all, "{s}: palm and all fingers"),
        }
        // Deterministic: the reference is recomputable from the shipped files alone.
        let again = run_human_reference(&human, &sc, &SimParams::default()).unwrap();
        assert_eq!(
            serde_json::to_string(&t).unwrap(),
            serde_json::to_string(&again).unwrap(),
            "{s}: reference not deterministic"
        );
    }
}

#[test]
fn pose_error_where_fingers_hit_first_replans_towards_the_contact() {
    let hand = load_hand("barrett");
    let sc = scene("large_diameter");
    // β = 90°: the robot believes the can is 5 cm to the side of where it is.
    let t = trial(&hand, &sc, ObjectError::parse("5cm@90deg").unwrap());
    let e = t.execution.as_ref().unwrap();
    assert!(
        !e.replans.is_empty(),
        "a finger must touch first and trigger a replan"
    );
    assert!(!e.first_touch.as_ref().unwrap().palm);
    for r in &e.replans {
        let d = |g: [f32; 3]| {
            ((g[0] - r.touch.point[0]).powi(2)
                + (g[1] - r.touch.point[1]).powi(2)
                + (g[2] - r.touch.point[2]).powi(2))
            .sqrt()
        };
        assert!(
            d(r.goal_after) < d(r.goal_before),
            "replan must move the goal towards the contact"
        );
    }
    // α halves as α²: 0.5, 0.25, 0.0625 ...
    for (k, r) in e.replans.iter().enumerate() {
        assert!((r.alpha - 0.5f32.powi(1 << k)).abs() < 1e-6);
    }
    assert!(
        e.palm_contact_on_approach && !e.replan_bound_hit,
        "ends with a palm contact"
    );
    assert!(t.fingers_in_contact().contains(&"palm".to_string()));
    // The believed pose is the true one plus the error; the true pose is untouched.
    assert!((t.believed_object_pose.xyz[1] - t.true_object_pose.xyz[1] - 0.05).abs() < 1e-6);
}

#[test]
fn non_volar_trials_never_replan_even_with_pose_error() {
    for h in ["barrett", "karlsruhe"] {
        let hand = load_hand(h);
        for s in ["pinch", "power_sphere"] {
            let t = trial(&hand, &scene(s), ObjectError::parse("5cm@60deg").unwrap());
            let e = t.execution.unwrap();
            assert!(!e.volar && e.replans.is_empty(), "{h}/{s}");
        }
    }
}

#[test]
fn breakaway_is_observable_in_a_barrett_trial_trace() {
    // Power Sphere (Precision Disc preshape on the ball): proximals are blocked, distals free.
    let hand = load_hand("barrett");
    let t = trial(&hand, &scene("power_sphere"), ObjectError::NONE);
    assert!(
        !t.close.breakaways.is_empty(),
        "closing on the ball must break away"
    );
    let mut distal_closed_on = 0;
    let tree = &hand.tree;
    for b in &t.close.breakaways {
        let (l, f) = (
            tree.joint(&b.leader).unwrap().0,
            tree.joint(&b.follower).unwrap().0,
        );
        let before: Vec<_> = t.trace.iter().filter(|s| s.joints.t < b.t - 0.02).collect();
        let after: Vec<_> = t
            .trace
            .iter()
            .filter(|s| s.joints.t > b.t + 0.02 && s.joints.t < b.t + 0.5)
            .collect();
        assert!(
            before.iter().any(|s| s.joints.q[l] > 0.1),
            "proximal closed before breakaway"
        );
        for s in &before {
            assert!(
                (s.joints.q[f] - s.joints.q[l] / 3.0).abs() < 3e-3,
                "distal = proximal/3 before breakaway"
            );
        }
        for s in &after {
            assert!(
                (s.joints.q[l] - b.leader_q).abs() < 5e-3,
                "proximal holds after breakaway"
            );
        }
        if after.last().unwrap().joints.q[f] > b.leader_q / 3.0 + 0.05 {
            distal_closed_on += 1;
        }
    }
    assert!(
        distal_closed_on > 0,
        "some distal keeps closing after its proximal is blocked"
    );
}

#[test]
fn same_spec_and_seed_give_identical_bytes() {
    let hand = load_hand("karlsruhe");
    let sc = scene("small_diameter");
    let err = ObjectError::parse("5cm@300deg").unwrap();
    let a = serde_json::to_string(&trial(&hand, &sc, err)).unwrap();
    let b = serde_json::to_string(&trial(&hand, &sc, err)).unwrap();
    assert_eq!(a, b);
    // and the result round-trips through its serde form
    let back: graspmap::execute::Trial = serde_json::from_str(&a).unwrap();
    assert_eq!(serde_json::to_string(&back).unwrap(), a);
}

#[test]
fn object_error_parsing_and_bad_values() {
    let e = ObjectError::parse("5cm@60deg").unwrap();
    assert!(
        (e.rho_m - 0.05).abs() < 1e-12 && (e.beta_rad - std::f64::consts::FRAC_PI_3).abs() < 1e-12
    );
    assert_eq!(ObjectError::parse("50mm@1.0472").unwrap().rho_m, 0.05);
    assert_eq!(ObjectError::parse("0").unwrap(), ObjectError::NONE);
    for bad in ["nan@0", "5cm", "-1cm@0deg", "5cm@xdeg", "inf@0"] {
        assert!(ObjectError::parse(bad).is_err(), "{bad} must be rejected");
    }
}
