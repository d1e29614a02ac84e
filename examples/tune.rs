// Random search over a hand's joints: minimise the distance between two links' tips.
// usage: tune HAND PRESHAPE LINK_A LINK_B joint=lo:hi ... [fixed=v]
use graspmap::math::{Pose, Vec3};
use graspmap::model::HandModel;
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let hand = HandModel::load(std::path::Path::new(&format!("hands/{}", a[1]))).unwrap();
    let pre = hand.preshape(&a[2]).unwrap();
    let (la, lb) = (
        hand.tree.link(&a[3]).unwrap(),
        hand.tree.link(&a[4]).unwrap(),
    );
    let mut ranges = vec![];
    let mut fixed = pre.open.clone();
    for s in &a[5..] {
        let (j, v) = s.split_once('=').unwrap();
        let jid = hand.tree.joint(j).unwrap();
        if let Some((lo, hi)) = v.split_once(':') {
            ranges.push((jid, lo.parse::<f32>().unwrap(), hi.parse::<f32>().unwrap()));
        } else {
            fixed.retain(|(k, _)| *k != jid);
            fixed.push((jid, v.parse().unwrap()));
        }
    }
    let tip = |poses: &Vec<Pose>, l: graspmap::model::LinkId| {
        let link = hand.tree.link_ref(l);
        let r = link
            .collisions
            .iter()
            .map(|s| graspmap::model::report::support(s, Vec3::Z).z)
            .fold(0.0f32, f32::max);
        poses[l.0].transform_point(Vec3::new(0.0, 0.0, r))
    };
    let mut seed = 12345u64;
    let mut rnd = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed % 1_000_000) as f32 / 1e6
    };
    let mut best = (f32::INFINITY, vec![]);
    for _ in 0..200000 {
        let mut q = fixed.clone();
        let vals: Vec<f32> = ranges
            .iter()
            .map(|(_, lo, hi)| lo + (hi - lo) * rnd())
            .collect();
        for ((j, _, _), v) in ranges.iter().zip(&vals) {
            q.retain(|(k, _)| k != j);
            q.push((*j, *v));
        }
        let poses = hand
            .tree
            .forward_kinematics(&hand.tree.expand(&q), hand.base_t_palm().inverse());
        let target: f32 = std::env::var("TARGET")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(0.0);
        let d = ((tip(&poses, la) - tip(&poses, lb)).length() - target).abs();
        if d < best.0 {
            best = (d, vals);
        }
    }
    let mut q = fixed.clone();
    for ((j, _, _), v) in ranges.iter().zip(&best.1) {
        q.retain(|(k, _)| k != j);
        q.push((*j, *v));
    }
    let poses = hand
        .tree
        .forward_kinematics(&hand.tree.expand(&q), hand.base_t_palm().inverse());
    println!("best distance {:.1} mm", best.0 * 1e3);
    for ((j, _, _), v) in ranges.iter().zip(&best.1) {
        println!("  {} = {:.3}", hand.tree.joint_ref(*j).name, v);
    }
    println!(
        "  tip {} at {:?} mm, tip {} at {:?} mm (palm frame)",
        a[3],
        tip(&poses, la) * 1e3,
        a[4],
        tip(&poses, lb) * 1e3
    );
}
