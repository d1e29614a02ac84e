//! A depth-shaded, segmented image of the human hand by ray casting against its own collision
//! primitives (parry), orthographic camera. Deterministic; no object in the image.

use super::hog::GrayImage;
use crate::math::{Pose, Quat, Vec3};
use crate::model::HandModel;
use rapier3d::parry::query::Ray;
use rapier3d::prelude::SharedShape;

/// Camera settings of a render.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// Camera → hand (palm frame) rotation: the camera looks along its +z.
    pub camera_t_hand: Quat,
    /// Image side, px.
    pub size: usize,
    /// Half-width of the imaged square at scale 1, m (default 0.12).
    pub half_extent_m: f32,
    /// Apparent size factor (> 1 = hand looks bigger; models distance and hand size).
    pub scale: f32,
}

struct Prim {
    shape: SharedShape,
    pose: Pose,
    centre: Vec3,
    radius: f32,
}

/// Renders `hand` at joint values `q` (one per URDF joint).
pub fn render(hand: &HandModel, q: &[f32], view: &View) -> GrayImage {
    let tree = &hand.tree;
    let poses = tree.forward_kinematics(q, hand.base_t_palm().inverse());
    let mut prims = Vec::new();
    for (i, l) in tree.links.iter().enumerate() {
        for s in &l.collisions {
            let (shape, fix) = crate::model::urdf::shape_of(&s.geometry);
            let pose = poses[i] * s.origin * fix;
            let (lo, hi) = crate::model::object::shape_bounds(s);
            let radius = (hi - lo).length() / 2.0;
            let centre = poses[i].transform_point((lo + hi) / 2.0);
            prims.push(Prim {
                shape,
                pose,
                centre,
                radius,
            });
        }
    }
    // Centre of the hand's primitives, so the hand fills the image from any view.
    let c = prims
        .iter()
        .map(|p| p.centre)
        .fold(Vec3::ZERO, |a, b| a + b)
        / prims.len().max(1) as f32;
    let hand_t_camera = view.camera_t_hand.inverse();
    let dir = hand_t_camera * Vec3::Z;
    let (ux, uy) = (hand_t_camera * Vec3::X, hand_t_camera * Vec3::Y);
    let n = view.size;
    let half = view.half_extent_m / view.scale;
    let depth0 = 0.5f32;
    let mut img = GrayImage::new(n, n);
    for py in 0..n {
        for px in 0..n {
            let u = ((px as f32 + 0.5) / n as f32 * 2.0 - 1.0) * half;
            let v = ((py as f32 + 0.5) / n as f32 * 2.0 - 1.0) * half;
            let origin = c + ux * u + uy * v - dir * depth0;
            let ray = Ray::new(origin, dir);
            let mut best = f32::INFINITY;
            for p in &prims {
                // Bounding-sphere cull before the exact cast.
                let oc = p.centre - origin;
                let along = oc.dot(dir);
                if (oc - dir * along).length_squared() > p.radius * p.radius {
                    continue;
                }
                if let Some(t) = p.shape.cast_ray(&p.pose, &ray, best, true) {
                    best = best.min(t);
                }
            }
            if best.is_finite() {
                // Nearer = brighter; 0.3 .. 1.0 over ±0.15 m around the hand centre.
                let d = (best - depth0) / 0.15;
                img.data[py * n + px] = (0.65 - 0.35 * d).clamp(0.3, 1.0);
            }
        }
    }
    img
}
