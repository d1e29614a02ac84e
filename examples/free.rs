use graspmap::math::{Pose, Vec3};
use graspmap::model::{HandModel, ObjectModel};
use graspmap::sim::close::{close, hold_open, sample};
use graspmap::sim::{SimParams, SimWorld};
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let hand = HandModel::load(std::path::Path::new(&format!("hands/{}", a[1]))).unwrap();
    let pre = hand.preshape(&a[2]).unwrap();
    let far = Pose::from_translation(Vec3::new(5.0, 5.0, 0.0));
    let obj = ObjectModel::load(std::path::Path::new("objects/small_block.urdf")).unwrap();
    let table = vec![(
        ObjectModel::load(std::path::Path::new("objects/table.urdf")).unwrap(),
        far,
    )];
    let p = SimParams::default();
    let mut w = SimWorld::build(
        &hand,
        Pose::from_translation(Vec3::new(0.0, 0.0, 0.5)),
        &hand.tree.expand(&pre.open),
        &obj,
        far,
        &table,
        &p,
    )
    .unwrap();
    hold_open(&hand, &mut w, pre);
    let names: Vec<String> = pre
        .close
        .iter()
        .map(|c| hand.tree.joint_ref(c.joint).name.clone())
        .collect();
    println!("{names:?}");
    let out = close(&hand, &mut w, pre, &p, |w| {
        if w.steps % 12 == 0 {
            let s = sample(&hand, w);
            let v: Vec<String> = pre
                .close
                .iter()
                .map(|c| format!("{:.3}/{:.2}", s.q[c.joint.0], w.joint_velocity(c.joint)))
                .collect();
            println!("t={:.2} {}", w.t, v.join(" "));
        }
    });
    println!("{:?}", out.joints);
}
