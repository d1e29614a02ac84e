//! Closing a preshape's synergy until every closing joint stalls or reaches its target, with
//! clutches (Barrett TorqueSwitch): when a clutched leader stalls, the mimic coupling to its
//! follower is released, the leader is locked where it stands (worm drive) and the follower is
//! driven on alone until it stalls or reaches its upper limit.

use super::params::SimParams;
use super::world::SimWorld;
use crate::model::hand::Preshape;
use crate::model::urdf::JointKind;
use crate::model::{HandModel, JointId};
use rapier3d::prelude::*;
use serde::{Deserialize, Serialize};

/// Joint values of every hand joint at one instant.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct JointSample {
    /// Simulated time, s.
    pub t: f32,
    /// One value per URDF joint (fixed joints 0), rad or m.
    pub q: Vec<f32>,
}

/// How one closing joint ended.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct JointEnd {
    /// Joint name.
    pub joint: String,
    /// Final value, rad.
    pub q: f32,
    /// Stopped by resistance (stall) rather than by reaching its target.
    pub stalled: bool,
    /// Reached its target/limit.
    pub reached_target: bool,
}

/// A clutch breakaway event.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Breakaway {
    /// Leader joint (held from here on).
    pub leader: String,
    /// Follower joint (closing alone from here on).
    pub follower: String,
    /// When, s (trial time).
    pub t: f32,
    /// Leader angle at breakaway, rad.
    pub leader_q: f32,
    /// Follower angle at breakaway, rad.
    pub follower_q: f32,
}

/// What closing did.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct CloseOutcome {
    /// Duration of the close phase, s.
    pub duration_s: f32,
    /// How each closing (and released follower) joint ended.
    pub joints: Vec<JointEnd>,
    /// Clutch breakaways, in time order.
    pub breakaways: Vec<Breakaway>,
    /// Hit the timeout before every joint stopped.
    pub timed_out: bool,
}

#[derive(Clone, Copy)]
struct Drive {
    joint: JointId,
    target: f32,
    velocity: f32,
    torque: f32,
    /// Start of the current no-progress window: (time, position).
    anchor: (f32, f32),
    done: bool,
    stalled: bool,
    reached: bool,
    started: f32,
    /// +1 closing towards larger values, -1 towards smaller (fixed at the start).
    dir: f32,
}

/// Reads all joint values of the hand.
pub fn sample(hand: &HandModel, w: &SimWorld) -> JointSample {
    JointSample {
        t: w.t,
        q: (0..hand.tree.joints.len())
            .map(|j| w.joint_position(JointId(j)))
            .collect(),
    }
}

fn axis(hand: &HandModel, j: JointId) -> JointAxis {
    if hand.tree.joint_ref(j).kind == JointKind::Prismatic {
        JointAxis::LinX
    } else {
        JointAxis::AngX
    }
}

/// A stalled slider presses with its force limit: the velocity motor (whose multibody
/// constraint reaches only a few percent of its limit at stall, docs/rapier-notes.md §5.13) is
/// switched off and the force is applied along the axis, to the joint and to each joint that
/// mimics it (scaled by the multiplier: each jaw of a parallel gripper presses with the rated
/// grasping force).
fn stall_slider(hand: &HandModel, w: &mut SimWorld, j: JointId, force: f32) {
    let ax = axis(hand, j);
    w.with_joint(j, |jd| {
        jd.set_motor_velocity(ax, 0.0, 0.0);
    });
    let push = |w: &mut SimWorld, ji: usize, f: f32| {
        let jt = &hand.tree.joints[ji];
        w.slider_forces.push(crate::sim::world::SliderForce {
            child: w.hand.link_body[jt.child.0],
            parent: w.hand.link_body[jt.parent.0],
            axis: (w.hand.body_t_link[jt.child.0].rotation * jt.axis).normalize(),
            force: f,
        });
    };
    push(w, j.0, force);
    for (fi, fj) in hand.tree.joints.iter().enumerate() {
        if let Some(m) = fj.mimic {
            if m.leader == j && fj.kind == JointKind::Prismatic {
                push(w, fi, force * m.multiplier);
            }
        }
    }
}

/// Sets every actuated joint to hold the preshape's open value.
pub fn hold_open(hand: &HandModel, w: &mut SimWorld, pre: &Preshape) {
    for &(j, v) in &pre.open {
        let g = hand.gains[j.0];
        let ax = axis(hand, j);
        let eff = hand
            .tree
            .joint_ref(j)
            .limit
            .map(|l| l.effort)
            .unwrap_or(1.0);
        w.with_joint(j, |d| {
            d.set_motor(ax, v, 0.0, g.hold_stiffness, g.hold_damping);
            d.set_motor_max_force(ax, eff.max(1e-3));
        });
    }
}

/// Steps the world for `secs` of simulated time (at least until `w.t` reaches its start plus
/// `secs`), calling `on_step` after every step.
fn step_for(w: &mut SimWorld, secs: f32, on_step: &mut impl FnMut(&SimWorld)) {
    let until = w.t + secs;
    while w.t < until {
        w.step();
        on_step(w);
    }
}

/// Steps the world while closing; `on_step` sees the world after every step (for traces,
/// logs and tactile checks). Returns when all drives are done or on timeout.
pub fn close(
    hand: &HandModel,
    w: &mut SimWorld,
    pre: &Preshape,
    params: &SimParams,
    mut on_step: impl FnMut(&SimWorld),
) -> CloseOutcome {
    let t0 = w.t;
    let mut drives: Vec<Drive> = pre
        .close
        .iter()
        .map(|c| Drive {
            joint: c.joint,
            target: c.target,
            velocity: c.velocity,
            torque: c.stall_torque,
            anchor: (t0, f32::NAN),
            done: false,
            stalled: false,
            reached: false,
            started: t0,
            dir: if c.target >= w.joint_position(c.joint) {
                1.0
            } else {
                -1.0
            },
        })
        .collect();
    let mut clutch_broken = vec![false; hand.clutches.len()];
    let mut breakaways = Vec::new();
    let warmup = 0.1f32.max(2.0 * params.stall_dwell_s);
    let mut timed_out = false;
    loop {
        for d in drives.iter_mut().filter(|d| !d.done) {
            let sign = d.dir;
            let ax = axis(hand, d.joint);
            let g = hand.gains[d.joint.0];
            let (v, torque) = (sign * d.velocity, d.torque);
            w.with_joint(d.joint, |jd| {
                jd.set_motor_velocity(ax, v, g.close_damping);
                jd.set_motor_max_force(ax, torque);
            });
        }
        w.step();
        on_step(w);
        let mut newly = Vec::new();
        for (di, d) in drives.iter_mut().enumerate().filter(|(_, d)| !d.done) {
            let q = w.joint_position(d.joint);
            // Passing the target counts as reaching it (overshoot by a few mrad is normal).
            let reached = (d.target - q) * d.dir < 2e-3;
            // Stall = less progress than stall_velocity·dwell over a dwell window; robust to the
            // jitter of a finger pressed against an object or a limit.
            // A slider's stall speed is in m/s: at most a fifth of its closing speed (the
            // rad/s default would call any slow jaw stalled).
            let slider = hand.tree.joints[d.joint.0].kind == JointKind::Prismatic;
            let stall_v = if slider {
                params.stall_velocity.min(0.2 * d.velocity.abs())
            } else {
                params.stall_velocity
            };
            if d.anchor.1.is_nan()
                || (q - d.anchor.1).abs() > stall_v * params.stall_dwell_s
                || w.t - d.started < warmup
            {
                d.anchor = (w.t, q);
            }
            let stalled = w.t - d.anchor.0 >= params.stall_dwell_s;
            if reached {
                d.done = true;
                d.reached = true;
                let ax = axis(hand, d.joint);
                let g = hand.gains[d.joint.0];
                let (tq, tg) = (d.torque, d.target);
                w.with_joint(d.joint, |jd| {
                    jd.set_motor(
                        ax,
                        tg,
                        0.0,
                        g.hold_stiffness.max(tq * 10.0),
                        g.close_damping,
                    );
                    jd.set_motor_max_force(ax, tq);
                });
            } else if stalled {
                d.done = true;
                d.stalled = true;
                newly.push(di);
                if slider {
                    stall_slider(hand, w, d.joint, d.dir * d.torque);
                }
            }
        }
        // Clutches: a stalled leader breaks away; its follower continues alone.
        for di in newly {
            let leader = drives[di].joint;
            for (ci, c) in hand.clutches.iter().enumerate() {
                if c.leader != leader || clutch_broken[ci] {
                    continue;
                }
                clutch_broken[ci] = true;
                let ql = w.joint_position(leader);
                let qf = w.joint_position(c.follower);
                w.release_coupling(c.follower);
                let ax = axis(hand, leader);
                w.with_joint(leader, |jd| {
                    jd.set_limits(ax, [ql, ql]);
                    jd.set_motor_velocity(ax, 0.0, 0.0);
                });
                let lim = hand.tree.joint_ref(c.follower).limit.expect("movable");
                drives.push(Drive {
                    joint: c.follower,
                    target: lim.upper,
                    velocity: c.follower_velocity,
                    torque: c.follower_torque,
                    anchor: (w.t, f32::NAN),
                    done: false,
                    stalled: false,
                    reached: false,
                    started: w.t,
                    dir: 1.0,
                });
                breakaways.push(Breakaway {
                    leader: hand.tree.joint_ref(leader).name.clone(),
                    follower: hand.tree.joint_ref(c.follower).name.clone(),
                    t: w.t,
                    leader_q: ql,
                    follower_q: qf,
                });
            }
        }
        if drives.iter().all(|d| d.done) {
            break;
        }
        if w.t - t0 >= params.close_timeout_s {
            timed_out = true;
            break;
        }
    }
    // A slider pressing with its stall force (applied from the stall on) reaches its squeeze
    // over a dwell: the grasp ends when it has.
    if !w.slider_forces.is_empty() && !timed_out {
        step_for(w, params.stall_dwell_s, &mut on_step);
    }
    // The stalled drives keep pressing with their stall torque (their velocity motors stay
    // on): a squeeze lets the grasp come to rest before it is read.
    if params.squeeze_s > 0.0 && !timed_out {
        step_for(w, params.squeeze_s, &mut on_step);
    }
    let joints = drives
        .iter()
        .map(|d| {
            let q = w.joint_position(d.joint);
            JointEnd {
                joint: hand.tree.joint_ref(d.joint).name.clone(),
                q,
                stalled: d.stalled,
                reached_target: d.reached,
            }
        })
        .collect();
    CloseOutcome {
        duration_s: w.t - t0,
        joints,
        breakaways,
        timed_out,
    }
}
