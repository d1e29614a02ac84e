// Development aid: where every link of a robot hand ends up relative to the object at the end
// of closing (object frame; for a cylinder also the radial distance to its surface).
// cargo run --release --example grasp_geometry -- HANDS_DIR HAND SCENE [RHO@BETA]
use graspmap::execute::trial::human_grasp_centre;
use graspmap::execute::{run_trial, ControllerParams, ObjectError, TrialSpec};
use graspmap::math::{Pose, Quat, Vec3};
use graspmap::model::{HandModel, Scene};
use graspmap::sim::SimParams;
use std::path::Path;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let hands = Path::new(&a[1]);
    let hand = HandModel::load(&hands.join(&a[2])).unwrap();
    let human = HandModel::load(&hands.join("human")).unwrap();
    let sc = Scene::load(Path::new(&format!("scenes/{}.json", a[3]))).unwrap();
    let err = a
        .get(4)
        .map(|s| ObjectError::parse(s).unwrap())
        .unwrap_or_default();
    let spec = TrialSpec::single(&hand.name, &sc.name, err, 0, false);
    let hc = human_grasp_centre(Some(&human), sc.grasp);
    let t = run_trial(
        &hand,
        &sc,
        &spec,
        hc,
        &SimParams::default(),
        &ControllerParams::default(),
    )
    .unwrap();
    let e = t.execution.as_ref().unwrap();
    let close = e.waypoints.iter().find(|w| w.kind == "close").unwrap();
    let [x, y, z, w] = close.orientation_xyzw;
    let world_t_palm = Pose::from_parts(Vec3::from(close.position), Quat::from_xyzw(x, y, z, w));
    let base = world_t_palm * hand.base_t_palm().inverse();
    let o = t.object_pose_after_close;
    let [x, y, z, w] = o.xyzw;
    let world_t_obj = Pose::from_parts(Vec3::from(o.xyz), Quat::from_xyzw(x, y, z, w));
    let fk = hand.tree.forward_kinematics(&t.final_joints, base);
    let radius: f32 = a.get(5).map(|r| r.parse().unwrap()).unwrap_or(0.033);
    println!("link                 object-frame position mm     radial-gap mm  (radius {radius})");
    for (l, p) in hand.tree.links.iter().zip(&fk) {
        let q = world_t_obj.inverse() * *p;
        let v = q.translation * 1e3;
        let r = (v.x * v.x + v.y * v.y).sqrt() - radius * 1e3;
        println!(
            "{:<20} [{:7.1} {:7.1} {:7.1}]   {:7.1}",
            l.name, v.x, v.y, v.z, r
        );
    }
    println!(
        "fingers in contact {:?}; held {:?}",
        t.fingers_in_contact(),
        t.hold.map(|h| h.held)
    );
    for c in &t.contacts {
        let q = world_t_obj.inverse() * Vec3::from(c.point) * 1e3;
        println!(
            "  contact {:<12} [{:6.1} {:6.1} {:6.1}] {:.2} N",
            c.link, q.x, q.y, q.z, c.force_n
        );
    }
}
