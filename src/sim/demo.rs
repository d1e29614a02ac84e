//! A hand held still beside or above an object closes a preshape (the `close` command): the
//! smallest end-to-end physics check of a hand model, without approach or feedback.

use super::close::{close, hold_open, sample, CloseOutcome, JointSample};
use super::contacts::{hand_object_contacts, hand_self_contacts, HandContact};
use super::{SimParams, SimWorld};
use crate::error::Result;
use crate::math::{Pose, Quat, Vec3};
use crate::model::{HandModel, ObjectModel};
use serde::{Deserialize, Serialize};

/// Where the palm faces the object from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Placement {
    /// Palm normal horizontal (+x world), palm x axis pointing down (index finger on top).
    Side,
    /// Palm normal down, palm x axis along world x.
    Top,
}

/// Result of a close demo.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CloseResult {
    /// Hand name.
    pub hand: String,
    /// Preshape name.
    pub preshape: String,
    /// Object name.
    pub object: String,
    /// How closing ended.
    pub outcome: CloseOutcome,
    /// Hand–object contacts at the end.
    pub contacts: Vec<HandContact>,
    /// Largest number of hand link–link contact points seen in any step (must be 0).
    pub max_self_contacts: usize,
    /// The closing joints that are sliders (their positions print in mm, not degrees).
    #[serde(default)]
    pub sliders: Vec<String>,
    /// Joint trace (every 4th step) from the start of closing.
    pub trace: Vec<JointSample>,
    /// How far the object moved, m.
    pub object_displacement_m: f32,
}

/// World pose of the palm frame for a placement: `gap_m` from the object's bounding box.
pub fn palm_pose_for(
    object: &ObjectModel,
    world_t_object: Pose,
    placement: Placement,
    gap_m: f32,
) -> Pose {
    let (lo, hi) = object.bounds();
    let c = world_t_object.transform_point((lo + hi) / 2.0);
    let half = (hi - lo) / 2.0;
    let (x, z, p) = match placement {
        Placement::Side => (-Vec3::Z, Vec3::X, c - Vec3::X * (half.x + gap_m)),
        Placement::Top => (Vec3::X, -Vec3::Z, c + Vec3::Z * (half.z + gap_m)),
    };
    let rot = Quat::from_mat3(&glam::Mat3::from_cols(x, z.cross(x), z));
    Pose::from_parts(p, rot)
}

/// Runs the close demo: object resting on `fixtures` (first fixture: the table, top at z = 0),
/// hand fixed at the placement, preshape closed until stall.
pub fn run_close(
    hand: &HandModel,
    preshape: &str,
    object: &ObjectModel,
    fixtures: &[(ObjectModel, Pose)],
    placement: Placement,
    gap_m: f32,
    params: &SimParams,
) -> Result<CloseResult> {
    let pre = hand.preshape(preshape)?;
    let (lo, _) = object.bounds();
    let world_t_object = Pose::from_translation(Vec3::new(0.0, 0.0, -lo.z + 1e-4));
    let world_t_palm = palm_pose_for(object, world_t_object, placement, gap_m);
    let world_t_base = world_t_palm * hand.base_t_palm().inverse();
    let q_open = hand.tree.expand(&pre.open);
    let mut w = SimWorld::build(
        hand,
        world_t_base,
        &q_open,
        object,
        world_t_object,
        fixtures,
        params,
    )?;
    hold_open(hand, &mut w, pre);
    let mut max_self = 0;
    let settle = (params.settle_s / params.dt).round() as usize;
    for _ in 0..settle {
        w.drive_wrist(world_t_base);
        w.step();
        max_self = max_self.max(hand_self_contacts(&w));
    }
    let mut trace = vec![sample(hand, &w)];
    let mut k = 0usize;
    let outcome = close(hand, &mut w, pre, params, |w| {
        max_self = max_self.max(hand_self_contacts(w));
        k += 1;
        if k % 4 == 0 {
            trace.push(sample(hand, w));
        }
    });
    if w.has_non_finite() {
        return Err(crate::Error::Sim(format!(
            "hand '{}' closing '{preshape}' on '{}' produced a non-finite state",
            hand.name, object.name
        )));
    }
    let contacts = hand_object_contacts(hand, &w);
    let moved = (w.object_pose().translation - world_t_object.translation).length();
    Ok(CloseResult {
        hand: hand.name.clone(),
        preshape: preshape.to_string(),
        object: object.name.clone(),
        outcome,
        contacts,
        max_self_contacts: max_self,
        sliders: hand
            .tree
            .joints
            .iter()
            .filter(|j| j.kind == crate::model::urdf::JointKind::Prismatic)
            .map(|j| j.name.clone())
            .collect(),
        trace,
        object_displacement_m: moved,
    })
}

impl std::fmt::Display for CloseResult {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "{} '{}' closing on {}: {:.2} s{}",
            self.hand,
            self.preshape,
            self.object,
            self.outcome.duration_s,
            if self.outcome.timed_out {
                " (timed out)"
            } else {
                ""
            }
        )?;
        for j in &self.outcome.joints {
            let (v, unit) = if self.sliders.contains(&j.joint) {
                (j.q * 1e3, "mm ")
            } else {
                (j.q.to_degrees(), "deg")
            };
            writeln!(
                f,
                "  {:<16} {:>7.1} {unit}  {}",
                j.joint,
                v,
                if j.stalled {
                    "stalled"
                } else if j.reached_target {
                    "reached target"
                } else {
                    ""
                }
            )?;
        }
        for b in &self.outcome.breakaways {
            writeln!(
                f,
                "  breakaway {} at t = {:.2} s ({:.1} deg): {} closes on alone",
                b.leader,
                b.t,
                b.leader_q.to_degrees(),
                b.follower
            )?;
        }
        let mut fingers: Vec<&str> = self.contacts.iter().map(|c| c.finger.as_str()).collect();
        fingers.dedup();
        fingers.sort();
        fingers.dedup();
        writeln!(
            f,
            "  contacts: {} points on fingers [{}]; hand self-contacts: {}; object moved {:.1} mm",
            self.contacts.len(),
            fingers.join(", "),
            self.max_self_contacts,
            self.object_displacement_m * 1e3
        )?;
        for c in &self.contacts {
            writeln!(f, "    {c}")?;
        }
        Ok(())
    }
}
