use graspmap::math::{Pose, Vec3};
use graspmap::model::{HandModel, Scene};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let hand = HandModel::load(std::path::Path::new(&format!("hands/{}", args[1]))).unwrap();
    let pre = hand.preshape(&args[2]).unwrap();
    let mut open = pre.open.clone();
    for a in &args[3..] {
        let (j, v) = a.split_once('=').unwrap();
        let jid = hand.tree.joint(j).unwrap();
        open.retain(|(k, _)| *k != jid);
        open.push((jid, v.parse().unwrap()));
    }
    let q = hand.tree.expand(&open);
    let palm_t_base = hand.base_t_palm().inverse();
    let poses = hand.tree.forward_kinematics(&q, palm_t_base);
    for (i, l) in hand.tree.links.iter().enumerate() {
        if l.collisions.is_empty() {
            continue;
        }
        let p = poses[i];
        let reach = l
            .collisions
            .iter()
            .map(|s| graspmap::model::report::support(s, Vec3::Z).z)
            .fold(0.0f32, f32::max);
        let tip = p.transform_point(Vec3::new(0.0, 0.0, reach));
        println!(
            "{:14} origin [{:7.1} {:7.1} {:7.1}] tip [{:7.1} {:7.1} {:7.1}]",
            l.name,
            p.translation.x * 1e3,
            p.translation.y * 1e3,
            p.translation.z * 1e3,
            tip.x * 1e3,
            tip.y * 1e3,
            tip.z * 1e3
        );
    }
    let _ = (Pose::IDENTITY, Scene::load);
}
