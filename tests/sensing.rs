//! The robot feels through its sensors only: a palm-pad press on the known table is the
//! table's (not a touch), the same press on an object is a palm touch, and a push on a link
//! without a pad is felt as a joint-torque rise, never as a pad touch.
use super::util::*;
use graspmap::execute::sensing::{KnownFixtures, Senses, Sensor};
use graspmap::math::{Pose, Quat, Vec3};
use graspmap::model::{HandModel, ObjectModel};
use graspmap::sim::close::hold_open;
use graspmap::sim::contacts::Readout;
use graspmap::sim::{SimParams, SimWorld};

fn object(name: &str) -> ObjectModel {
    ObjectModel::load(&repo().join("objects").join(format!("{name}.urdf"))).unwrap()
}

/// A 20 x 20 x 200 mm post standing on the table (narrower than the Barrett finger spacing,
/// taller than its fingers, so only the palm pad can land on its top).
fn post() -> ObjectModel {
    let d = setup("sensing_post");
    let p = write(
        &d,
        "post.urdf",
        r#"<robot name="post"><link name="body">
<inertial><origin xyz="0 0 0.1"/><mass value="2"/><inertia ixx="0.007" ixy="0" ixz="0" iyy="0.007" iyz="0" izz="0.0001"/></inertial>
<collision><origin xyz="0 0 0.1"/><geometry><box size="0.02 0.02 0.2"/></geometry></collision>
</link></robot>"#,
    );
    ObjectModel::load(&p).unwrap()
}

/// Lowers the Barrett hand (wrap preshape: fingers straight), palm down, from 10 mm over the
/// post's top at 5 cm/s until its palm pad reads more than 1 N; returns what the senses
/// reported on the way and the largest palm-pad force seen.
fn press_palm_down(
    hand: &HandModel,
    fixtures: &[(ObjectModel, Pose)],
    object: &ObjectModel,
    world_t_object: Pose,
) -> (Vec<graspmap::execute::sensing::Felt>, f32) {
    let params = SimParams::default();
    // Palm +z (its normal) points down.
    let world_t_palm = Pose::from_parts(
        Vec3::new(0.0, 0.0, 0.21),
        Quat::from_rotation_x(std::f32::consts::PI),
    );
    let base = world_t_palm * hand.base_t_palm().inverse();
    let pre = hand.preshape("wrap").unwrap();
    let mut w = SimWorld::build(
        hand,
        base,
        &hand.tree.expand(&pre.open),
        object,
        world_t_object,
        fixtures,
        &params,
    )
    .unwrap();
    hold_open(hand, &mut w, pre);
    for _ in 0..60 {
        w.drive_wrist(base);
        w.step();
    }
    let mut senses = Senses::tare(hand, &w, KnownFixtures::new(fixtures));
    let mut felt = Vec::new();
    let mut peak: f32 = 0.0;
    let mut p = world_t_palm;
    let mut readout = Readout::default();
    for _ in 0..2000 {
        p.translation.z -= 0.05 * params.dt;
        w.drive_wrist(p * hand.base_t_palm().inverse());
        w.step();
        let contacts = readout.touching(hand, &w);
        let pad = contacts
            .iter()
            .filter(|c| c.pad.is_some_and(|x| hand.pads[x.0].name == "palm"))
            .map(|c| c.force_n)
            .sum::<f32>();
        peak = peak.max(pad);
        felt.extend(senses.feel(hand, &w, contacts));
        if pad > 1.0 {
            break;
        }
    }
    (felt, peak)
}

#[test]
fn a_palm_press_on_a_known_fixture_is_not_a_touch_but_on_the_object_it_is() {
    let hand = load_hand("barrett");
    let table = (object("table"), Pose::IDENTITY);
    let far = Pose::from_translation(Vec3::new(3.0, 3.0, 0.0));
    // The post as a fixture (the robot knows it): pressing its top is not a touch.
    let (felt, peak) = press_palm_down(
        &hand,
        &[table.clone(), (post(), Pose::IDENTITY)],
        &object("small_block"),
        far,
    );
    assert!(peak > 1.0, "the palm pad pressed the post ({peak} N)");
    assert!(
        felt.iter().all(|f| !(f.sensor == Sensor::Pad && f.palm)),
        "a press on a known fixture must not be a palm touch: {felt:?}"
    );
    // The same post as the object (unknown to the robot): a palm touch.
    let (felt, _) = press_palm_down(&hand, &[table], &post(), Pose::IDENTITY);
    assert!(
        felt.iter().any(|f| f.sensor == Sensor::Pad && f.palm),
        "the palm pad on the object is a palm touch: {felt:?}"
    );
}

#[test]
fn known_fixture_distance_is_geometric() {
    let k = KnownFixtures::new(&[(object("table"), Pose::IDENTITY)]);
    assert_close(
        k.distance_to(Vec3::new(0.1, 0.1, 0.0)),
        0.0,
        1e-5,
        "on the top",
    );
    assert_close(
        k.distance_to(Vec3::new(0.1, 0.1, 0.05)),
        0.05,
        1e-5,
        "50 mm above",
    );
}

/// A Barrett trial of a shipped scene with the object believed off by `error` (no hold test),
/// and the scene.
fn barrett_trial(
    scene: &str,
    error: &str,
    cp: &graspmap::execute::ControllerParams,
) -> (graspmap::model::Scene, graspmap::execute::trial::Trial) {
    use graspmap::execute::trial::human_grasp_centre;
    use graspmap::execute::{run_trial, ObjectError, TrialSpec};
    let hand = load_hand("barrett");
    let human = load_hand("human");
    let path = repo().join(format!("scenes/{scene}.json"));
    let sc = graspmap::model::Scene::load(&path).unwrap();
    let err = ObjectError::parse(error).unwrap();
    let spec = TrialSpec::single(&hand.name, &sc.name, err, 0, false);
    let centre = human_grasp_centre(Some(&human), sc.grasp);
    let t = run_trial(&hand, &sc, &spec, centre, &SimParams::default(), cp).unwrap();
    (sc, t)
}

#[test]
fn a_finger_that_hits_first_is_felt_by_joint_torque_and_triggers_a_replan() {
    // Barrett Small Diameter with the handle believed 5 cm off at 60 deg: f1's knuckle meets
    // the handle first; f1 has no pad there, so only its joint torque can report it.
    use graspmap::execute::ControllerParams;
    let hand = load_hand("barrett");
    let (_, t) = barrett_trial("small_diameter", "5cm@60deg", &ControllerParams::default());
    let e = t.execution.unwrap();
    let first = e.first_touch.expect("something was felt");
    assert_eq!(first.sensor, Sensor::JointTorque, "{first:?}");
    assert_eq!(first.finger, "f1", "{first:?}");
    assert!(!e.replans.is_empty(), "a finger touch replans");
    let pad_links: Vec<String> = hand
        .pads
        .iter()
        .map(|p| hand.tree.link_ref(p.link).name.clone())
        .collect();
    for r in &e.replans {
        if r.touch.sensor == Sensor::Pad {
            assert!(pad_links.contains(&r.touch.link), "{:?}", r.touch);
        }
        assert!(
            !r.touch.palm,
            "a palm touch ends the loop, it never replans"
        );
    }
}

/// Barrett Large Diameter with the can believed 5 cm off at 60 deg: F1's proximal link, which
/// has no pad, strikes the can first, and the push runs along the finger, so its joint torque
/// does not rise. With the arm's external-wrench observer off (`wrist_touch_n` 0) nothing
/// feels it and the can is driven along the table before the hand closes; with it (the
/// default, 3 N) the strike is a touch, located on the force's line of action near the can,
/// the hand replans once and the can stays where it was.
#[test]
fn a_strike_no_sensor_feels_is_felt_by_the_arms_external_force_observer() {
    use graspmap::execute::ControllerParams;
    let trial = |cp: &ControllerParams| barrett_trial("large_diameter", "5cm@60deg", cp);
    let cp = ControllerParams::default();
    assert_eq!(cp.wrist_touch_n, 3.0);
    // A log's parameter record written before the touch existed reads "off", the behaviour it
    // was made with, so `replay --verify` re-simulates it as it ran.
    let old: ControllerParams = serde_json::from_str(r#"{"wrist_guard_n": 30.0}"#).unwrap();
    assert_eq!((old.wrist_touch_n, old.wrist_guard_n), (0.0, 30.0));
    let (_, off) = trial(&ControllerParams {
        wrist_touch_n: 0.0,
        ..cp
    });
    assert!(
        off.physics.object_displacement_before_close_m > 0.03,
        "unfelt, the strike drives the can: {} m",
        off.physics.object_displacement_before_close_m
    );
    let (sc, on) = trial(&cp);
    let e = on.execution.as_ref().unwrap();
    let first = e.first_touch.as_ref().expect("the strike is felt");
    assert_eq!(first.sensor, Sensor::ExternalForce, "{first:?}");
    assert!(first.force_n > 3.0, "{first:?}");
    let can = sc.world_t_object.translation;
    let p = Vec3::new(first.point[0], first.point[1], first.point[2]);
    let off_axis = ((p - can) * Vec3::new(1.0, 1.0, 0.0)).length();
    assert!(
        off_axis < 0.06,
        "located {off_axis} m from the can's axis: {first:?}"
    );
    assert_eq!(e.replans.len(), 1, "{:?}", e.replans);
    assert!(
        on.physics.object_displacement_before_close_m < 0.005,
        "felt, the can stays: {} m",
        on.physics.object_displacement_before_close_m
    );
}

/// The entry of a line of action into the hand is on the side the force pushes from: a push on
/// the palm from in front enters at the palm's face, from behind at the back of the hand; a line
/// that misses the hand has none.
#[test]
fn a_line_of_action_enters_the_hand_on_the_side_it_pushes_from() {
    use graspmap::execute::sensing::line_entry_on_hand;
    let hand = load_hand("barrett");
    let pre = hand.preshape("wrap").unwrap();
    let far = Pose::from_translation(Vec3::new(5.0, 5.0, 0.0));
    let w = SimWorld::build(
        &hand,
        Pose::IDENTITY,
        &hand.tree.expand(&pre.open),
        &object("small_block"),
        far,
        &[],
        &SimParams::default(),
    )
    .unwrap();
    let palm = w.link_pose(hand.palm);
    let (c, n) = (palm.translation, palm.rotation * Vec3::Z);
    let front = line_entry_on_hand(&hand, &w, c, -n).expect("a push on the palm");
    let back = line_entry_on_hand(&hand, &w, c, n).expect("a push on the back");
    let (hf, hb) = ((front - c).dot(n), (back - c).dot(n));
    // The palm frame sits on the palm's face; the hand is tens of millimetres deep behind it.
    assert!(
        hf.abs() < 1e-3 && hb < -0.03,
        "front {hf} m, back {hb} m along the palm normal"
    );
    assert!((front - c - n * hf).length() < 1e-4, "on the line: {front}");
    assert!(line_entry_on_hand(&hand, &w, c + Vec3::new(0.5, 0.5, 0.5), -n).is_none());
}

/// A touch felt through the wrist can be located where the force's line of action enters the
/// hand's own surface (`touch_on_hand`: intrinsic contact sensing from the robot's link shapes at
/// its joint angles). On the Barrett Large Diameter strike (F1's proximal link on the can, one
/// contact) that is the contact itself, on the can's side; the default, the line's point
/// nearest the palm centre, lies inside the can. A record without the field reads "off".
#[test]
fn a_wrist_felt_touch_is_located_where_its_line_of_action_enters_the_hand() {
    use graspmap::execute::ControllerParams;
    use graspmap::model::urdf::Geometry;
    let cp = ControllerParams::default();
    assert!(!cp.touch_on_hand);
    let old: ControllerParams = serde_json::from_str(r#"{"wrist_touch_n": 3.0}"#).unwrap();
    assert!(!old.touch_on_hand);
    let located = |cp: &ControllerParams| {
        let (sc, t) = barrett_trial("large_diameter", "5cm@60deg", cp);
        let first = t
            .execution
            .unwrap()
            .first_touch
            .expect("the strike is felt");
        assert_eq!(first.sensor, Sensor::ExternalForce, "{first:?}");
        let can = sc.world_t_object.translation;
        let p = Vec3::new(first.point[0], first.point[1], first.point[2]);
        let Geometry::Cylinder { radius, length } = sc.object.shapes[0].geometry else {
            panic!("the Large Diameter object is a cylinder");
        };
        (
            ((p - can) * Vec3::new(1.0, 1.0, 0.0)).length(),
            p.z - can.z,
            radius,
            length,
        )
    };
    let (off_axis, z, radius, length) = located(&ControllerParams {
        touch_on_hand: true,
        ..cp
    });
    assert!(
        (off_axis - radius).abs() < 1e-3 && z > 0.0 && z < length,
        "on the hand's surface the touch is on the can's side: {off_axis} m from its axis \
         (radius {radius}), {z} m up"
    );
    let (nearest_palm, ..) = located(&cp);
    assert!(
        nearest_palm < radius - 5e-3,
        "the line's point nearest the palm centre is inside the can: {nearest_palm} m"
    );
}

#[test]
fn shape_distance_survives_the_gjk_run_that_puts_a_standing_handle_164_mm_off_the_table() {
    // The fixture check, the scene checks and the miss clearance measure distances between
    // shapes. parry's `query::distance` runs one exact GJK from a fresh start, and for this
    // pose — the 25 mm handle standing on the 1 m table, 0.05 mm into it, from the default
    // sweep — it stops at points 164 mm apart. `math::shape_distance` decides touch first.
    use graspmap::math::{shape_distance, TOUCH_TOLERANCE_M};
    use rapier3d::parry::query;
    use rapier3d::parry::shape::{Cuboid, Cylinder};
    let table = Cuboid::new(Vec3::new(0.5, 0.5, 0.02));
    let handle = Cylinder::new(0.055, 0.0125);
    let world_t_table = Pose::from_translation(Vec3::new(0.0, 0.0, -0.02));
    let q = Quat::from_xyzw(0.706472, -0.0056497166, -0.00832339, 0.70766956).normalize();
    let world_t_handle = Pose::from_parts(Vec3::new(0.00065035996, -4.231053e-5, 0.054998793), q);
    let overlap = query::contact(&world_t_table, &table, &world_t_handle, &handle, 0.0)
        .unwrap()
        .expect("the handle stands on the table");
    assert!(overlap.dist <= 0.0, "{}", overlap.dist);
    let d = shape_distance(&world_t_table, &table, &world_t_handle, &handle);
    assert!(d <= TOUCH_TOLERANCE_M, "a touching pair {d} m apart");
    let parry = query::distance(&world_t_table, &table, &world_t_handle, &handle)
        .unwrap()
        .distance;
    assert!(
        parry > 0.1,
        "parry's distance is right here now ({parry} m): the note in math::shape_distance may go"
    );
    // Apart, it is the true distance: the handle lifted 30 mm.
    let lifted = Pose::from_translation(Vec3::new(0.0, 0.0, 0.03)) * world_t_handle;
    let d = shape_distance(&world_t_table, &table, &lifted, &handle);
    assert!((d - 0.03).abs() < 2e-3, "lifted 30 mm: {d} m");
}
