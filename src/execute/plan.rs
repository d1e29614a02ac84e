//! The executed plan (SPEC §7) in a JSON form a robot controller could follow: preshape joint
//! values, palm-frame waypoints (approach, retreat, replan, close, lift) and the closing command.

use super::robot::{Execution, Waypoint};
use serde::{Deserialize, Serialize};

/// A closing command for one actuated joint.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct CloseCommandOut {
    /// Joint name.
    pub joint: String,
    /// Target, rad.
    pub target_rad: f32,
    /// Speed, rad/s.
    pub velocity_rad_s: f32,
    /// Stall torque, N·m.
    pub stall_torque_nm: f32,
}

/// The plan file (`plan.json`, version 1). Frames: world (z up, table top z = 0), metres,
/// quaternions [x, y, z, w]; waypoints are poses of the hand's palm frame, in time order.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ExecutedPlan {
    /// Schema version: 1.
    pub version: u32,
    /// Hand name.
    pub hand: String,
    /// Preshape name.
    pub preshape: String,
    /// Open joint values of the actuated joints, rad.
    pub preshape_joints: Vec<(String, f32)>,
    /// Palm-frame waypoints.
    pub waypoints: Vec<Waypoint>,
    /// The closing synergy.
    pub close: Vec<CloseCommandOut>,
    /// Approach direction, world unit vector.
    pub approach_vector: [f32; 3],
    /// Number of replans executed.
    pub replans: usize,
}

/// Builds the plan from an execution.
pub fn plan_of(hand: &crate::model::HandModel, e: &Execution) -> ExecutedPlan {
    let pre = hand.preshapes.get(&e.preshape);
    ExecutedPlan {
        version: 1,
        hand: hand.name.clone(),
        preshape: e.preshape.clone(),
        preshape_joints: e.preshape_joints.clone(),
        waypoints: e.waypoints.clone(),
        close: pre
            .map(|p| {
                p.close
                    .iter()
                    .map(|c| CloseCommandOut {
                        joint: hand.tree.joint_ref(c.joint).name.clone(),
                        target_rad: c.target,
                        velocity_rad_s: c.velocity,
                        stall_torque_nm: c.stall_torque,
                    })
                    .collect()
            })
            .unwrap_or_default(),
        approach_vector: e.approach_vector,
        replans: e.replans.len(),
    }
}
