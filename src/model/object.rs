//! Objects and fixtures: a URDF whose links are joined by fixed joints (one rigid body), plus
//! an optional sidecar `<stem>.json` with surface properties URDF has no standard tag for.

use super::urdf::{self, Geometry, KinematicTree, Shape};
use crate::error::{read_json, Error, Result};
use crate::math::{Pose, Vec3};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Surface and identity data beside the URDF (`objects/<stem>.json`).
#[derive(Clone, Debug, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectProps {
    /// Schema version (1).
    pub version: u32,
    /// Coulomb friction coefficient (default: 0.8).
    #[serde(default = "d_mu")]
    pub friction: f32,
    /// Restitution (default: 0).
    #[serde(default)]
    pub restitution: f32,
    /// Free text: what real object it stands for, and the source of its dimensions.
    #[serde(default)]
    pub description: String,
}
fn d_mu() -> f32 {
    0.8
}
impl Default for ObjectProps {
    fn default() -> Self {
        ObjectProps {
            version: 1,
            friction: d_mu(),
            restitution: 0.0,
            description: String::new(),
        }
    }
}

/// An immutable rigid object: all collision shapes in the root link frame.
#[derive(Clone, Debug)]
pub struct ObjectModel {
    /// File stem, e.g. "large_cylinder".
    pub name: String,
    /// The URDF path.
    pub path: PathBuf,
    /// The compiled URDF.
    pub tree: KinematicTree,
    /// Shapes in the object (root link) frame.
    pub shapes: Vec<Shape>,
    /// Total mass, kg (0 for fixtures without inertial).
    pub mass: f32,
    /// Centre of mass in the object frame, m.
    pub com: Vec3,
    /// Surface properties.
    pub props: ObjectProps,
}

impl ObjectModel {
    /// The largest distance from `c` (object frame) to any point of the object's shapes:
    /// the torque scale ρ of the grasp quality scores (exact for boxes, spheres, cylinders and
    /// mesh hulls).
    pub fn radius_about(&self, c: Vec3) -> f32 {
        let mut r = 0.0f32;
        for s in &self.shapes {
            let local = s.origin.inverse() * c;
            let d = match &s.geometry {
                Geometry::Box { size } => {
                    let h = *size / 2.0;
                    Vec3::new(
                        local.x.abs() + h.x,
                        local.y.abs() + h.y,
                        local.z.abs() + h.z,
                    )
                    .length()
                }
                Geometry::Sphere { radius } => local.length() + radius,
                Geometry::Cylinder { radius, length } => {
                    let radial = (local.x * local.x + local.y * local.y).sqrt();
                    let axial = local.z.abs() + length / 2.0;
                    (axial * axial + (radial + radius) * (radial + radius)).sqrt()
                }
                Geometry::Mesh { mesh } => mesh
                    .points
                    .iter()
                    .map(|p| (*p - local).length())
                    .fold(0.0, f32::max),
            };
            r = r.max(d);
        }
        r
    }

    /// Loads `path` and its sidecar, if any.
    pub fn load(path: &Path) -> Result<ObjectModel> {
        let tree = urdf::load(path)?;
        if let Some(j) = tree.joints.iter().find(|j| j.is_movable()) {
            return Err(Error::invalid(
                path,
                format!("joint '{}'", j.name),
                "objects must be rigid: only fixed joints are allowed",
            ));
        }
        let side = path.with_extension("json");
        let props: ObjectProps = if side.is_file() {
            read_json(&side)?
        } else {
            ObjectProps::default()
        };
        if props.version != 1 {
            return Err(Error::invalid(
                &side,
                "version",
                format!("unsupported version {}", props.version),
            ));
        }
        if !(props.friction.is_finite()
            && props.friction >= 0.0
            && props.restitution.is_finite()
            && (0.0..=1.0).contains(&props.restitution))
        {
            return Err(Error::invalid(
                &side,
                "friction/restitution",
                "friction must be >= 0 and restitution in [0, 1]",
            ));
        }
        let q = vec![0.0; tree.joints.len()];
        let poses = tree.forward_kinematics(&q, Pose::IDENTITY);
        let mut shapes = Vec::new();
        let mut mass = 0.0;
        let mut mc = Vec3::ZERO;
        for (i, l) in tree.links.iter().enumerate() {
            for s in &l.collisions {
                shapes.push(Shape {
                    origin: poses[i] * s.origin,
                    geometry: s.geometry.clone(),
                });
            }
            if let Some(ine) = &l.inertial {
                mass += ine.mass;
                mc += (poses[i] * ine.origin).translation * ine.mass;
            }
        }
        if shapes.is_empty() {
            return Err(Error::invalid(
                path,
                format!("robot '{}'", tree.name),
                "has no collision shapes",
            ));
        }
        let com = if mass > 0.0 { mc / mass } else { Vec3::ZERO };
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        Ok(ObjectModel {
            name,
            path: path.to_path_buf(),
            tree,
            shapes,
            mass,
            com,
            props,
        })
    }

    /// Axis-aligned bounds of the shapes in the object frame (min, max), m.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for s in &self.shapes {
            let (a, b) = shape_bounds(s);
            lo = lo.min(a);
            hi = hi.max(b);
        }
        (lo, hi)
    }
}

/// Conservative axis-aligned bounds of one shape (corners of its local box, transformed).
pub fn shape_bounds(s: &Shape) -> (Vec3, Vec3) {
    let h = match s.geometry {
        Geometry::Box { size } => size / 2.0,
        Geometry::Cylinder { radius, length } => Vec3::new(radius, radius, length / 2.0),
        Geometry::Sphere { radius } => Vec3::splat(radius),
        Geometry::Mesh { ref mesh } => {
            let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
            for p in &mesh.points {
                let w = s.origin.transform_point(*p);
                lo = lo.min(w);
                hi = hi.max(w);
            }
            return (lo, hi);
        }
    };
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    for i in 0..8 {
        let c = Vec3::new(
            if i & 1 == 0 { -h.x } else { h.x },
            if i & 2 == 0 { -h.y } else { h.y },
            if i & 4 == 0 { -h.z } else { h.z },
        );
        let p = s.origin.transform_point(c);
        lo = lo.min(p);
        hi = hi.max(p);
    }
    (lo, hi)
}
