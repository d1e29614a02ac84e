// Development aid: draws a human reference grasp at the end of closing (the human reference is
// not logged, so `graspmap render` cannot show it), thumb red, index blue, the rest grey, the
// object orange, one picture per view side by side; prints the start penetration and the
// thumb's and index's joint values. Used to place the Small Diameter thumb (hands/human/README.md).
// cargo run --release --example human_picture -- HUMAN_DIR SCENE.json OUT.png [AZ,EL ...]
// (views in degrees: azimuth about +z from +x, elevation above the table; default 90,10 30,30 0,80)
use graspmap::execute::trial::human_reference_world;
use graspmap::math::{Pose, Vec3};
use graspmap::model::urdf::{JointId, LinkId, Shape};
use graspmap::model::{HandModel, Scene};
use graspmap::render::raster::{draw, Camera, Picture, RgbImage};
use graspmap::sim::SimParams;
use std::path::Path;

const SIZE: usize = 400;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().collect();
    if a.len() < 4 {
        return Err("usage: human_picture HUMAN_DIR SCENE.json OUT.png [AZ,EL ...]".into());
    }
    let views: Vec<(f32, f32)> = if a.len() > 4 {
        a[4..]
            .iter()
            .map(|v| {
                let (az, el) = v.split_once(',').ok_or(format!("view '{v}': AZ,EL"))?;
                Ok((az.parse()?, el.parse()?))
            })
            .collect::<Result<_, Box<dyn std::error::Error>>>()?
    } else {
        vec![(90.0, 10.0), (30.0, 30.0), (0.0, 80.0)]
    };
    let human = HandModel::load(Path::new(&a[1]))?;
    let scene = Scene::load(Path::new(&a[2]))?;
    let sim = SimParams::default();
    let (mut w, pre, start_penetration_m) = human_reference_world(&human, &scene, &sim)?;
    println!("start penetration {:.1} mm", start_penetration_m * 1e3);
    graspmap::sim::close::close(&human, &mut w, pre, &sim, |_| {});
    for (ji, j) in human.tree.joints.iter().enumerate() {
        if j.is_movable() && (j.name.starts_with("thumb") || j.name.starts_with("index")) {
            println!("{:16} {:.3} rad", j.name, w.joint_position(JointId(ji)));
        }
    }
    let mut pic = Picture::default();
    let mut add = |shapes: &[Shape], world: Pose, colour: [f32; 3]| {
        graspmap::render::trial::add_shapes(&mut pic, shapes, world, colour, true)
    };
    add(&scene.object.shapes, w.object_pose(), [0.8, 0.7, 0.2]);
    for (li, l) in human.tree.links.iter().enumerate() {
        let colour = if l.name.starts_with("thumb") {
            [0.9, 0.2, 0.2]
        } else if l.name.starts_with("index") {
            [0.2, 0.4, 0.9]
        } else {
            [0.7, 0.7, 0.75]
        };
        add(&l.collisions, w.link_pose(LinkId(li)), colour);
    }
    let (centre, radius) = pic.focus_sphere();
    let mut strip = RgbImage::filled(SIZE * views.len(), SIZE, [255, 255, 255]);
    for (i, &(az, el)) in views.iter().enumerate() {
        let (az, el): (f32, f32) = (az.to_radians(), el.to_radians());
        let view_dir = -Vec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
        let cam = Camera::framing(centre, radius, view_dir, SIZE, SIZE);
        strip.blit(&draw(&pic, &cam), SIZE * i, 0);
    }
    std::fs::write(&a[3], strip.png())?;
    println!("wrote {}", a[3]);
    Ok(())
}
