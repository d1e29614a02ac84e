// A human reference's contact depth and force on one link, every 0.1 s of closing, at dt, dt/2
// and dt/4 (development aid, not part of the harness; docs/convergence.md "Joint damping").
//   cargo run --release --example contact_depth SCENE LINK      e.g. power_sphere little_dist
use graspmap::model::{HandModel, Scene};
use graspmap::sim::world::{Mount, SimWorld};
use graspmap::sim::SimParams;
use std::path::Path;
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let link = a[2].clone();
    let human = HandModel::load(Path::new("hands/human")).unwrap();
    let scene = Scene::load(Path::new(&format!("scenes/{}.json", a[1]))).unwrap();
    for div in [1.0f32, 2.0, 4.0] {
        let mut sim = SimParams::default();
        sim.dt /= div;
        let entry = human.mapping_for(scene.grasp).unwrap();
        let pre = human.preshape(&entry.preshape).unwrap();
        let base = scene.world_t_object * scene.object_t_palm * human.base_t_palm().inverse();
        let mut w = SimWorld::build_mounted(
            &human,
            base,
            &human.tree.expand(&pre.open),
            (&scene.object, scene.world_t_object),
            &scene.fixtures,
            &sim,
            Mount::Rigid,
        )
        .unwrap();
        w.fix_object();
        graspmap::sim::close::hold_open(&human, &mut w, pre);
        for _ in 0..(sim.settle_s / sim.dt).round() as usize {
            w.drive_wrist(base);
            w.step();
        }
        let mut next = 0.0f32;
        let t0 = w.t;
        println!("== dt/{div}");
        let c = graspmap::sim::close::close(&human, &mut w, pre, &sim, |w| {
            if w.t - t0 >= next {
                next += 0.1;
                let cs = graspmap::sim::contacts::hand_contacts_any(&human, w);
                let mut s = String::new();
                for c in cs.iter().filter(|c| c.link == link) {
                    s += &format!(" d {:.2} f {:.2};", c.depth_m * 1e3, c.force_n);
                }
                println!("  t {:.2}{}", w.t - t0, s);
            }
        });
        println!("  closed {:.2}s", c.duration_s);
    }
}
