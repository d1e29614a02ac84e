//! Where a free-space physics step goes: a hand held open far from everything, its DoF and the
//! contact pairs Rapier carries.
//! `cargo run --release --example step_cost -- HAND [PRESHAPE] [PREDICTION_M] [SELF_MARGIN_M]`.
use graspmap::math::Pose;
use graspmap::model::{HandModel, ObjectModel};
use graspmap::sim::world::ColliderTag;
use graspmap::sim::{SimParams, SimWorld};
use std::path::Path;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let name = args.first().map(String::as_str).unwrap_or("karlsruhe");
    let hand = HandModel::load(&Path::new("hands").join(name))?;
    let pre_name = args.get(1).cloned().unwrap_or_else(|| "power".into());
    let pre = hand.preshape(&pre_name)?;
    let obj = ObjectModel::load(Path::new("objects/large_cylinder.urdf"))?;
    let far = Pose::from_translation(graspmap::math::Vec3::new(0.0, 0.0, 0.8));
    let mut params = SimParams::default();
    if let Some(d) = args.get(2) {
        params.prediction_distance_m = d.parse()?;
    }
    if let Some(m) = args.get(3) {
        params.self_contact_margin_m = m.parse()?;
    }
    let mut w = SimWorld::build(
        &hand,
        far,
        &hand.tree.expand(&pre.open),
        &obj,
        Pose::from_translation(graspmap::math::Vec3::new(0.5, 0.0, 0.1)),
        &[],
        &params,
    )?;
    graspmap::sim::close::hold_open(&hand, &mut w, pre);
    for _ in 0..50 {
        w.drive_wrist(far);
        w.step();
    }
    let mut pairs = 0;
    let mut points = 0;
    let mut hand_hand = 0;
    let (mut dmin, mut dmax) = (f32::MAX, f32::MIN);
    for p in w.pw.narrow_phase.contact_pairs() {
        let n: usize = p.manifolds().iter().map(|m| m.points.len()).sum();
        if n == 0 {
            continue;
        }
        pairs += 1;
        points += n;
        for m in p.manifolds() {
            for q in &m.points {
                dmin = dmin.min(q.dist);
                dmax = dmax.max(q.dist);
            }
        }
        let tag =
            |c: rapier3d::prelude::ColliderHandle| ColliderTag::decode(w.pw.colliders[c].user_data);
        if let (Some(ColliderTag::Hand(_)), Some(ColliderTag::Hand(_))) =
            (tag(p.collider1), tag(p.collider2))
        {
            hand_hand += 1;
        }
    }
    let mb =
        w.pw.multibody_joints
            .iter()
            .next()
            .map(|(_, _, mb, _)| mb.ndofs());
    let t0 = Instant::now();
    let n = 200;
    for _ in 0..n {
        w.drive_wrist(far);
        w.step();
    }
    println!(
        "{name} '{pre_name}' in free space: multibody DoF {mb:?}, {} colliders, {pairs} contact pairs with points ({hand_hand} hand-hand, {points} points, dist {:.1}..{:.1} mm; prediction {:.1} mm): {:.0} µs/step",
        w.pw.colliders.len(),
        dmin * 1e3,
        dmax * 1e3,
        w.pw.integration_parameters.prediction_distance() * 1e3,
        t0.elapsed().as_secs_f64() * 1e6 / n as f64
    );
    Ok(())
}
