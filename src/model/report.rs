//! What `graspmap validate` prints: a model's structure and its key dimensions measured by
//! forward kinematics (not copied from the data), so a user can check a URDF against a datasheet.

use super::urdf::{Geometry, JointKind, KinematicTree, Shape};
use super::HandModel;
use crate::math::{arr, Pose, Vec3};
use serde::Serialize;
use std::fmt;

/// One joint in the report.
#[derive(Clone, Debug, Serialize)]
pub struct JointRow {
    /// Name.
    pub name: String,
    /// Type.
    pub kind: JointKind,
    /// Parent → child link names.
    pub parent: String,
    /// Child link name.
    pub child: String,
    /// [lower, upper], rad or m.
    pub limits: Option<[f32; 2]>,
    /// Effort limit (stall torque), N·m.
    pub effort: Option<f32>,
    /// "leader × multiplier + offset" for mimic joints.
    pub mimic: Option<String>,
    /// Actuated (own motor).
    pub actuated: bool,
}

/// Dimensions of one real finger measured by FK at q = 0.
#[derive(Clone, Debug, Serialize)]
pub struct FingerDims {
    /// Finger name.
    pub finger: String,
    /// Movable joints along the finger, base first.
    pub joints: Vec<String>,
    /// Distance from the palm-frame z axis (palm centre line) to the first joint, m.
    pub base_offset_m: f32,
    /// Distances between consecutive joint axes' origins, m.
    pub segments_m: Vec<f32>,
    /// From the last joint to the farthest point of its link's shapes along that link's z, m.
    pub tip_reach_m: f32,
}

/// A hand's validation report.
#[derive(Clone, Debug, Serialize)]
pub struct HandReport {
    /// Hand folder name.
    pub hand: String,
    /// URDF file.
    pub urdf: String,
    /// Number of links.
    pub links: usize,
    /// Joint table.
    pub joints: Vec<JointRow>,
    /// Actuated DOF.
    pub actuated_dof: usize,
    /// Coupled (mimic) joints.
    pub coupled: usize,
    /// Total mass, kg.
    pub total_mass_kg: f32,
    /// Palm frame in the base frame: [x, y, z] m and roll/pitch/yaw rad.
    pub palm_in_base: ([f32; 3], [f32; 3]),
    /// Whether the palm frame is rigid with the base (required).
    pub palm_rigid: bool,
    /// Per-finger dimensions.
    pub fingers: Vec<FingerDims>,
    /// Tactile pads: name, link, cell count.
    pub pads: Vec<(String, String, usize)>,
    /// Preshape names with how far each open preshape reaches beyond the palm along the palm
    /// normal (m): the basis for a non-volar standoff δ.
    pub preshapes: Vec<(String, f32)>,
    /// Mapping rows: grasp id → (preshape, volar, standoff m).
    pub mapping: Vec<(u8, String, bool, f32)>,
}

/// Support point of a shape (in its link frame) in direction `d` (unit, link frame).
pub fn support(s: &Shape, d: Vec3) -> Vec3 {
    let c = s.origin.translation;
    let r = s.origin.rotation;
    match s.geometry {
        Geometry::Box { size } => {
            let dl = r.inverse() * d;
            let h = size / 2.0;
            c + r * Vec3::new(
                h.x * dl.x.signum(),
                h.y * dl.y.signum(),
                h.z * dl.z.signum(),
            )
        }
        Geometry::Sphere { radius } => c + d * radius,
        Geometry::Mesh { ref mesh } => {
            let dl = r.inverse() * d;
            let p = mesh
                .points
                .iter()
                .copied()
                .max_by(|a, b| a.dot(dl).total_cmp(&b.dot(dl)))
                .unwrap_or(Vec3::ZERO);
            c + r * p
        }
        Geometry::Cylinder { radius, length } => {
            let a = r * Vec3::Z;
            let side = d - a * d.dot(a);
            let radial = if side.length() > 1e-9 {
                side.normalize() * radius
            } else {
                Vec3::ZERO
            };
            c + a * (length / 2.0) * d.dot(a).signum() + radial
        }
    }
}

/// Measures one finger's chain.
pub fn finger_dims(hand: &HandModel, finger: usize) -> FingerDims {
    let tree: &KinematicTree = &hand.tree;
    let q = vec![0.0; tree.joints.len()];
    let poses = tree.forward_kinematics(&q, Pose::IDENTITY);
    let palm = poses[hand.palm.0];
    let f = &hand.fingers[finger];
    let mut js: Vec<usize> = (0..tree.joints.len())
        .filter(|&j| {
            tree.joints[j].kind != JointKind::Fixed && f.links.contains(&tree.joints[j].child)
        })
        .collect();
    js.sort();
    let origin = |j: usize| poses[tree.joints[j].child.0].translation;
    let mut segments = Vec::new();
    for w in js.windows(2) {
        segments.push((origin(w[1]) - origin(w[0])).length());
    }
    let base_offset = js.first().map(|&j| {
        let p = palm.inverse_transform_point(origin(j));
        (p.x * p.x + p.y * p.y).sqrt()
    });
    let tip = js.last().map(|&j| {
        let l = tree.joints[j].child;
        tree.link_ref(l)
            .collisions
            .iter()
            .map(|s| support(s, Vec3::Z).dot(Vec3::Z))
            .fold(0.0f32, f32::max)
    });
    FingerDims {
        finger: f.name.clone(),
        joints: js.iter().map(|&j| tree.joints[j].name.clone()).collect(),
        base_offset_m: base_offset.unwrap_or(0.0),
        segments_m: segments,
        tip_reach_m: tip.unwrap_or(0.0),
    }
}

impl HandReport {
    /// Builds the report for a loaded hand.
    pub fn new(hand: &HandModel) -> HandReport {
        let t = &hand.tree;
        let joints = t
            .joints
            .iter()
            .map(|j| JointRow {
                name: j.name.clone(),
                kind: j.kind,
                parent: t.link_ref(j.parent).name.clone(),
                child: t.link_ref(j.child).name.clone(),
                limits: j.limit.map(|l| [l.lower, l.upper]),
                effort: j.limit.map(|l| l.effort),
                mimic: j.mimic.map(|m| {
                    format!(
                        "{} x {} + {}",
                        t.joint_ref(m.leader).name,
                        m.multiplier,
                        m.offset
                    )
                }),
                actuated: j.is_actuated(),
            })
            .collect();
        let bp = hand.base_t_palm();
        HandReport {
            hand: hand.name.clone(),
            urdf: t.path.display().to_string(),
            links: t.links.len(),
            joints,
            actuated_dof: t.actuated().count(),
            coupled: t.coupled().count(),
            total_mass_kg: t.total_mass(),
            palm_in_base: (arr(bp.translation), crate::math::rpy_of(bp.rotation)),
            palm_rigid: hand.palm_is_rigid(),
            fingers: (0..hand.fingers.len())
                .filter(|&i| hand.fingers[i].name != "palm")
                .map(|i| finger_dims(hand, i))
                .collect(),
            pads: hand
                .pads
                .iter()
                .map(|p| {
                    (
                        p.name.clone(),
                        t.link_ref(p.link).name.clone(),
                        p.cells.len(),
                    )
                })
                .collect(),
            preshapes: hand
                .preshapes
                .values()
                .map(|p| (p.name.clone(), hand.reach_along_normal(p)))
                .collect(),
            mapping: hand
                .mapping
                .iter()
                .map(|(g, m)| (g.id(), m.preshape.clone(), m.volar, m.standoff_m))
                .collect(),
        }
    }
}

impl fmt::Display for HandReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "hand '{}' ({})", self.hand, self.urdf)?;
        writeln!(
            f,
            "  links {}, joints {}, actuated DOF {}, coupled (mimic) {}",
            self.links,
            self.joints.len(),
            self.actuated_dof,
            self.coupled
        )?;
        writeln!(f, "  total mass {:.3} kg", self.total_mass_kg)?;
        let (p, r) = self.palm_in_base;
        writeln!(
            f,
            "  palm frame in base: xyz [{:.1}, {:.1}, {:.1}] mm, rpy [{:.1}, {:.1}, {:.1}] deg{}",
            p[0] * 1e3,
            p[1] * 1e3,
            p[2] * 1e3,
            r[0].to_degrees(),
            r[1].to_degrees(),
            r[2].to_degrees(),
            if self.palm_rigid {
                ""
            } else {
                "  (NOT rigid with the base!)"
            }
        )?;
        writeln!(f, "  joints:")?;
        for j in &self.joints {
            if j.kind == JointKind::Fixed {
                continue;
            }
            let slider = j.kind == JointKind::Prismatic;
            let lim = j
                .limits
                .map(|l| {
                    if slider {
                        format!("[{:.1}, {:.1}] mm", l[0] * 1e3, l[1] * 1e3)
                    } else {
                        format!("[{:.1}, {:.1}] deg", l[0].to_degrees(), l[1].to_degrees())
                    }
                })
                .unwrap_or_default();
            let role = match (&j.mimic, j.actuated) {
                (Some(m), _) => format!("coupled: {m}"),
                (None, true) => format!(
                    "actuated, stall {:.2} {}",
                    j.effort.unwrap_or(0.0),
                    if slider { "N" } else { "N·m" }
                ),
                _ => String::new(),
            };
            writeln!(
                f,
                "    {:<18} {:<10} {} -> {}  {}  {}",
                j.name,
                format!("{:?}", j.kind).to_lowercase(),
                j.parent,
                j.child,
                lim,
                role
            )?;
        }
        writeln!(f, "  finger dimensions (FK at q = 0):")?;
        for d in &self.fingers {
            let segs: Vec<String> = d
                .segments_m
                .iter()
                .map(|s| format!("{:.1}", s * 1e3))
                .collect();
            writeln!(
                f,
                "    {:<7} base offset from palm axis {:.1} mm; joint-to-joint [{}] mm; tip reach {:.1} mm",
                d.finger,
                d.base_offset_m * 1e3,
                segs.join(", "),
                d.tip_reach_m * 1e3
            )?;
        }
        for (n, l, c) in &self.pads {
            writeln!(f, "  pad '{n}' on link '{l}': {c} cells")?;
        }
        for (p, r) in &self.preshapes {
            writeln!(
                f,
                "  preshape {p}: open reach beyond the palm along its normal {:.1} mm",
                r * 1e3
            )?;
        }
        for (g, p, v, s) in &self.mapping {
            writeln!(
                f,
                "  grasp {g:>2} -> {p} ({}, standoff {:.0} mm)",
                if *v { "volar" } else { "non-volar" },
                s * 1e3
            )?;
        }
        Ok(())
    }
}
