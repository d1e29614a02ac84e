//! A hand is a folder `hands/<name>/`: `<name>.urdf` (standard URDF), `hand.json` (real fingers,
//! tactile pads, palm frame, actuator gains, clutches), `preshapes.json` and `mapping.json`.
//! Adding a hand needs no Rust change. Formats are documented in `hands/README.md`.

use super::urdf::{self, JointId, JointKind, KinematicTree, LinkId};
use crate::error::{read_json, Error, Result};
use crate::grasp::GraspType;
use crate::math::{Pose, Vec3};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Index of a real finger in [`HandModel::fingers`] (the palm is a real finger too).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
pub struct FingerId(pub usize);

/// A real finger: a named group of links whose contacts count as that finger's (SPEC §4).
#[derive(Clone, Debug)]
pub struct RealFinger {
    /// e.g. "palm", "f1", "thumb".
    pub name: String,
    /// Links belonging to it.
    pub links: Vec<LinkId>,
}

/// A tactile pad: a collider (the link's collision shapes) with cells laid out in the pad
/// link's x–y plane; +z is the pad's outward normal.
#[derive(Clone, Debug)]
pub struct Pad {
    /// e.g. "palm", "f1_tip".
    pub name: String,
    /// The pad link (a fixed child of the finger link, holding a thin box collider).
    pub link: LinkId,
    /// Cell centres (x, y) in the pad frame, m; the index is the cell id.
    pub cells: Vec<[f32; 2]>,
    /// Half-size of a cell (x, y), m.
    pub cell_half: [f32; 2],
}

impl Pad {
    /// Cell containing a point given in the pad frame, or the nearest cell centre when the
    /// point lies between cells or just outside the grid (edge contacts still register).
    pub fn cell_at(&self, p: Vec3) -> Option<usize> {
        let mut best = None;
        let mut best_d = f32::INFINITY;
        for (i, c) in self.cells.iter().enumerate() {
            let d = (p.x - c[0]).powi(2) + (p.y - c[1]).powi(2);
            if d < best_d {
                best_d = d;
                best = Some(i);
            }
        }
        best
    }
}

/// Motor gains for actuated joints (force-based motors: N·m/rad, N·m·s/rad).
#[derive(Clone, Copy, Debug, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Gains {
    /// Position stiffness while holding a preshape value, N·m/rad (default: 20).
    #[serde(default = "d_hold_k")]
    pub hold_stiffness: f32,
    /// Damping while holding, N·m·s/rad (default: 0.5).
    #[serde(default = "d_hold_c")]
    pub hold_damping: f32,
    /// Velocity-tracking gain while closing, N·m·s/rad (default: 2).
    #[serde(default = "d_close_c")]
    pub close_damping: f32,
    /// Reflected actuator inertia on the joint's DOF, kg·m² (revolute) or kg (prismatic)
    /// (default: 0; MuJoCo's `armature`): a geared or spindle drive makes a light link heavy
    /// along its own axis, which is what makes it stiff against an object.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub armature: f32,
    /// Viscous damping of the joint, N·m·s/rad (N·s/m for a slider) (default: the simulation's
    /// `joint_damping`, 0.1). Given in the hand-level `gains`, it also damps the rotations of
    /// the hand's free root. A geared drive is damped far more than a human joint; Rapier makes
    /// the damping implicit (docs/rapier-notes.md §5.14, docs/convergence.md "Joint damping").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping: Option<f32>,
}
fn is_zero(x: &f32) -> bool {
    *x == 0.0
}
fn d_hold_k() -> f32 {
    20.0
}
fn d_hold_c() -> f32 {
    0.5
}
fn d_close_c() -> f32 {
    2.0
}
impl Default for Gains {
    fn default() -> Self {
        Gains {
            hold_stiffness: d_hold_k(),
            hold_damping: d_hold_c(),
            close_damping: d_close_c(),
            armature: 0.0,
            damping: None,
        }
    }
}

/// A clutch between a leader and its mimic follower (Barrett TorqueSwitch): while engaged the
/// follower follows the mimic ratio; once the leader stalls (blocked at its stall torque) the
/// coupling is released, the leader holds (worm drive: not back-drivable) and the follower is
/// driven on alone to its upper limit with `follower_torque`.
#[derive(Clone, Copy, Debug)]
pub struct Clutch {
    /// The actuated (leader) joint, e.g. the Barrett proximal.
    pub leader: JointId,
    /// The mimic follower, e.g. the distal.
    pub follower: JointId,
    /// Torque driving the follower after breakaway, N·m.
    pub follower_torque: f32,
    /// Speed of the follower after breakaway, rad/s.
    pub follower_velocity: f32,
}

/// One joint of a closing synergy.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct CloseCommand {
    /// An actuated joint.
    pub joint: JointId,
    /// Where it closes to (within limits), rad or m.
    pub target: f32,
    /// Closing speed, rad/s.
    pub velocity: f32,
    /// Stall torque (motor force limit), N·m.
    pub stall_torque: f32,
}

/// A preshape: open configuration plus closing synergy.
#[derive(Clone, Debug)]
pub struct Preshape {
    /// Name, e.g. "wrap".
    pub name: String,
    /// What it is for.
    pub description: String,
    /// Value of every actuated joint in the open configuration (missing ones: 0 clamped into
    /// the limits).
    pub open: Vec<(JointId, f32)>,
    /// Joints that close; all other actuated joints hold their open value.
    pub close: Vec<CloseCommand>,
}

/// One row of the mapping table (SPEC §1): human grasp → robot preshape and strategy.
#[derive(Clone, Debug, serde::Serialize)]
pub struct MappingEntry {
    /// Preshape name (a key of [`HandModel::preshapes`]).
    pub preshape: String,
    /// Volar strategy (tactile loop until palm contact) or open-loop non-volar.
    pub volar: bool,
    /// δ: palm-to-fingertip standoff for non-volar grasps, m.
    pub standoff_m: f32,
    /// Grasp centre in the palm frame: (x, y) from `grasp_centre_xy_m` and z = δ. A non-volar
    /// robot grasp puts its grasp centre where the human's was (see README, "Mapped execution").
    pub grasp_centre_m: [f32; 3],
}

/// An immutable, validated hand model (`Send + Sync`, shared across trials).
#[derive(Clone, Debug)]
pub struct HandModel {
    /// Folder name, e.g. "barrett".
    pub name: String,
    /// Free-text description (from hand.json).
    pub description: String,
    /// The hand folder.
    pub dir: PathBuf,
    /// Compiled URDF.
    pub tree: KinematicTree,
    /// The SPEC §2 palm frame link.
    pub palm: LinkId,
    /// Real fingers, palm included.
    pub fingers: Vec<RealFinger>,
    /// Real finger of each link (index = LinkId).
    pub link_finger: Vec<Option<FingerId>>,
    /// Tactile pads.
    pub pads: Vec<Pad>,
    /// Index into `pads` of the palm pad (used by the volar loop).
    pub palm_pad: usize,
    /// Minimum normal force for a tactile cell to report contact, N.
    pub tactile_threshold_n: f32,
    /// Rise of a finger joint's motor torque over its tare that the controller reads as a touch
    /// during an approach, N·m (links without a pad are felt this way).
    pub joint_torque_threshold_nm: f32,
    /// Motor gains per actuated joint (index = JointId; unused for others).
    pub gains: Vec<Gains>,
    /// The hand-level `gains.damping` (also the free root's rotational damping); `None`: the
    /// simulation's `joint_damping`.
    pub damping: Option<f32>,
    /// Clutches (empty for hands without one).
    pub clutches: Vec<Clutch>,
    /// Preshapes by name.
    pub preshapes: BTreeMap<String, Preshape>,
    /// Mapping table.
    pub mapping: BTreeMap<GraspType, MappingEntry>,
}

// ---- raw file formats (serde, unknown fields rejected) ----

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawHand {
    version: u32,
    #[serde(default)]
    description: String,
    urdf: String,
    palm_link: String,
    fingers: BTreeMap<String, Vec<String>>,
    /// Finger order for reports (defaults to sorted names with "palm" first).
    #[serde(default)]
    finger_order: Vec<String>,
    pads: Vec<RawPad>,
    palm_pad: String,
    #[serde(default = "d_thresh")]
    tactile_threshold_n: f32,
    #[serde(default = "d_torque_thresh")]
    joint_torque_threshold_nm: f32,
    #[serde(default)]
    gains: Gains,
    #[serde(default)]
    joint_gains: BTreeMap<String, Gains>,
    #[serde(default)]
    clutches: Vec<RawClutch>,
    /// `hull` (default) or `decomposition`: how collision meshes become shapes.
    #[serde(default)]
    mesh_collision: MeshCollision,
}

/// How a hand's collision meshes become shapes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
enum MeshCollision {
    /// Each mesh's convex hull (fast; fills concavities).
    #[default]
    Hull,
    /// A V-HACD convex decomposition (keeps concavities; costs more per step).
    Decomposition,
}
fn d_thresh() -> f32 {
    0.2
}
fn d_torque_thresh() -> f32 {
    0.1
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPad {
    name: String,
    link: String,
    cell_size: [f32; 2],
    rows: Vec<RawRow>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRow {
    y: f32,
    x: Vec<f32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawClutch {
    leader: String,
    follower: String,
    follower_torque_nm: f32,
    follower_velocity_rad_s: f32,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPreshapes {
    version: u32,
    preshapes: BTreeMap<String, RawPreshape>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPreshape {
    #[serde(default)]
    description: String,
    open: BTreeMap<String, f32>,
    close: Vec<RawClose>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawClose {
    joint: String,
    target: f32,
    #[serde(default)]
    velocity: Option<f32>,
    #[serde(default)]
    stall_torque_nm: Option<f32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMapping {
    version: u32,
    grasps: BTreeMap<String, RawMap>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMap {
    preshape: String,
    volar: bool,
    #[serde(default)]
    standoff_m: f32,
    #[serde(default)]
    grasp_centre_xy_m: [f32; 2],
}

fn check_version(path: &Path, v: u32) -> Result<()> {
    if v != 1 {
        return Err(Error::invalid(
            path,
            "version",
            format!("unsupported version {v} (this graspmap reads version 1)"),
        ));
    }
    Ok(())
}

impl HandModel {
    /// Loads `dir/hand.json` and everything it names.
    pub fn load(dir: &Path) -> Result<HandModel> {
        let hand_json = dir.join("hand.json");
        if !dir.is_dir() {
            return Err(Error::Io {
                path: dir.to_path_buf(),
                err: std::io::Error::new(std::io::ErrorKind::NotFound, "hand folder not found"),
            });
        }
        let raw: RawHand = read_json(&hand_json)?;
        check_version(&hand_json, raw.version)?;
        let tree = urdf::load_with(
            &dir.join(&raw.urdf),
            &urdf::UrdfOptions {
                mesh_decomposition: raw.mesh_collision == MeshCollision::Decomposition,
            },
        )?;
        let name = dir
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let link = |n: &str, el: &str| {
            tree.link(n).ok_or_else(|| {
                Error::invalid(
                    &hand_json,
                    el,
                    format!("no link '{n}' in {}", tree.path.display()),
                )
            })
        };
        let joint = |n: &str, el: &str, p: &Path| {
            tree.joint(n).ok_or_else(|| {
                Error::invalid(p, el, format!("no joint '{n}' in {}", tree.path.display()))
            })
        };
        let palm = link(&raw.palm_link, "palm_link")?;
        // Real fingers.
        let mut names: Vec<String> = raw.fingers.keys().cloned().collect();
        if !raw.finger_order.is_empty() {
            let mut a = raw.finger_order.clone();
            a.sort();
            if a != names {
                return Err(Error::invalid(
                    &hand_json,
                    "finger_order",
                    "must list exactly the keys of 'fingers'",
                ));
            }
            names = raw.finger_order.clone();
        }
        let mut fingers = Vec::new();
        let mut link_finger = vec![None; tree.links.len()];
        for n in &names {
            let el = format!("finger '{n}'");
            let mut ls = Vec::new();
            for l in &raw.fingers[n] {
                let id = link(l, &el)?;
                if let Some(FingerId(o)) = link_finger[id.0] {
                    return Err(Error::invalid(
                        &hand_json,
                        el,
                        format!("link '{l}' already belongs to finger '{}'", names[o]),
                    ));
                }
                link_finger[id.0] = Some(FingerId(fingers.len()));
                ls.push(id);
            }
            fingers.push(RealFinger {
                name: n.clone(),
                links: ls,
            });
        }
        // Pads.
        let mut pads = Vec::new();
        for p in &raw.pads {
            let el = format!("pad '{}'", p.name);
            let l = link(&p.link, &el)?;
            if tree.link_ref(l).collisions.is_empty() {
                return Err(Error::invalid(
                    &hand_json,
                    el,
                    format!("pad link '{}' has no collision shape", p.link),
                ));
            }
            if link_finger[l.0].is_none() {
                return Err(Error::invalid(
                    &hand_json,
                    el,
                    format!("pad link '{}' belongs to no finger", p.link),
                ));
            }
            let cells: Vec<[f32; 2]> = p
                .rows
                .iter()
                .flat_map(|r| r.x.iter().map(move |&x| [x, r.y]))
                .collect();
            if cells.is_empty()
                || cells.iter().flatten().any(|v| !v.is_finite())
                || !(p.cell_size[0] > 0.0 && p.cell_size[1] > 0.0)
            {
                return Err(Error::invalid(
                    &hand_json,
                    el,
                    "needs at least one cell, finite coordinates and a positive cell_size",
                ));
            }
            pads.push(Pad {
                name: p.name.clone(),
                link: l,
                cells,
                cell_half: [p.cell_size[0] / 2.0, p.cell_size[1] / 2.0],
            });
        }
        let palm_pad = pads
            .iter()
            .position(|p| p.name == raw.palm_pad)
            .ok_or_else(|| {
                Error::invalid(
                    &hand_json,
                    "palm_pad",
                    format!("no pad named '{}'", raw.palm_pad),
                )
            })?;
        if !(raw.tactile_threshold_n.is_finite() && raw.tactile_threshold_n >= 0.0) {
            return Err(Error::invalid(
                &hand_json,
                "tactile_threshold_n",
                "must be a finite number >= 0",
            ));
        }
        if !(raw.joint_torque_threshold_nm.is_finite() && raw.joint_torque_threshold_nm > 0.0) {
            return Err(Error::invalid(
                &hand_json,
                "joint_torque_threshold_nm",
                "must be a finite number > 0",
            ));
        }
        // Gains: damping and armature in [0, 1000].
        let in_range = |v: f32, field: String| {
            if v.is_finite() && (0.0..=1e3).contains(&v) {
                Ok(())
            } else {
                Err(Error::invalid(
                    &hand_json,
                    field,
                    "must be a finite number in [0, 1000]",
                ))
            }
        };
        if let Some(d) = raw.gains.damping {
            in_range(d, "gains.damping".into())?;
        }
        let mut gains = vec![raw.gains; tree.joints.len()];
        for (n, g) in &raw.joint_gains {
            let j = joint(n, &format!("joint_gains '{n}'"), &hand_json)?;
            gains[j.0] = *g;
        }
        for (j, g) in gains.iter().enumerate() {
            let name = &tree.joints[j].name;
            if let Some(d) = g.damping {
                in_range(d, format!("joint_gains '{name}'.damping"))?;
            }
            in_range(g.armature, format!("joint_gains '{name}'.armature"))?;
        }
        // Clutches.
        let mut clutches = Vec::new();
        for c in &raw.clutches {
            let el = format!("clutch '{}'->'{}'", c.leader, c.follower);
            let leader = joint(&c.leader, &el, &hand_json)?;
            let follower = joint(&c.follower, &el, &hand_json)?;
            match tree.joint_ref(follower).mimic {
                Some(m) if m.leader == leader => {}
                _ => {
                    return Err(Error::invalid(
                        &hand_json,
                        el,
                        "the follower must be a <mimic> of the leader in the URDF",
                    ))
                }
            }
            if !(c.follower_torque_nm > 0.0 && c.follower_velocity_rad_s > 0.0) {
                return Err(Error::invalid(
                    &hand_json,
                    el,
                    "follower torque and velocity must be > 0",
                ));
            }
            clutches.push(Clutch {
                leader,
                follower,
                follower_torque: c.follower_torque_nm,
                follower_velocity: c.follower_velocity_rad_s,
            });
        }
        // Preshapes.
        let pre_path = dir.join("preshapes.json");
        let rp: RawPreshapes = read_json(&pre_path)?;
        check_version(&pre_path, rp.version)?;
        let mut preshapes = BTreeMap::new();
        for (pn, p) in &rp.preshapes {
            let el = |s: &str| format!("preshape '{pn}' {s}");
            let mut open = Vec::new();
            for (jn, &v) in &p.open {
                let j = joint(jn, &el(&format!("open '{jn}'")), &pre_path)?;
                check_actuated_value(&tree, j, v, &pre_path, &el(&format!("open '{jn}'")))?;
                check_followers(&tree, j, v, &pre_path, &el(&format!("open '{jn}'")))?;
                open.push((j, v));
            }
            for j in tree.actuated() {
                if !open.iter().any(|(k, _)| *k == j) {
                    let l = tree.joint_ref(j).limit.expect("movable joints have limits");
                    open.push((j, 0.0f32.clamp(l.lower, l.upper)));
                }
            }
            open.sort_by_key(|(j, _)| *j);
            let mut close = Vec::new();
            for c in &p.close {
                let e = el(&format!("close '{}'", c.joint));
                let j = joint(&c.joint, &e, &pre_path)?;
                check_actuated_value(&tree, j, c.target, &pre_path, &e)?;
                let lim = tree
                    .joint_ref(j)
                    .limit
                    .expect("actuated joints have limits");
                let velocity = c.velocity.unwrap_or(lim.velocity);
                let stall_torque = c.stall_torque_nm.unwrap_or(lim.effort);
                if !(velocity.is_finite()
                    && velocity > 0.0
                    && stall_torque.is_finite()
                    && stall_torque > 0.0)
                {
                    return Err(Error::invalid(&pre_path, e, "velocity and stall torque must be > 0 (set them here or as the URDF limit's velocity/effort)"));
                }
                check_followers(&tree, j, c.target, &pre_path, &e)?;
                close.push(CloseCommand {
                    joint: j,
                    target: c.target,
                    velocity,
                    stall_torque,
                });
            }
            if close.is_empty() {
                return Err(Error::invalid(
                    &pre_path,
                    el("close"),
                    "closing synergy is empty",
                ));
            }
            preshapes.insert(
                pn.clone(),
                Preshape {
                    name: pn.clone(),
                    description: p.description.clone(),
                    open,
                    close,
                },
            );
        }
        // Mapping.
        let map_path = dir.join("mapping.json");
        let rm: RawMapping = read_json(&map_path)?;
        check_version(&map_path, rm.version)?;
        let mut mapping = BTreeMap::new();
        for (g, m) in &rm.grasps {
            let el = format!("grasp '{g}'");
            let gt = GraspType::parse(g).ok_or_else(|| {
                Error::invalid(&map_path, &el, "unknown grasp (known: 1, 2, 4, 9, 10, 12)")
            })?;
            if !preshapes.contains_key(&m.preshape) {
                return Err(Error::invalid(
                    &map_path,
                    el,
                    format!("unknown preshape '{}' (see preshapes.json)", m.preshape),
                ));
            }
            if !(m.standoff_m.is_finite()
                && m.standoff_m >= 0.0
                && m.grasp_centre_xy_m.iter().all(|v| v.is_finite()))
            {
                return Err(Error::invalid(
                    &map_path,
                    el,
                    "standoff_m must be finite and >= 0, grasp_centre_xy_m finite",
                ));
            }
            mapping.insert(
                gt,
                MappingEntry {
                    preshape: m.preshape.clone(),
                    volar: m.volar,
                    standoff_m: m.standoff_m,
                    grasp_centre_m: [m.grasp_centre_xy_m[0], m.grasp_centre_xy_m[1], m.standoff_m],
                },
            );
        }
        Ok(HandModel {
            name,
            description: raw.description,
            dir: dir.to_path_buf(),
            tree,
            palm,
            fingers,
            link_finger,
            pads,
            palm_pad,
            tactile_threshold_n: raw.tactile_threshold_n,
            joint_torque_threshold_nm: raw.joint_torque_threshold_nm,
            damping: raw.gains.damping,
            gains,
            clutches,
            preshapes,
            mapping,
        })
    }

    /// Looks up a preshape, with a helpful error listing the known ones.
    pub fn preshape(&self, name: &str) -> Result<&Preshape> {
        self.preshapes.get(name).ok_or_else(|| {
            Error::Usage(format!(
                "hand '{}' has no preshape '{name}' (known: {})",
                self.name,
                self.preshapes
                    .keys()
                    .cloned()
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        })
    }

    /// The mapping-table row of a grasp, with an error naming the hand.
    pub fn mapping_for(&self, grasp: GraspType) -> Result<&MappingEntry> {
        self.mapping.get(&grasp).ok_or_else(|| {
            Error::Usage(format!(
                "hand '{}' has no mapping for grasp {grasp}",
                self.name
            ))
        })
    }

    /// Real finger of a link.
    pub fn finger_of(&self, l: LinkId) -> Option<FingerId> {
        self.link_finger[l.0]
    }

    /// How far the open preshape reaches beyond the palm along the palm normal, m (forward
    /// kinematics of the collision shapes): an approach starts this much further back so
    /// nothing touches before it begins.
    pub fn reach_along_normal(&self, pre: &Preshape) -> f32 {
        let q = self.tree.expand(&pre.open);
        let poses = self.tree.forward_kinematics(&q, Pose::IDENTITY);
        let palm_t_base = self.base_t_palm().inverse();
        let mut reach: f32 = 0.0;
        for (i, l) in self.tree.links.iter().enumerate() {
            let palm_t_link = palm_t_base * poses[i];
            let d = palm_t_link.rotation.inverse() * crate::math::Vec3::Z;
            for s in &l.collisions {
                let p = palm_t_link.transform_point(super::report::support(s, d));
                reach = reach.max(p.z);
            }
        }
        reach
    }

    /// Pose of the palm frame in the root (base) link frame at q = 0 (the palm is on the root
    /// body through fixed joints in every shipped hand; checked by `validate`).
    pub fn base_t_palm(&self) -> Pose {
        let q = vec![0.0; self.tree.joints.len()];
        self.tree.forward_kinematics(&q, Pose::IDENTITY)[self.palm.0]
    }

    /// Whether the palm frame moves with a joint (it must not: the palm is rigid with the base).
    pub fn palm_is_rigid(&self) -> bool {
        let mut l = self.palm;
        while let Some(j) = self.tree.parent_joint[l.0] {
            let jr = self.tree.joint_ref(j);
            if jr.kind != JointKind::Fixed {
                return false;
            }
            l = jr.parent;
        }
        true
    }
}

/// A leader value must keep every mimic follower inside its limits, or the joint can never
/// get there (e.g. SVH middle DIP = 1.0454 × distal, DIP limit 1.334 → distal ≤ 1.276).
fn check_followers(
    tree: &KinematicTree,
    leader: JointId,
    v: f32,
    path: &Path,
    el: &str,
) -> Result<()> {
    for f in &tree.joints {
        if let (Some(m), Some(l)) = (f.mimic, f.limit) {
            let q = m.multiplier * v + m.offset;
            if m.leader == leader && (q < l.lower - 1e-3 || q > l.upper + 1e-3) {
                return Err(Error::invalid(
                    path,
                    el,
                    format!(
                        "value {v} drives mimic joint '{}' to {q:.4}, outside its limits [{}, {}]",
                        f.name, l.lower, l.upper
                    ),
                ));
            }
        }
    }
    Ok(())
}

fn check_actuated_value(
    tree: &KinematicTree,
    j: JointId,
    v: f32,
    path: &Path,
    el: &str,
) -> Result<()> {
    let jr = tree.joint_ref(j);
    if !jr.is_actuated() {
        return Err(Error::invalid(
            path,
            el,
            format!(
                "joint '{}' is not actuated (fixed or a mimic follower)",
                jr.name
            ),
        ));
    }
    let l = jr.limit.expect("movable joints have limits");
    if !v.is_finite() || v < l.lower - 1e-6 || v > l.upper + 1e-6 {
        return Err(Error::invalid(
            path,
            el,
            format!(
                "value {v} outside the joint limits [{}, {}]",
                l.lower, l.upper
            ),
        ));
    }
    Ok(())
}

/// Resolves a hand given by name (`barrett`) under `hands_dir` or by a folder path.
pub fn resolve_hand_dir(hands_dir: &Path, name_or_path: &str) -> Result<PathBuf> {
    let p = Path::new(name_or_path);
    if p.join("hand.json").is_file() {
        return Ok(p.to_path_buf());
    }
    let d = hands_dir.join(name_or_path);
    if d.join("hand.json").is_file() {
        return Ok(d);
    }
    let known: Vec<String> = std::fs::read_dir(hands_dir)
        .map(|rd| {
            let mut v: Vec<String> = rd
                .filter_map(|e| e.ok())
                .filter(|e| e.path().join("hand.json").is_file())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect();
            v.sort();
            v
        })
        .unwrap_or_default();
    if !hands_dir.is_dir() {
        return Err(Error::Usage(format!(
            "unknown hand '{name_or_path}': the hands folder {} does not exist (give --hands-dir, or set GRASPMAP_HOME to a graspmap checkout)",
            hands_dir.display()
        )));
    }
    Err(Error::Usage(format!(
        "unknown hand '{name_or_path}' (known in {}: {})",
        hands_dir.display(),
        known.join(", ")
    )))
}
