//! Closing in Rapier: every preshape reaches its targets in free space with couplings exact;
//! the Barrett wrap touches the large cylinder with all three fingers, and its TorqueSwitch
//! breakaway is visible (proximal holds, distal keeps closing); links of different fingers
//! collide instead of passing through each other; a contact's force is the impulse the solver
//! applied in that step; the hand size `graspmap bench` prints is the multibody Rapier builds.
use super::util::*;
use graspmap::math::{Pose, Vec3};
use graspmap::model::ObjectModel;
use graspmap::sim::close::{close, hold_open, sample};
use graspmap::sim::contacts::hand_self_pairs;
use graspmap::sim::demo::{run_close, Placement};
use graspmap::sim::{SimParams, SimWorld};

fn object(name: &str) -> ObjectModel {
    ObjectModel::load(&repo().join("objects").join(format!("{name}.urdf"))).unwrap()
}

/// The hand at `base` holding `pre` open, with the object and the table 5 m away: nothing to
/// touch.
fn in_free_space(
    hand: &graspmap::model::HandModel,
    pre: &graspmap::model::hand::Preshape,
    base: Pose,
    params: &SimParams,
) -> SimWorld {
    let far = Pose::from_translation(Vec3::new(5.0, 5.0, 0.0));
    with_table(hand, pre, base, far, params)
}

/// The hand at `base` holding `pre` open, the table at `table` and the object 5 m away.
fn with_table(
    hand: &graspmap::model::HandModel,
    pre: &graspmap::model::hand::Preshape,
    base: Pose,
    table: Pose,
    params: &SimParams,
) -> SimWorld {
    let far = Pose::from_translation(Vec3::new(5.0, 5.0, 0.0));
    let mut w = SimWorld::build(
        hand,
        base,
        &hand.tree.expand(&pre.open),
        &object("small_block"),
        far,
        &[(object("table"), table)],
        params,
    )
    .unwrap();
    hold_open(hand, &mut w, pre);
    w
}

/// The `close` demo: hand beside the can on the table, 2 mm gap.
fn close_on_can(
    hand: &graspmap::model::HandModel,
    preshape: &str,
) -> graspmap::sim::demo::CloseResult {
    close_on(hand, preshape, "large_cylinder")
}

fn close_on(
    hand: &graspmap::model::HandModel,
    preshape: &str,
    obj: &str,
) -> graspmap::sim::demo::CloseResult {
    run_close(
        hand,
        preshape,
        &object(obj),
        &[(object("table"), Pose::IDENTITY)],
        Placement::Side,
        0.002,
        &SimParams::default(),
    )
    .unwrap()
}

#[test]
fn every_preshape_closes_in_free_space_with_exact_couplings() {
    let params = SimParams::default();
    for hand_name in ["barrett", "karlsruhe", "human"] {
        let hand = load_hand(hand_name);
        for pre in hand.preshapes.values() {
            // The object is 5 m away: nothing to touch.
            let far = Pose::from_translation(Vec3::new(5.0, 5.0, 0.0));
            let table = vec![(object("table"), far)];
            let base = Pose::from_translation(Vec3::new(0.0, 0.0, 0.5));
            let q_open = hand.tree.expand(&pre.open);
            let mut w = SimWorld::build(
                &hand,
                base,
                &q_open,
                &object("small_block"),
                far,
                &table,
                &params,
            )
            .unwrap();
            hold_open(&hand, &mut w, pre);
            let mut worst_coupling: f32 = 0.0;
            let mut met: Vec<(String, f32)> = Vec::new();
            let out = close(&hand, &mut w, pre, &params, |w| {
                let s = sample(&hand, w);
                for j in &hand.tree.joints {
                    if let Some(m) = j.mimic {
                        let follower = hand.tree.joint(&j.name).unwrap().0;
                        let err = s.q[follower] - (m.multiplier * s.q[m.leader.0] + m.offset);
                        worst_coupling = worst_coupling.max(err.abs());
                    }
                }
                for c in hand_self_pairs(w) {
                    let name = |l| hand.tree.link_ref(l).name.clone();
                    met.push((
                        format!("{}/{}", name(c.links.0), name(c.links.1)),
                        c.depth_m,
                    ));
                }
            });
            let what = format!("{hand_name}/{}", pre.name);
            // Fingers of different chains collide: where they meet they stop, never pass (a
            // pass-through is a link's thickness, >= 12 mm; soft contacts under the full motor
            // torque sink up to ~2.5 mm).
            for (pair, depth) in &met {
                assert!(*depth < 3e-3, "{what}: {pair} {:.1} mm deep", depth * 1e3);
            }
            if !met.is_empty() {
                continue;
            }
            assert!(!out.timed_out, "{what}: timed out: {:?}", out.joints);
            assert!(
                out.breakaways.is_empty(),
                "{what}: no breakaway without resistance: {:?} {:?}",
                out.breakaways,
                out.joints
            );
            for j in &out.joints {
                assert!(
                    j.reached_target && !j.stalled,
                    "{what}: {} ended at {} without reaching its target ({:?})",
                    j.joint,
                    j.q,
                    out.joints
                );
                let lim = hand
                    .tree
                    .joint_ref(hand.tree.joint(&j.joint).unwrap())
                    .limit
                    .unwrap();
                assert!(
                    j.q >= lim.lower - 0.01 && j.q <= lim.upper + 0.01,
                    "{what}: {} outside limits",
                    j.joint
                );
            }
            assert!(
                worst_coupling < 2e-3,
                "{what}: mimic coupling error {worst_coupling} rad"
            );
        }
    }
}

#[test]
fn fingers_of_different_chains_collide_instead_of_passing_through() {
    // Karlsruhe power in free space: the thumb closes over the index and middle fingers.
    // (The Barrett precision pinch used here before ends with F3 1 mm from F1/F2: its
    // "contact" was a false cylinder manifold, docs/convergence.md.)
    let hand = load_hand("karlsruhe");
    let pre = hand.preshape("power").unwrap();
    let params = SimParams::default();
    let base = Pose::from_translation(Vec3::new(0.0, 0.0, 0.5));
    let mut w = in_free_space(&hand, pre, base, &params);
    let mut pairs = std::collections::BTreeSet::new();
    let mut deepest: f32 = 0.0;
    close(&hand, &mut w, pre, &params, |w| {
        for c in hand_self_pairs(w) {
            let name = |l| hand.tree.link_ref(l).name.clone();
            pairs.insert((name(c.links.0), name(c.links.1)));
            deepest = deepest.max(c.depth_m);
        }
    });
    let finger = |l: &str| l.split('_').next().unwrap().to_string();
    assert!(
        pairs
            .iter()
            .any(|(a, b)| (finger(a) == "thumb") != (finger(b) == "thumb")),
        "the thumb must meet a finger: {pairs:?}"
    );
    assert!(
        pairs.iter().all(|(a, b)| finger(a) != finger(b)),
        "links of one finger never collide: {pairs:?}"
    );
    assert!(
        deepest < 3e-3,
        "fingers {:.1} mm into each other",
        deepest * 1e3
    );
}

#[test]
fn barrett_wrap_touches_large_cylinder_with_all_fingers() {
    let hand = load_hand("barrett");
    let r = close_on_can(&hand, "wrap");
    for f in ["f1", "f2", "f3"] {
        assert!(
            r.contacts.iter().any(|c| c.finger == f && c.force_n > 0.0),
            "finger {f} has no contact with force: {r}"
        );
    }
    for c in &r.contacts {
        let n = Vec3::from(c.normal);
        assert_close(n.length(), 1.0, 1e-3, "unit normal");
        // Normals point from the hand into the object: towards the can axis (world z) here.
        let p = Vec3::from(c.point);
        let radial = Vec3::new(p.x, p.y, 0.0);
        if c.link != "palm_pad" && radial.length() > 0.02 {
            assert!(
                n.dot(-radial.normalize()) > 0.0,
                "normal {n:?} at {p:?} points out of the can"
            );
        }
    }
}

#[test]
fn barrett_breakaway_holds_proximal_and_closes_distal() {
    // The 25 mm handle blocks the proximal links while the distals are still free.
    let hand = load_hand("barrett");
    let r = close_on(&hand, "wrap", "small_cylinder");
    let mut distal_closed_on = 0;
    assert!(
        !r.outcome.breakaways.is_empty(),
        "no breakaway on a blocked wrap: {r}"
    );
    let t = &hand.tree;
    for b in &r.outcome.breakaways {
        let lead = t.joint(&b.leader).unwrap().0;
        let fol = t.joint(&b.follower).unwrap().0;
        let after: Vec<_> = r.trace.iter().filter(|s| s.t > b.t + 0.02).collect();
        if after.is_empty() {
            continue; // broke away as the close ended: nothing after it to check
        }
        for s in &after {
            assert!(
                (s.q[lead] - b.leader_q).abs() < 5e-3,
                "{}: proximal moved after breakaway ({} -> {})",
                b.leader,
                b.leader_q,
                s.q[lead]
            );
        }
        let last = after.last().unwrap();
        // Before breakaway distal = proximal/3; after, it may exceed the coupled value.
        if last.q[fol] > b.leader_q / 3.0 + 0.03 {
            distal_closed_on += 1;
        }
        let before: Vec<_> = r.trace.iter().filter(|s| s.t < b.t - 0.02).collect();
        for s in before {
            assert!(
                (s.q[fol] - s.q[lead] / 3.0).abs() < 2e-3,
                "coupling 1/3 violated before breakaway"
            );
        }
    }
    assert!(
        distal_closed_on > 0,
        "no distal kept closing after its proximal was blocked: {r}"
    );
}

#[test]
fn karlsruhe_and_human_close_on_the_can() {
    for (h, p) in [("karlsruhe", "power"), ("human", "large_diameter")] {
        let hand = load_hand(h);
        let r = close_on_can(&hand, p);
        let mut fingers: Vec<&str> = r.contacts.iter().map(|c| c.finger.as_str()).collect();
        fingers.sort();
        fingers.dedup();
        assert!(fingers.len() >= 3, "{h}: only {fingers:?} touched: {r}");
        assert!(
            fingers.contains(&"thumb"),
            "{h}: the opposed thumb must touch"
        );
    }
}

#[test]
fn same_inputs_give_bit_identical_results() {
    let hand = load_hand("barrett");
    let run = || {
        let r = close_on_can(&hand, "wrap");
        serde_json::to_string(&r).unwrap()
    };
    assert_eq!(run(), run());
}

#[test]
fn sensing_settings_are_applied() {
    // Contact recycling off (fresh points for sensing), stiff contacts, 480 Hz.
    let hand = load_hand("barrett");
    let pre = hand.preshape("wrap").unwrap();
    let build = |p: &SimParams| {
        SimWorld::build(
            &hand,
            Pose::IDENTITY,
            &hand.tree.expand(&pre.open),
            &object("small_block"),
            Pose::from_translation(Vec3::X),
            &[],
            p,
        )
        .unwrap()
    };
    let p = SimParams::default();
    let w = build(&p);
    let ip = &w.pw.integration_parameters;
    assert!(!ip.contact_recycling);
    assert_eq!(ip.contact_softness.natural_frequency, 120.0);
    assert_eq!(ip.static_contact_softness.natural_frequency, 60.0);
    assert_close(ip.dt, 1.0 / 480.0, 1e-9, "dt");
    use rapier3d::dynamics::FrictionModel;
    assert_eq!(ip.friction_model, FrictionModel::Simplified);
    // `coulomb_friction` reaches Rapier (rigid–rigid pairs: the object on its fixtures).
    let coulomb = SimParams {
        coulomb_friction: true,
        ..p
    };
    assert_eq!(
        build(&coulomb).pw.integration_parameters.friction_model,
        FrictionModel::Coulomb
    );
}

/// Rapier gives a contact with a fixed body its own softness: the can resting on the table
/// sinks by what `static_contact_frequency_hz` says, and `contact_frequency_hz` does not reach
/// that contact at all.
#[test]
fn contacts_with_fixed_bodies_take_the_static_stiffness() {
    let hand = load_hand("barrett");
    let pre = hand.preshape("wrap").unwrap();
    let rest_z = |p: &SimParams| {
        let mut w = SimWorld::build(
            &hand,
            Pose::from_translation(Vec3::new(5.0, 5.0, 1.0)),
            &hand.tree.expand(&pre.open),
            &object("large_cylinder"),
            Pose::IDENTITY,
            &[(object("table"), Pose::IDENTITY)],
            p,
        )
        .unwrap();
        for _ in 0..240 {
            w.step();
        }
        w.object_pose().translation.z
    };
    let d = SimParams::default();
    let soft = rest_z(&SimParams {
        static_contact_frequency_hz: 30.0,
        ..d
    });
    let stiff = rest_z(&SimParams {
        static_contact_frequency_hz: 240.0,
        ..d
    });
    assert!(
        soft < stiff && stiff <= 0.0,
        "can at rest: z {soft} at 30 Hz, {stiff} at 240 Hz"
    );
    let other = rest_z(&SimParams {
        contact_frequency_hz: 240.0,
        ..d
    });
    assert_eq!(
        other,
        rest_z(&d),
        "the hand–object stiffness moved a table contact"
    );
}

/// Joint damping is viscous: a Barrett finger closing in free space under its velocity servo
/// (force-based, gain `close_damping` 2 N·m·s/rad, 1.5 rad/s commanded) runs at the commanded
/// speed without damping and slower with it, by about the servo's share `g / (g + d)` (the
/// coupled distal joint adds its own). The hand's own `gains.damping` (0.3 in
/// hands/barrett/hand.json) wins over the simulation's `joint_damping`, which applies to hands
/// that give none.
#[test]
fn joint_damping_slows_a_finger_closing_in_free_space() {
    let shipped = load_hand("barrett");
    assert_eq!(shipped.damping, Some(0.3));
    let mut bare = shipped.clone();
    bare.damping = None;
    for g in &mut bare.gains {
        g.damping = None;
    }
    let pre = shipped.preshape("wrap").unwrap();
    let j = shipped.tree.joint("f1_j2").unwrap();
    let speed = |hand: &graspmap::model::HandModel, damping: f32| {
        let p = SimParams {
            joint_damping: damping,
            close_timeout_s: 0.4,
            ..SimParams::default()
        };
        let base = Pose::from_translation(Vec3::new(0.0, 0.0, 0.5));
        let mut w = in_free_space(hand, pre, base, &p);
        let mut peak = 0.0f32;
        close(hand, &mut w, pre, &p, |w| {
            peak = peak.max(w.joint_velocity(j))
        });
        peak
    };
    let (free, damped) = (speed(&bare, 0.0), speed(&bare, 0.3));
    assert!(
        (free - 1.5).abs() < 0.05,
        "undamped finger runs at {free} rad/s, commanded 1.5"
    );
    assert!(
        damped < 1.5 * 2.0 / 2.3 + 0.02 && damped > 1.5 * 2.0 / 2.6,
        "damped finger runs at {damped} rad/s (undamped {free})"
    );
    assert_eq!(
        speed(&shipped, 0.0),
        damped,
        "hand.json's damping gives way to joint_damping"
    );
}

/// Issue «Physically faithful grasps» #1: the wrist had unlimited force (3.5 kN into a stand).
/// The arm is now a compliant, force-limited coupling with a wrist force/torque sensor.
#[test]
fn the_arm_carries_the_hand_and_its_wrist_sensor_reads_the_weight() {
    let params = SimParams::default();
    for (hand_name, tilt) in [
        ("barrett", 0.0),
        ("karlsruhe", 0.0),
        ("barrett", 1.2),
        ("karlsruhe", 1.57),
    ] {
        let hand = load_hand(hand_name);
        let base = Pose::from_parts(
            Vec3::new(0.0, 0.0, 0.5),
            graspmap::math::Quat::from_rotation_y(tilt),
        );
        let pre = hand.preshapes.values().next().unwrap();
        let mut w = in_free_space(&hand, pre, base, &params);
        for _ in 0..240 {
            w.drive_wrist(base);
            w.step();
        }
        let mass: f32 = hand
            .tree
            .links
            .iter()
            .filter_map(|l| l.inertial.as_ref().map(|i| i.mass))
            .sum();
        let (f, _) = w.wrist_wrench();
        assert_close(
            f.z,
            mass * params.gravity,
            0.05 * mass * params.gravity,
            hand_name,
        );
        assert!(f.x.abs() < 0.5 && f.y.abs() < 0.5, "{hand_name}: {f:?}");
        let sag = w.link_pose(hand.tree.root).translation - base.translation;
        assert!(sag.length() < 0.001, "{hand_name}: the hand sags {sag:?}");
        let tilt = w
            .link_pose(hand.tree.root)
            .rotation
            .angle_between(base.rotation);
        assert!(tilt < 0.01, "{hand_name}: the hand tilts {tilt} rad");
        // Commanded 5 cm into the floor (a fixture at z = 0.45 under the palm would do the
        // same): the arm yields at its limit instead of pushing through.
        let table = vec![(
            object("table"),
            Pose::from_translation(Vec3::new(0.0, 0.0, 0.40)),
        )];
        let far = Pose::from_translation(Vec3::new(5.0, 5.0, 0.0));
        let mut w = SimWorld::build(
            &hand,
            base,
            &hand.tree.expand(&pre.open),
            &object("small_block"),
            far,
            &table,
            &params,
        )
        .unwrap();
        let mut peak: f32 = 0.0;
        // 0.3 m down over 1 s, then held there for 1 s.
        let steps = (2.0 / params.dt).round() as usize;
        for k in 0..steps {
            let z = 0.5 - 0.3 * (k as f32 * params.dt).min(1.0);
            w.drive_wrist(Pose::from_parts(Vec3::new(0.0, 0.0, z), base.rotation));
            w.step();
            peak = peak.max(w.wrist_wrench().0.length());
        }
        assert!(
            peak <= params.arm_force_limit_n * 1.8 + 1.0,
            "{hand_name}: wrist force {peak} N past the arm's limit"
        );
        let depth = graspmap::sim::contacts::hand_fixture_contacts(&hand, &w)
            .iter()
            .map(|c| c.depth_m)
            .fold(0.0, f32::max);
        assert!(depth < 0.005, "{hand_name}: {depth} m into the table");
    }
}

/// The arm's external-wrench observer (`contacts::external_wrench`, what `wrist_touch_n`
/// compares on volar approaches) reads what the world does to the hand: nothing in free space
/// while the hand speeds up and stops (where the tared F/T sensor reads its inertia), and on a
/// table, pressed and then sliding, the same wrench as the tared sensor, opposite in sign (the
/// arm holds against it), friction included.
#[test]
fn the_external_wrench_observer_reads_the_world_not_the_hands_inertia() {
    use graspmap::sim::contacts::external_wrench;
    let params = SimParams::default();
    let hand = load_hand("barrett");
    let pre = hand.preshape("wrap").unwrap();
    let down = graspmap::math::Quat::from_rotation_x(std::f32::consts::PI);
    let base = Pose::from_parts(Vec3::new(0.0, 0.0, 0.5), down);
    let mut w = in_free_space(&hand, pre, base, &params);
    for _ in 0..240 {
        w.drive_wrist(base);
        w.step();
    }
    let tare = w.wrist_wrench();
    // 5 cm sideways at 0.5 m/s, started and stopped in one step each.
    let (mut inertial, mut seen): (f32, f32) = (0.0, 0.0);
    for k in 1..=(0.3 / params.dt) as usize {
        let x = (k as f32 * params.dt * 0.5).min(0.05);
        w.drive_wrist(Pose::from_parts(Vec3::new(x, 0.0, 0.5), down));
        w.step();
        inertial = inertial.max((w.wrist_wrench().0 - tare.0).length());
        let (f, t) = external_wrench(&w, w.wrist_pose().translation);
        seen = seen.max(f.length() + t.length());
    }
    assert!(
        inertial > 2.0,
        "the tared sensor reads the hand's inertia: {inertial} N"
    );
    assert_eq!(seen, 0.0, "nothing touches the hand in free space");
    // Lowered onto a table at 5 cm/s until the hand touches it, 3 mm further, then held still.
    let at = |z: f32| Pose::from_parts(Vec3::new(0.0, 0.0, z), down);
    let mut w = with_table(&hand, pre, at(0.5), Pose::IDENTITY, &params);
    for _ in 0..240 {
        w.drive_wrist(at(0.5));
        w.step();
    }
    let tare = w.wrist_wrench();
    let mut z = 0.5;
    let touched = loop {
        z -= 0.05 * params.dt;
        w.drive_wrist(at(z));
        w.step();
        if !graspmap::sim::contacts::hand_fixture_contacts(&hand, &w).is_empty() {
            break z;
        }
        assert!(z > -0.5, "the hand never reached the table");
    };
    for k in 1..=(1.0 / params.dt) as usize {
        z = touched - (k as f32 * 0.05 * params.dt).min(0.003);
        w.drive_wrist(at(z));
        w.step();
    }
    let (f, t) = external_wrench(&w, w.wrist_pose().translation);
    let (wf, wt) = (w.wrist_wrench().0 - tare.0, w.wrist_wrench().1 - tare.1);
    assert!(f.z > 2.0, "the table pushes the fingertips up: {f:?}");
    assert!(
        (f + wf).length() < 0.05 * f.length() + 0.2,
        "observer {f:?}, sensor {wf:?}"
    );
    assert!(
        (t + wt).length() < 0.05 * t.length() + 0.02,
        "observer {t:?}, sensor {wt:?}"
    );
    assert!(!graspmap::sim::contacts::hand_fixture_contacts(&hand, &w).is_empty());
    // Dragged along the table at a steady 2 cm/s: friction, the tangential impulses, too.
    let start = w.wrist_pose().translation.x;
    for k in 1..=(1.0 / params.dt) as usize {
        let x = k as f32 * 0.02 * params.dt;
        w.drive_wrist(Pose::from_parts(Vec3::new(x, 0.0, z), down));
        w.step();
    }
    assert!(w.wrist_pose().translation.x - start > 0.01, "the hand slid");
    let (f, _) = external_wrench(&w, w.wrist_pose().translation);
    let wf = w.wrist_wrench().0 - tare.0;
    assert!(f.x < -0.5, "friction holds the sliding hand back: {f:?}");
    assert!(
        (f + wf).length() < 0.05 * f.length() + 0.2,
        "observer {f:?}, sensor {wf:?}"
    );
}

/// Hand–hand speculative contacts beyond `self_contact_margin_m` never reach the solver: the
/// Karlsruhe fingers sit 4–20 mm apart for a whole trial, and each such point was a multibody
/// mass-matrix solve per step (docs/performance.md). The narrow phase still tracks them.
#[test]
fn far_hand_hand_contacts_are_dropped_before_the_solver() {
    let hand = load_hand("karlsruhe");
    let pre = hand.preshape("power").unwrap();
    let far = Pose::from_translation(Vec3::new(5.0, 5.0, 0.0));
    let count = |params: &SimParams| {
        let mut w = SimWorld::build(
            &hand,
            Pose::from_translation(Vec3::new(0.0, 0.0, 0.8)),
            &hand.tree.expand(&pre.open),
            &object("large_cylinder"),
            far,
            &[(object("table"), far)],
            params,
        )
        .unwrap();
        hold_open(&hand, &mut w, pre);
        for _ in 0..30 {
            w.step();
        }
        let (mut points, mut solver, mut farthest) = (0, 0, 0.0f32);
        for p in w.pw.narrow_phase.contact_pairs() {
            for m in p.manifolds() {
                points += m.points.len();
                solver += m.data.solver_contacts.len();
                for c in m.data.solver_contacts.iter() {
                    farthest = farthest.max(c.dist);
                }
            }
        }
        (points, solver, farthest)
    };
    let default = SimParams::default();
    let (points, solver, farthest) = count(&default);
    assert!(
        points > 100,
        "the open hand's fingers are within the margin: {points}"
    );
    assert!(
        farthest < default.self_contact_margin_m,
        "{solver} solver contacts, farthest {:.1} mm",
        farthest * 1e3
    );
    let keep_all = SimParams {
        self_contact_margin_m: default.prediction_distance_m,
        ..default
    };
    let (_, solver_all, _) = count(&keep_all);
    assert!(
        solver_all > 100 && solver_all > 5 * solver.max(1),
        "without the hook the solver carries them: {solver_all} vs {solver}"
    );
}

/// graspmap's vendored rapier3d assembles each link's share of the joint-space mass matrix over
/// the link's ancestor DoFs only (vendor/README.md). That must be exact: the matrix Rapier
/// factorises equals, bit for bit, the dense assembly it replaced (`quadform` over every
/// column, link by link, plus armature), for every shipped hand at a non-trivial pose.
#[test]
fn multibody_mass_matrix_is_the_dense_assembly_bit_for_bit() {
    use rapier3d::na::{DMatrix, Matrix6, LU};
    use rapier3d::utils::{mat_to_na, AngularInertiaOps};
    let params = SimParams::default();
    for (hand_name, pre_name) in [
        ("barrett", "wrap"),
        ("karlsruhe", "power"),
        ("human", "large_diameter"),
    ] {
        let hand = load_hand(hand_name);
        let pre = hand.preshape(pre_name).unwrap();
        // Tilted, so no Jacobian entry is zero by symmetry.
        let base = Pose::from_parts(
            Vec3::new(0.0, 0.0, 0.5),
            graspmap::math::Quat::from_euler(glam::EulerRot::XYZ, 0.3, -0.2, 0.7),
        );
        let mut w = in_free_space(&hand, pre, base, &params);
        for _ in 0..20 {
            w.drive_wrist(base);
            w.step();
        }
        let h = w.hand.joint.iter().flatten().next().copied().unwrap();
        let pw = &mut w.pw;
        let (mb, _) = pw.multibody_joints.get_mut(h).unwrap();
        // Re-assembles the mass matrix at dt = 0 at the current pose (no damping terms).
        let _ = mb.dof_inverse_inertia(&pw.bodies);
        let n = mb.ndofs();
        let mut dense = DMatrix::<f32>::zeros(n, n);
        for i in 0..mb.num_links() {
            let rb = &pw.bodies[mb.link(i).unwrap().rigid_body_handle()];
            let mp = rb.mass_properties();
            let (m, inertia) = (
                mp.effective_mass(),
                mat_to_na(mp.effective_angular_inertia().into_matrix()),
            );
            let mut mid = Matrix6::<f32>::zeros();
            (mid[(0, 0)], mid[(1, 1)], mid[(2, 2)]) = (m.x, m.y, m.z);
            mid.fixed_view_mut::<3, 3>(3, 3).copy_from(&inertia);
            dense.quadform(1.0, &mid, mb.body_jacobian(i), 1.0);
        }
        for i in 0..n {
            let diag = mb.damping()[i] * 0.0 + mb.armature()[i];
            dense[(i, i)] += diag;
        }
        let off_block = dense.iter().filter(|v| **v == 0.0).count();
        assert!(
            off_block > 0,
            "{hand_name}: the mass matrix has no structurally zero entry, nothing to skip"
        );
        let want = LU::new(dense);
        let got = mb.inv_augmented_mass();
        let bits = |m: &DMatrix<f32>| m.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(
            bits(got.lu_internal()),
            bits(want.lu_internal()),
            "{hand_name}: the factorised mass matrix differs from the dense assembly"
        );
    }
}

/// A finger driven past its joint limit stops at the limit (and one driven inside its limits
/// moves freely): the vendored Rapier skips the mass-matrix solve only for limits not reached
/// (vendor/README.md), so a reached limit must still hold.
#[test]
fn a_finger_driven_past_its_limit_stops_there() {
    use rapier3d::prelude::JointAxis;
    let params = SimParams::default();
    let hand = load_hand("barrett");
    let pre = hand.preshape("wrap").unwrap();
    let base = Pose::from_translation(Vec3::new(0.0, 0.0, 0.5));
    let mut w = in_free_space(&hand, pre, base, &params);
    let j = hand.tree.joint("f3_j2").unwrap();
    let lim = hand.tree.joint_ref(j).limit.unwrap();
    // Drive f3_j2 0.6 rad past its upper limit with the motor's full torque.
    w.with_joint(j, |g| {
        g.set_motor(JointAxis::AngX, lim.upper + 0.6, 0.0, 50.0, 2.0);
    })
    .unwrap();
    let mut peak = f32::MIN;
    for _ in 0..(1.0 / params.dt) as usize {
        w.drive_wrist(base);
        w.step();
        peak = peak.max(w.joint_position(j));
    }
    let q = w.joint_position(j);
    assert!(
        peak <= lim.upper + 0.01,
        "f3_j2 went {:.3} rad past its limit",
        peak - lim.upper
    );
    assert!(
        q >= lim.upper - 0.02,
        "f3_j2 stopped at {q:.3}, short of its limit {:.3}",
        lim.upper
    );
}

/// The reported penetration depth is geometric and robust where parry's EPA is not: a Barrett
/// fingertip pad (a 16 × 34 × 2 mm box) 0.1 mm under the Precision Disc's rim, a configuration
/// taken from a default-sweep trial, for which EPA reported 25.8 mm. The reference is the
/// Minkowski-difference support minimised over 20 000 directions (an independent upper bound
/// that converges on the true depth).
#[test]
fn penetration_depth_near_a_cylinder_rim_is_the_geometric_one() {
    use graspmap::math::Quat;
    use rapier3d::prelude::ColliderBuilder;
    let disc = ColliderBuilder::cylinder(0.0075, 0.045)
        .position(Pose::from_parts(
            Vec3::new(-0.000_791_658_7, -0.001_689_917_9, 0.058_022_313),
            Quat::from_xyzw(0.715_538_26, -0.008_269_873, 0.002_128_596_4, 0.698_521_4).normalize(),
        ))
        .build();
    let pad = ColliderBuilder::cuboid(0.008, 0.017, 0.001)
        .position(Pose::from_parts(
            Vec3::new(0.041_275_382, -0.001_424_344_3, 0.046_892_1),
            Quat::from_xyzw(-0.060_816_392, -0.165_413_92, 0.903_548_36, 0.390_560_4).normalize(),
        ))
        .build();
    let sa = disc.shape().as_support_map().unwrap();
    let sb = pad.shape().as_support_map().unwrap();
    let mut reference = f32::INFINITY;
    let n_dirs = 20_000;
    for i in 0..n_dirs {
        // Fibonacci sphere.
        let z = 1.0 - 2.0 * (i as f32 + 0.5) / n_dirs as f32;
        let r = (1.0 - z * z).sqrt();
        let phi = i as f32 * 2.399_963_2;
        let n = Vec3::new(r * phi.cos(), r * phi.sin(), z);
        let h = sa.support_point(disc.position(), n).dot(n)
            - sb.support_point(pad.position(), -n).dot(n);
        reference = reference.min(h);
    }
    assert!(
        (0.0..0.001).contains(&reference),
        "the pad is just under the rim: {reference}"
    );
    for (a, b) in [(&disc, &pad), (&pad, &disc)] {
        let d = graspmap::sim::world::collider_penetration(a, b);
        assert!(
            (d - reference).abs() < 2e-4,
            "depth {:.2} mm, geometry says {:.2} mm",
            d * 1e3,
            reference * 1e3
        );
    }
}

#[test]
fn the_per_step_readout_is_the_named_readout_and_its_depth_peaks_bit_for_bit() {
    // The controller and the monitor read contacts every step through `Readout` (ids, no
    // names, no depths, reused buffers) and raise penetration peaks only where a cheap bound
    // says a pair could; both must be exactly what the named read-out with every depth gives.
    use graspmap::sim::contacts::{body_name_into, hand_contacts_any, penetration_peaks, Readout};
    use std::collections::BTreeMap;
    let human = load_hand("human");
    let sim = SimParams::default();
    for scene in ["large_diameter", "pinch"] {
        let sc =
            graspmap::model::Scene::load(&repo().join(format!("scenes/{scene}.json"))).unwrap();
        let (mut w, pre, _) = graspmap::execute::human_reference_world(&human, &sc, &sim).unwrap();
        let mut readout = Readout::default();
        let (mut exact, mut bounded) = (
            BTreeMap::<String, f32>::new(),
            BTreeMap::<String, f32>::new(),
        );
        let (mut points, mut skipped) = (0usize, 0usize);
        close(&human, &mut w, pre, &sim, |w| {
            let named = hand_contacts_any(&human, w);
            let touching = readout.touching(&human, w);
            assert_eq!(named.len(), touching.len(), "{scene} at {} s", w.t);
            for (n, t) in named.iter().zip(touching) {
                assert_eq!(n.link, human.tree.link_ref(t.link).name);
                let finger = t.finger.map(|f| human.fingers[f.0].name.as_str());
                assert_eq!(n.finger, finger.unwrap_or("unassigned"));
                let pad = t.pad.map(|(p, c)| (human.pads[p].name.clone(), c));
                assert_eq!(n.pad, pad);
                let bits = |v: [f32; 3]| v.map(f32::to_bits);
                assert_eq!(bits(n.point), bits(t.point), "{scene} {}", n.link);
                assert_eq!(bits(n.normal), bits(t.normal), "{scene} {}", n.link);
                assert_eq!(
                    n.force_n.to_bits(),
                    t.force_n.to_bits(),
                    "{scene} {}",
                    n.link
                );
                let e = exact.entry(n.body.clone()).or_insert(0.0);
                *e = e.max(n.depth_m);
            }
            points += named.len();
            penetration_peaks(w, |b, bound, depth| {
                let mut name = String::new();
                body_name_into(b, &mut name);
                let d = depth();
                assert!(d <= bound, "{scene}: depth {d} above its bound {bound}");
                let p = bounded.entry(name).or_insert(0.0);
                if bound <= *p {
                    skipped += 1;
                } else {
                    *p = p.max(d);
                }
            });
        });
        assert!(
            points > 100,
            "{scene}: the hand closed on the object ({points} points)"
        );
        assert!(skipped > 0, "{scene}: the bound never spared a depth");
        assert_eq!(
            exact.len(),
            bounded.len(),
            "{scene}: {exact:?} vs {bounded:?}"
        );
        for (k, v) in &exact {
            assert_eq!(
                v.to_bits(),
                bounded[k].to_bits(),
                "{scene} {k}: {v} vs {}",
                bounded[k]
            );
        }
        assert!(exact["object"] > 0.0, "{scene}: some depth was measured");
    }
}

/// parry 0.31's manifold of two cylinders (the side of each approximated by one segment)
/// claims points deeper than the shapes are: the Karlsruhe ring and little fingers, which
/// flex in parallel planes ≥ 4 mm apart and can never touch, get manifold points millimetres
/// nearer than their true gap, and in a trial pushed each other with 65 N. The world's contact
/// hook gives the solver contacts of every such pair at least the shapes' exact (GJK) gap.
#[test]
fn cylinder_pairs_apart_never_get_solver_contacts_nearer_than_their_gap() {
    let hand = load_hand("karlsruhe");
    // Keep every hand–hand solver contact (no margin), so the solver sees what parry says.
    let d = SimParams::default();
    let params = SimParams {
        self_contact_margin_m: d.prediction_distance_m,
        ..d
    };
    let jid = |n: &str| {
        graspmap::model::JointId(hand.tree.joints.iter().position(|j| j.name == n).unwrap())
    };
    let (mut false_points, mut checked) = (0, 0);
    for (ring, pinky) in [(0.6f32, 0.2f32), (0.4, 0.6), (0.2, 0.4), (0.98, 0.4)] {
        let pre = graspmap::model::hand::Preshape {
            name: "test".into(),
            description: String::new(),
            open: vec![(jid("ring"), ring), (jid("pinky"), pinky)],
            close: vec![],
        };
        let mut w = in_free_space(
            &hand,
            &pre,
            Pose::from_translation(Vec3::new(0.0, 0.0, 0.8)),
            &params,
        );
        for _ in 0..5 {
            w.step();
        }
        for p in w.pw.narrow_phase.contact_pairs() {
            let (c1, c2) = (&w.pw.colliders[p.collider1], &w.pw.colliders[p.collider2]);
            if c1.shape().as_cylinder().is_none() || c2.shape().as_cylinder().is_none() {
                continue;
            }
            let gap = rapier3d::parry::query::distance(
                c1.position(),
                c1.shape(),
                c2.position(),
                c2.shape(),
            )
            .unwrap()
            .distance;
            if gap <= 0.0 {
                continue;
            }
            for m in p.manifolds() {
                false_points += m.points.iter().filter(|q| q.dist < gap - 1e-3).count();
                for c in m.data.solver_contacts.iter() {
                    checked += 1;
                    // The gap is measured after the step, the contact before it: 0.5 mm of
                    // slack for a step's motion, half the smallest false depth counted.
                    assert!(
                        c.dist >= gap - 5e-4,
                        "ring {ring} pinky {pinky}: a solver contact {:.2} mm apart, the shapes {:.2} mm",
                        c.dist * 1e3,
                        gap * 1e3
                    );
                }
            }
        }
        assert!(
            hand_self_pairs(&w).is_empty(),
            "ring {ring} pinky {pinky}: the open fingers touch nothing"
        );
    }
    assert!(
        false_points > 0,
        "parry's cylinder manifolds no longer claim false depths: the hook may go"
    );
    assert!(checked > 20, "only {checked} solver contacts checked");
}

#[test]
fn a_contact_force_is_an_impulse_the_solver_applied_in_that_step() {
    // Rapier writes impulses back only to the manifold points it solved. Its manifold reduction
    // solves at most four points per manifold, and a point left out keeps the impulse of the
    // last step it was solved in, unchanged while the link moves away (measured: 5.8 N on a
    // Barrett finger 3 mm from the can). The read-out gives a point only the impulse it got
    // this step: every point it reports with a force lies on the object, and a link's force is
    // the sum of its solved points' impulses.
    use graspmap::sim::contacts::Readout;
    use graspmap::sim::demo::palm_pose_for;
    use rapier3d::prelude::NEW_CONTACT_BIT;
    let hand = load_hand("barrett");
    let sim = SimParams::default();
    let can = object("large_cylinder");
    let pre = hand.preshape("wrap").unwrap();
    let (lo, _) = can.bounds();
    let world_t_can = Pose::from_translation(Vec3::new(0.0, 0.0, -lo.z + 1e-4));
    // Off the can's axis, so the fingers meet it at unequal times and slide along it.
    let world_t_palm = Pose::from_translation(Vec3::new(0.0, 0.012, 0.0))
        * palm_pose_for(&can, world_t_can, Placement::Side, 0.002);
    let base = world_t_palm * hand.base_t_palm().inverse();
    let mut w = SimWorld::build(
        &hand,
        base,
        &hand.tree.expand(&pre.open),
        &can,
        world_t_can,
        &[(object("table"), Pose::IDENTITY)],
        &sim,
    )
    .unwrap();
    hold_open(&hand, &mut w, pre);
    let mut readout = Readout::default();
    let dt = sim.dt;
    let (mut stale, mut forces, mut worst) = (0usize, 0usize, 0.0f32);
    close(&hand, &mut w, pre, &sim, |w| {
        use graspmap::sim::world::ColliderTag;
        let tag =
            |h: rapier3d::prelude::ColliderHandle| ColliderTag::decode(w.pw.colliders[h].user_data);
        // What the solver applied this step, per hand link on the can.
        let mut applied = std::collections::BTreeMap::<usize, f32>::new();
        for pair in w.pw.narrow_phase.contact_pairs() {
            let link = match (tag(pair.collider1), tag(pair.collider2)) {
                (Some(ColliderTag::Hand(l)), Some(ColliderTag::Object))
                | (Some(ColliderTag::Object), Some(ColliderTag::Hand(l))) => l.0,
                _ => continue,
            };
            for m in pair.solver_manifolds() {
                for (i, p) in m.points.iter().enumerate() {
                    let solved = m
                        .data
                        .solver_contacts
                        .iter()
                        .any(|c| (c.contact_id[0] & !NEW_CONTACT_BIT) as usize == i);
                    if solved {
                        *applied.entry(link).or_default() += p.data.impulse / dt;
                    } else if p.data.impulse > 0.0 {
                        stale += 1;
                    }
                }
            }
        }
        let object_collider = w.pw.bodies[w.object].colliders()[0];
        let co = &w.pw.colliders[object_collider];
        let mut read = std::collections::BTreeMap::<usize, f32>::new();
        for t in readout.touching(&hand, w) {
            if t.force_n > 0.0 && t.body == ColliderTag::Object {
                forces += 1;
                *read.entry(t.link.0).or_default() += t.force_n;
                let d = co
                    .shape()
                    .distance_to_point(co.position(), Vec3::from(t.point), true);
                worst = worst.max(d);
            }
        }
        for (link, f) in &read {
            let a = applied.get(link).copied().unwrap_or(0.0);
            assert!(
                (f - a).abs() <= 1e-3 * a.max(1.0),
                "{} at {:.3} s: read {f:.3} N, the solver applied {a:.3} N",
                hand.tree.link_ref(graspmap::model::LinkId(*link)).name,
                w.t
            );
        }
    });
    assert!(
        stale > 0,
        "no manifold point kept a stale impulse: the scenario no longer tests the rule"
    );
    assert!(forces > 100, "only {forces} contact forces read");
    assert!(
        worst < 1e-3,
        "a point {:.2} mm from the can was read as pushing it",
        worst * 1e3
    );
}

#[test]
fn the_hand_size_bench_prints_is_the_multibody_rapier_builds() {
    // `graspmap bench` reports each hand's DoF and colliders from its URDF; they must be what
    // the physics carries, or the cost-versus-size table in docs/performance.md is wrong.
    use graspmap::sim::world::ColliderTag;
    for (name, pre) in [
        ("barrett", "wrap"),
        ("karlsruhe", "power"),
        ("human", "large_diameter"),
    ] {
        let hand = load_hand(name);
        let w = in_free_space(
            &hand,
            hand.preshape(pre).unwrap(),
            Pose::from_translation(Vec3::new(0.0, 0.0, 0.5)),
            &SimParams::default(),
        );
        let dof: Vec<usize> =
            w.pw.multibody_joints
                .iter()
                .map(|(_, _, mb, _)| mb.ndofs())
                .collect();
        let colliders = w
            .pw
            .colliders
            .iter()
            .filter(|(_, c)| matches!(ColliderTag::decode(c.user_data), Some(ColliderTag::Hand(_))))
            .count();
        let printed = graspmap::bench::hand_size(&hand);
        assert!(
            !dof.is_empty() && dof.iter().all(|&d| d == printed.0),
            "{name}: multibody DoF {dof:?}, bench says {}",
            printed.0
        );
        assert_eq!(colliders, printed.1, "{name}: hand colliders");
    }
}

#[test]
fn the_start_penetration_is_measured_in_the_preshape_the_hand_is_built_in() {
    // Rapier moves attached colliders to their bodies only inside a step: a world measured
    // right after it was built must still see the hand in its open preshape, not at the zero
    // pose the links were inserted in. The human Large Diameter hand against its can: in the
    // shipped open preshape it is clear; with the index curled (MCP 1.3, PIP 1.5 rad) the index
    // lies deep inside the can.
    let human = load_hand("human");
    let sc = graspmap::model::Scene::load(&repo().join("scenes/large_diameter.json")).unwrap();
    let pre = human.preshape("large_diameter").unwrap();
    let base = sc.world_t_object * sc.object_t_palm * human.base_t_palm().inverse();
    let build = |q: &[f32]| {
        SimWorld::build_mounted(
            &human,
            base,
            q,
            (&sc.object, sc.world_t_object),
            &sc.fixtures,
            &SimParams::default(),
            graspmap::sim::Mount::Rigid,
        )
        .unwrap()
    };
    let open = human.tree.expand(&pre.open);
    assert!(build(&open).hand_penetration() < 0.0005);
    let mut curled = open.clone();
    for (joint, q) in [("index_mcp", 1.3), ("index_pip", 1.5)] {
        curled[human.tree.joint(joint).unwrap().0] = q;
    }
    let depth = build(&curled).hand_penetration();
    assert!(
        depth > 0.005,
        "the curled index is only {:.1} mm inside the can",
        depth * 1e3
    );
}

/// `squeeze_s` (off by default): the stalled fingers keep pressing with their stall torque for
/// that long after the last one stalls, and only then is the grasp read. The stalls themselves
/// are untouched, the same links stay on the can and they still press.
#[test]
fn a_squeeze_after_the_last_stall_keeps_the_fingers_pressing() {
    use std::collections::BTreeSet;
    let hand = load_hand("barrett");
    let run = |squeeze_s: f32| {
        let p = SimParams {
            squeeze_s,
            ..SimParams::default()
        };
        run_close(
            &hand,
            "wrap",
            &object("large_cylinder"),
            &[(object("table"), Pose::IDENTITY)],
            Placement::Side,
            0.002,
            &p,
        )
        .unwrap()
    };
    let (plain, squeezed) = (run(0.0), run(0.2));
    let extra = squeezed.outcome.duration_s - plain.outcome.duration_s;
    let dt = SimParams::default().dt;
    assert!(
        (extra - 0.2).abs() <= 1.5 * dt,
        "the squeeze added {extra} s, asked 0.2 s"
    );
    let ends = |r: &graspmap::sim::demo::CloseResult| {
        r.outcome
            .joints
            .iter()
            .map(|j| (j.joint.clone(), j.stalled, j.reached_target))
            .collect::<Vec<_>>()
    };
    assert_eq!(ends(&plain), ends(&squeezed), "the stalls changed");
    let links = |r: &graspmap::sim::demo::CloseResult| {
        r.contacts
            .iter()
            .filter(|c| c.force_n > 0.0)
            .map(|c| c.link.clone())
            .collect::<BTreeSet<_>>()
    };
    assert!(links(&plain).len() >= 3, "{:?}", links(&plain));
    assert_eq!(links(&plain), links(&squeezed));
    let force =
        |r: &graspmap::sim::demo::CloseResult| r.contacts.iter().map(|c| c.force_n).sum::<f32>();
    assert!(
        force(&squeezed) > 0.5 * force(&plain),
        "after the squeeze {} N on the can, {} N at the last stall",
        force(&squeezed),
        force(&plain)
    );
    for bad in [-0.1, f32::NAN, 11.0] {
        let p = SimParams {
            squeeze_s: bad,
            ..SimParams::default()
        };
        assert!(p.validate().is_err(), "squeeze_s {bad} accepted");
    }
}
