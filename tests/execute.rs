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

fn perfect_data(hand_name: &str, skip: &[&str]) {
    let scenes: Vec<&str> = SCENES.into_iter().filter(|s| !skip.contains(s)).collect();
    perfect_data_on(hand_name, &scenes);
}

fn perfect_data_on(hand_name: &str, scenes: &[&str]) {
    let hand = load_hand(hand_name);
    let limit = SimParams::default().arm_force_limit_n;
    for &s in scenes {
        let sc = scene(s);
        let t = trial(&hand, &sc, ObjectError::NONE);
        let what = format!("{hand_name}/{s}");
        let fingers = t.fingers_in_contact();
        assert!(fingers.len() >= 2, "{what}: only {fingers:?} in contact");
        assert!(
            t.physics.peak_wrist_force_n < limit,
            "{what}: the arm reached its limit ({} N)",
            t.physics.peak_wrist_force_n
        );
        assert!(
            !t.flags.blow_up && !t.flags.object_fell,
            "{what}: flags {:?}",
            t.flags
        );
        // Nothing sinks more than 2 mm into anything, no fixture takes more than the arm's
        // limit, the object moves < 10 mm while the hand closes (issue «Physically faithful
        // grasps»; Karlsruhe Large Diameter still moves its can 11 mm at dt, 4.5 mm at dt/2).
        for (body, d) in &t.physics.max_penetration_m {
            assert!(*d <= 0.002, "{what}: {:.1} mm into {body}", d * 1e3);
        }
        for (body, f) in &t.physics.peak_contact_force_n {
            assert!(
                body == "object" || *f <= limit,
                "{what}: {f:.0} N on {body}, above the arm's limit"
            );
        }
        assert!(
            t.physics.object_displacement_close_m < 0.01,
            "{what}: the object moved {:.1} mm while the hand closed",
            t.physics.object_displacement_close_m * 1e3
        );
        // The Karlsruhe index, middle, ring and little fingers flex about parallel axes in
        // planes 3.5–6 mm apart (surface to surface): they can never touch each other, so a
        // force between them is a false contact (parry's cylinder manifolds, tests/closing.rs).
        if hand_name == "karlsruhe" {
            let parallel = ["index_", "middle_", "ring_", "pinky_"];
            for pair in t.physics.self_contacts.keys() {
                let (a, b) = pair.split_once('|').unwrap();
                let of = |l: &str| parallel.iter().position(|p| l.starts_with(p));
                assert!(
                    of(a).is_none() || of(b).is_none() || of(a) == of(b),
                    "{what}: {pair} touched ({} N), which the kinematics rule out",
                    t.physics.self_contacts[pair]
                );
            }
        }
        // Every perfect-data trial holds the 10 cm lift (issue «Physically faithful grasps»).
        let held = t.hold.as_ref().is_some_and(|h| h.held);
        assert!(held, "{what}: dropped in the hold test: {:?}", t.hold);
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
            // Perfect data: the palm touches first, or a link without a pad meets the object
            // just before it and the arm's external-force observer feels that (Karlsruhe Large
            // Diameter's thumb base, 10 ms before the palm pad): one replan, then the palm.
            let first = e.first_touch.as_ref().expect("something was felt");
            assert!(
                first.palm
                    || (first.sensor == graspmap::execute::sensing::Sensor::ExternalForce
                        && e.replans.len() == 1),
                "{what}: perfect data: the palm touches first ({first:?}, {} replans)",
                e.replans.len()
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

// Barrett Pinch holds at the defaults since dt became 1/480 s (at 1/240 s the fingertips
// squeezed the block out); it is not converged (it misses at dt/4, docs/convergence.md).
#[test]
fn barrett_perfect_data_every_grasp() {
    perfect_data("barrett", &[]);
}

#[test]
fn karlsruhe_perfect_data_every_grasp() {
    perfect_data("karlsruhe", &[]);
}

/// Issue «Physically faithful grasps»: the human references touch with the parts the seed's
/// photo-tagged grasps name (hands/human/references.json: palm and proximal and distal
/// phalanges for Large Diameter, the thumb resting on the wrapped index or middle finger for
/// Small Diameter, thumb and index pads at ≥ 2 N for Pinch, no palm for
/// Precision Disc, …), do not shove their object, and keep their links' fingers and VF count
/// when the timestep is halved, their VFs within 2.5 mm / 3°.
#[test]
fn human_references_touch_with_the_parts_the_grasp_names_at_dt_and_half() {
    let human = load_hand("human");
    let refs = graspmap::execute::references::References::load(
        &repo().join("hands/human/references.json"),
    )
    .unwrap();
    for s in SCENES {
        let sc = scene(s);
        let r = refs.of(sc.grasp).expect("every grasp has requirements");
        let mut classes = vec![];
        let mut decs = vec![];
        for div in [1.0, 2.0] {
            let sim = SimParams {
                dt: SimParams::default().dt / div,
                ..SimParams::default()
            };
            let t = run_human_reference(&human, &sc, &sim).unwrap();
            let unmet = r.unmet(&t);
            assert!(
                unmet.is_empty(),
                "{s} at dt/{div}: {unmet:?}; touching {:?}",
                t.contacts
                    .iter()
                    .filter(|c| c.force_n > 0.0)
                    .map(|c| &c.link)
                    .collect::<Vec<_>>()
            );
            // Its fingers came to rest on the object, not frozen mid-motion by the timeout.
            assert!(
                !t.close.timed_out,
                "{s} at dt/{div}: closing timed out after {:.2} s",
                t.close.duration_s
            );
            assert!(
                t.physics.object_displacement_close_m < 0.005,
                "{s}: the reference shoved its object {:.1} mm",
                t.physics.object_displacement_close_m * 1e3
            );
            assert!(
                t.physics.start_penetration_m <= 0.0005,
                "{s}: starts {:.2} mm inside",
                t.physics.start_penetration_m * 1e3
            );
            if !r.hand_contacts.is_empty() {
                // The hand–hand requirement is what fails when the thumb does not reach the
                // fingers (Small Diameter before the thumb's CMC had two axes).
                let mut apart = t.clone();
                apart.physics.self_contacts.clear();
                assert!(
                    !r.unmet(&apart).violations.is_empty(),
                    "{s}: a reference without hand–hand contacts meets its hand_contacts"
                );
            }
            let dec = graspmap::vf::decompose(&t.contact_set).unwrap();
            classes.push((t.fingers_in_contact(), dec.vfs.len()));
            decs.push(dec);
            if div == 1.0 {
                // Deterministic: the reference is recomputable from the shipped files alone.
                let again = run_human_reference(&human, &sc, &sim).unwrap();
                assert_eq!(
                    serde_json::to_string(&t).unwrap(),
                    serde_json::to_string(&again).unwrap(),
                    "{s}: reference not deterministic"
                );
            }
        }
        assert_eq!(
            classes[0], classes[1],
            "{s}: fingers / VF count change with dt"
        );
        // Its VFs stay within the convergence study's 3 mm / 5° when dt is halved — all six
        // since the human joints are damped like the robots' (at 0.1 Power Sphere moved 5.3°
        // and Precision Disc, its thumb on the lid's edge, 13.8°: docs/convergence.md, "Joint
        // damping"); measured ≤ 0.8 mm / 1.6° at dt/4 then, so 1.5 mm / 3° here until the
        // thumb's CMC got its two axes (2026-12-18: two more DoFs in the multibody; Precision
        // Disc moves 1.7 mm at dt/2 and at most 1.8 mm / 2.1° over tune_human's eight settings,
        // its neighbours 2 mm away lose the thumb or turn 14–25°), so 2.5 mm / 3°.
        let c = graspmap::vf::compare(&decs[1], &decs[0]);
        let (p, o) = (
            c.position_error_mm.unwrap(),
            c.orientation_error_deg.unwrap(),
        );
        assert!(
            p < 2.5 && o < 3.0,
            "{s}: VFs move {p:.1} mm / {o:.1}° at dt/2"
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
    assert_eq!(ObjectError::parse("50mm@1.0472rad").unwrap().rho_m, 0.05);
    assert_eq!(ObjectError::parse("0").unwrap(), ObjectError::NONE);
    // Units are required: `5cm@60` once read as 60 rad (3438°), silently.
    for bad in [
        "nan@0",
        "5cm",
        "-1cm@0deg",
        "5cm@xdeg",
        "inf@0",
        "5cm@60",
        "0.05@60deg",
        "2m@0deg",
    ] {
        assert!(ObjectError::parse(bad).is_err(), "{bad} must be rejected");
    }
}

/// Issue «Physically faithful grasps» #5 and #7: contacts were expressed in the object frame of
/// the pose before closing (a shoved can counted as grasp error), 56 of 128 points were exact
/// duplicates and the depth came from stale manifold data (−41 mm while FK showed ≤ 2.8 mm).
/// The VF input is one patch per touching link, at the middle of its points.
#[test]
fn contact_sets_are_taken_in_the_object_frame_at_the_end_of_closing() {
    // Barrett Large Diameter shoves the can while closing (one builder for robot and human).
    let sc = scene("large_diameter");
    let t = trial(&load_hand("barrett"), &sc, ObjectError::NONE);
    let after = t.object_pose_after_close;
    let moved = graspmap::math::vec3(after.xyz) - graspmap::math::vec3(t.true_object_pose.xyz);
    assert!(
        moved.length() > 1e-3,
        "this grasp shoves the can: {moved:?}"
    );
    let world_t_object = graspmap::math::Pose::from_parts(
        graspmap::math::vec3(after.xyz),
        graspmap::math::Quat::from_xyzw(after.xyzw[0], after.xyzw[1], after.xyzw[2], after.xyzw[3]),
    );
    // One patch per touching link; its centre is the midpoint of two of that link's points
    // taken in the object frame at the end of closing.
    let mut links: Vec<(&str, &str)> = t
        .contacts
        .iter()
        .filter(|c| c.force_n > 0.0)
        .map(|c| (c.finger.as_str(), c.link.as_str()))
        .collect();
    links.sort();
    links.dedup();
    let patches: usize = t.contact_set.fingers.iter().map(|f| f.contacts.len()).sum();
    assert_eq!(
        patches,
        links.len(),
        "one patch per touching link: {links:?}"
    );
    let in_object: Vec<[f64; 3]> = t
        .contact_set
        .fingers
        .iter()
        .flat_map(|f| f.contacts.iter().map(|c| c.position))
        .collect();
    let points: Vec<[f64; 3]> = t
        .contacts
        .iter()
        .filter(|c| c.force_n > 0.0)
        .map(|c| {
            let p = world_t_object.inverse_transform_point(graspmap::math::vec3(c.point));
            [p.x as f64, p.y as f64, p.z as f64]
        })
        .collect();
    let mut from_world = vec![];
    for a in &points {
        for b in &points {
            from_world.push([0, 1, 2].map(|i| 0.5 * (a[i] + b[i])));
        }
    }
    // A patch also spans the link's manifold points within 1 mm of the object that carry no
    // load this step (`trial::EXTENT_M`), which the trial does not list; such a patch's centre
    // lies on the can's side in the end-of-closing frame (66 mm can, radius 33 mm, all of this
    // grasp's patches are on its side) — in the frame before closing it would not: the can
    // moved.
    let off_side = |p: &[f64; 3]| ((p[0] * p[0] + p[1] * p[1]).sqrt() - 0.033).abs();
    for p in &in_object {
        let a_midpoint = from_world
            .iter()
            .any(|q| (0..3).all(|i| (p[i] - q[i]).abs() < 1e-5));
        assert!(
            a_midpoint || off_side(p) < 1e-3,
            "{p:?} is not a contact in the object frame at the end of closing"
        );
    }
    let before = t.true_object_pose;
    let world_t_before = graspmap::math::Pose::from_parts(
        graspmap::math::vec3(before.xyz),
        graspmap::math::Quat::from_xyzw(
            before.xyzw[0],
            before.xyzw[1],
            before.xyzw[2],
            before.xyzw[3],
        ),
    );
    let worst_before = in_object
        .iter()
        .map(|p| {
            let w = world_t_object.transform_point(graspmap::math::Vec3::new(
                p[0] as f32,
                p[1] as f32,
                p[2] as f32,
            ));
            let q = world_t_before.inverse_transform_point(w);
            off_side(&[q.x as f64, q.y as f64, q.z as f64])
        })
        .fold(0.0f64, f64::max);
    assert!(
        worst_before > 2e-3,
        "in the frame before closing the patches would also lie on the can ({worst_before} m off)"
    );
    // No two points of one link on one body closer than the merge radius.
    for (i, a) in t.contacts.iter().enumerate() {
        for b in &t.contacts[i + 1..] {
            let d = (graspmap::math::vec3(a.point) - graspmap::math::vec3(b.point)).length();
            assert!(
                a.link != b.link || d >= graspmap::sim::contacts::MERGE_RADIUS_M,
                "duplicate contact on {}: {d} m apart",
                a.link
            );
        }
    }
    // Depth is geometric: never negative, and a soft contact sinks millimetres, not centimetres.
    for c in &t.contacts {
        assert!(
            (0.0..0.01).contains(&c.depth_m),
            "{} depth {} m",
            c.link,
            c.depth_m
        );
    }
}

/// Issue «Physically faithful grasps» #1: contacts with fixtures were invisible in the trial and
/// the logs. Every trial now records them and the peaks over the trial.
#[test]
fn fixture_contacts_and_peak_forces_are_recorded() {
    let hand = load_hand("karlsruhe");
    let sc = scene("pinch");
    let t = trial(
        &hand,
        &sc,
        ObjectError {
            rho_m: 0.05,
            beta_rad: 0.0,
            yaw_rad: 0.0,
        },
    );
    let ph = &t.physics;
    let fixture_peak = ph
        .peak_contact_force_n
        .iter()
        .filter(|(b, _)| b.starts_with("fixture"))
        .map(|(_, f)| *f)
        .fold(0.0, f32::max);
    assert!(fixture_peak > 0.0, "the thumb meets the stand: {ph:?}");
    assert!(ph
        .max_penetration_m
        .keys()
        .any(|b| b.starts_with("fixture")));
    assert!(ph.object_peak_speed_close_m_s >= 0.0 && ph.object_displacement_close_m >= 0.0);
    // Perfect data on the can: the palm presses the can, nothing presses the table hard.
    let b = trial(
        &load_hand("barrett"),
        &scene("large_diameter"),
        ObjectError::NONE,
    );
    assert!(b.physics.peak_contact_force_n["object"] > 0.0);
    for c in b.contacts.iter().chain(&b.fixture_contacts) {
        assert!(
            c.body == "object" || c.body.starts_with("fixture"),
            "{}",
            c.body
        );
    }
    assert!(b.fixture_contacts.iter().all(|c| c.body != "object"));
}

/// A line contact's patch is centred on where the link touches (its manifold points within
/// `graspmap::execute::trial::EXTENT_M`), not on the end that carried the load in the last step: a palm on a can carries
/// it at one end or the other depending on a sub-millimetre tilt (docs/convergence.md).
#[test]
fn a_line_contact_patch_is_centred_whichever_end_carries_the_load() {
    use graspmap::execute::trial::contact_set;
    use graspmap::sim::contacts::HandContact;
    let hand = load_hand("barrett");
    let at = |z: f32, force_n: f32| HandContact {
        link: "palm_pad".into(),
        finger: "palm".into(),
        point: [-0.033, 0.0, z],
        normal: [1.0, 0.0, 0.0],
        force_n,
        depth_m: 0.0005,
        pad: None,
        body: "object".into(),
    };
    let identity = graspmap::math::Pose::IDENTITY;
    let centre_z = |contacts: &[HandContact], extent: &[(String, [f32; 3])]| {
        let cs = contact_set(&hand, contacts, extent, identity, false);
        assert_eq!(cs.fingers.len(), 1);
        assert_eq!(cs.fingers[0].contacts.len(), 1, "one patch for the link");
        cs.fingers[0].contacts[0].position[2]
    };
    // The load sits at the top end (z = 102 mm); the bottom end (25 mm) touches with no force.
    let loaded = [at(0.102, 80.0), at(0.025, 0.0)];
    let ends: Vec<(String, [f32; 3])> = loaded.iter().map(|c| (c.link.clone(), c.point)).collect();
    let with_extent = centre_z(&loaded, &ends);
    assert!(
        (with_extent - 0.0635).abs() < 1e-4,
        "the middle of the line: {with_extent}"
    );
    // The same touch with the load at the other end gives the same patch.
    let other = [at(0.102, 0.0), at(0.025, 80.0)];
    assert!((centre_z(&other, &ends) - with_extent).abs() < 1e-6);
    // Without the extent, the loaded points alone: the patch jumps to the loaded end.
    let alone = centre_z(&loaded, &[]);
    assert!((alone - 0.102).abs() < 1e-4, "{alone}");
}
