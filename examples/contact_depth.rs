// A human reference's contact depth and force on one link, every 0.1 s of closing, at dt, dt/2
// and dt/4 (development aid, not part of the harness; docs/convergence.md "Joint damping").
//   cargo run --release --example contact_depth SCENE LINK      e.g. power_sphere little_dist
use graspmap::execute::human_reference_world;
use graspmap::model::{HandModel, Scene};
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
        let (mut w, pre, _) = human_reference_world(&human, &scene, &sim).unwrap();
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
