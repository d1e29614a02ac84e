//! One trial end to end: build the world from the scene (TRUE object pose), give the robot
//! only its belief, run Algorithm 1, the hold test, and collect the result as plain data.
//! Also the human reference grasp: the human hand placed at p_h→o on the true pose, closing
//! its preshape until stall.

use super::robot::{
    execute, lift, start_pose, ControllerParams, Execution, RobotIo, RobotTask, TraceSample,
};
use super::spec::TrialSpec;
use crate::error::{Error, Result};
use crate::math::{Pose, Quat, Vec3};
use crate::model::{HandModel, Scene};
use crate::sim::close::{hold_open, sample, CloseOutcome};
use crate::sim::contacts::{hand_object_contacts, HandContact};
use crate::sim::{SimParams, SimWorld};
use crate::vf::{Contact, ContactSet, FingerContacts};
use serde::{Deserialize, Serialize};

pub use crate::math::PoseRecord;

/// Hold-test result.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Hold {
    /// How far the wrist was lifted, m.
    pub lifted_m: f32,
    /// How far the object rose, m.
    pub object_rise_m: f32,
    /// The object followed (rose at least 80 % of the lift and is still touched).
    pub held: bool,
}

/// Flags a trial raises.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Flags {
    /// The volar loop hit its replan bound and closed anyway.
    pub replan_bound_hit: bool,
    /// Non-finite state or an object far outside the scene.
    pub blow_up: bool,
    /// The object ended below the table top or left the scene.
    pub object_fell: bool,
    /// Nothing touched the object at the end of closing.
    pub no_contact: bool,
    /// Hand links touched each other (must never happen).
    pub self_contact: bool,
    /// The object rose more than 5 mm beyond the lift: it moved up against the hand that held
    /// it — a squeezed object creeping out under too few solver iterations (docs/convergence.md)
    /// or a launch, not a grasp following the arm.
    #[serde(default)]
    pub object_climbed: bool,
}

/// How far beyond the lift an object may rise and still count as following it, m.
pub const CLIMB_TOL_M: f32 = 0.005;

/// A touching link's contact patch spans its manifold points on the object at most this far
/// apart, m (1 mm: the depth a 120 Hz contact sinks under a grasp's load, docs/rapier-notes.md
/// §5): where the link touches, not only where the solver put the load this step.
pub const EXTENT_M: f32 = 1e-3;

/// The result of one trial: everything later stages (VF, logs, replay) consume.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Trial {
    /// Input.
    pub spec: TrialSpec,
    /// Human grasp id.
    pub grasp: u8,
    /// True object pose p_o (world).
    pub true_object_pose: PoseRecord,
    /// Believed object pose p̂_o (world).
    pub believed_object_pose: PoseRecord,
    /// What the robot did (None for the human reference).
    pub execution: Option<Execution>,
    /// Closing outcome (also inside `execution` for robot trials).
    pub close: CloseOutcome,
    /// Hand–object contacts at the end of closing, world frame.
    pub contacts: Vec<HandContact>,
    /// Hand–fixture contacts (table, stands) at the end of closing, world frame.
    #[serde(default)]
    pub fixture_contacts: Vec<HandContact>,
    /// The object contacts grouped by real finger, in the object's frame at the end of closing
    /// (the VF input: an object shoved by the hand does not count as grasp error).
    pub contact_set: ContactSet,
    /// Peak contact forces and penetration per body, object motion while closing.
    #[serde(default)]
    pub physics: crate::sim::monitor::PhysicsRecord,
    /// Hold test (None when not run).
    pub hold: Option<Hold>,
    /// Final joint values (one per URDF joint).
    pub final_joints: Vec<f32>,
    /// Object pose at the end of closing (before the hold test), world.
    pub object_pose_after_close: PoseRecord,
    /// Flags.
    pub flags: Flags,
    /// Trace: joints, wrist and palm-pad cells every few steps.
    pub trace: Vec<TraceSample>,
    /// Simulated time, s.
    pub sim_time_s: f32,
    /// Physics steps.
    pub steps: u64,
}

impl Trial {
    /// Real fingers with at least one contact, sorted.
    pub fn fingers_in_contact(&self) -> Vec<String> {
        let mut v: Vec<String> = self
            .contact_set
            .fingers
            .iter()
            .filter(|f| !f.contacts.is_empty())
            .map(|f| f.finger.clone())
            .collect();
        v.sort();
        v
    }
}

/// A world-frame contact's point and normal in the frame `inv` maps the world into.
fn in_frame(inv: &Pose, c: &HandContact) -> (Vec3, Vec3) {
    (
        inv.transform_point(crate::math::vec3(c.point)),
        inv.rotation * crate::math::vec3(c.normal),
    )
}

/// Groups contacts by real finger in the object frame `world_t_object` (the object's pose at
/// the instant the contacts were taken), one contact per touching link: its contact patch —
/// the centre of the patch (midpoint of its two farthest manifold points, counting the points
/// of `extent` — the link's manifold points within [`EXTENT_M`] of the object — so that a line
/// contact along a can is its middle whichever end carries the load; the centre of a face
/// contact), the mean normal and summed force of the loaded points.
/// Neither the number of manifold points Rapier keeps for a patch (1–4) nor how the solver
/// spreads the force over them (statically indeterminate along a line contact) is physics,
/// and both change with the timestep (docs/convergence.md); the patch is also what a tactile
/// pad, or the paper's photo tagging (one mark per phalanx), reports. The one contact-set
/// builder for robot and human; `tagged` leaves the forces out (unit forces, as the paper's
/// human contacts tagged on photos: the human reference stands in for those).
pub fn contact_set(
    hand: &HandModel,
    contacts: &[HandContact],
    extent: &[(String, [f32; 3])],
    world_t_object: Pose,
    tagged: bool,
) -> ContactSet {
    let inv = world_t_object.inverse();
    let mut fingers: Vec<FingerContacts> = hand
        .fingers
        .iter()
        .map(|f| FingerContacts {
            finger: f.name.clone(),
            contacts: vec![],
        })
        .collect();
    // (finger index, link) in order of first appearance, with the patch's points and normals.
    type Patch<'a> = ((usize, &'a str), Vec<Vec3>, Vec3, f32);
    let mut patches: Vec<Patch> = Vec::new();
    for c in contacts.iter().filter(|c| c.force_n > 0.0) {
        let Some(i) = fingers.iter().position(|f| f.finger == c.finger) else {
            continue;
        };
        let (p, n) = in_frame(&inv, c);
        match patches.iter_mut().find(|x| x.0 == (i, c.link.as_str())) {
            Some(x) => {
                x.1.push(p);
                x.2 += n;
                x.3 += c.force_n;
            }
            None => patches.push(((i, c.link.as_str()), vec![p], n, c.force_n)),
        }
    }
    for ((i, link), mut points, nsum, f) in patches {
        points.extend(
            extent
                .iter()
                .filter(|(l, _)| l.as_str() == link)
                .map(|(_, p)| inv.transform_point(crate::math::vec3(*p))),
        );
        let p = patch_centre(&points);
        let n = nsum.normalize_or_zero();
        fingers[i].contacts.push(Contact {
            position: [p.x as f64, p.y as f64, p.z as f64],
            normal: [n.x as f64, n.y as f64, n.z as f64],
            force: (!tagged).then_some(f as f64),
        });
    }
    fingers.retain(|f| !f.contacts.is_empty());
    ContactSet {
        version: 1,
        frame: "object frame at the end of closing, one contact patch per link, m".into(),
        fingers,
    }
}

/// Centre of a contact patch: the midpoint of its two farthest points (first pair on ties).
fn patch_centre(points: &[Vec3]) -> Vec3 {
    let mut best = (points[0], points[0], -1.0f32);
    for (k, a) in points.iter().enumerate() {
        for b in &points[k..] {
            let d = (*a - *b).length_squared();
            if d > best.2 {
                best = (*a, *b, d);
            }
        }
    }
    (best.0 + best.1) * 0.5
}

/// The believed object pose for an error: translation offset and yaw about the object origin.
pub fn believed_pose(true_pose: Pose, err: &super::spec::ObjectError) -> Pose {
    let o = err.offset();
    Pose::from_parts(
        true_pose.translation + Vec3::new(o[0] as f32, o[1] as f32, o[2] as f32),
        Quat::from_rotation_z(err.yaw_rad as f32) * true_pose.rotation,
    )
}

/// The state at the end of closing: what the grasp is evaluated on.
struct Closed {
    contacts: Vec<HandContact>,
    /// Hand–object manifold points within [`EXTENT_M`] (link, world point): patch extents.
    extent: Vec<(String, [f32; 3])>,
    fixture_contacts: Vec<HandContact>,
    world_t_object: Pose,
    clearance_m: f32,
}

impl Closed {
    fn take(hand: &HandModel, w: &SimWorld) -> Closed {
        Closed {
            contacts: hand_object_contacts(hand, w),
            extent: crate::sim::contacts::hand_object_points_within(hand, w, EXTENT_M),
            fixture_contacts: crate::sim::contacts::hand_fixture_contacts(hand, w),
            world_t_object: w.object_pose(),
            clearance_m: w.hand_object_clearance(),
        }
    }
}

/// What a run produced besides the world's final state.
struct Run {
    execution: Option<Execution>,
    close: CloseOutcome,
    hold: Option<Hold>,
    trace: Vec<TraceSample>,
    physics: crate::sim::monitor::PhysicsRecord,
}

fn finish(
    hand: &HandModel,
    scene: &Scene,
    w: &SimWorld,
    spec: &TrialSpec,
    believed: Pose,
    run: Run,
    closed: Closed,
) -> Trial {
    let obj = w.object_pose();
    let fell = obj.translation.z < -0.05 || obj.translation.length() > 5.0;
    let blow = w.has_non_finite();
    let human = run.execution.is_none();
    let cs = contact_set(
        hand,
        &closed.contacts,
        &closed.extent,
        closed.world_t_object,
        human,
    );
    let mut run = run;
    run.physics.close_clearance_m = closed.clearance_m;
    Trial {
        spec: spec.clone(),
        grasp: scene.grasp.id(),
        true_object_pose: scene.world_t_object.into(),
        believed_object_pose: believed.into(),
        flags: Flags {
            replan_bound_hit: run
                .execution
                .as_ref()
                .map(|e| e.replan_bound_hit)
                .unwrap_or(false),
            blow_up: blow,
            object_fell: fell,
            no_contact: cs.fingers.is_empty(),
            self_contact: !run.physics.self_contacts.is_empty(),
            object_climbed: run
                .hold
                .as_ref()
                .is_some_and(|h| h.object_rise_m > h.lifted_m + CLIMB_TOL_M),
        },
        execution: run.execution,
        close: run.close,
        contact_set: cs,
        contacts: closed.contacts,
        fixture_contacts: closed.fixture_contacts,
        physics: run.physics,
        hold: run.hold,
        final_joints: sample(hand, w).q,
        object_pose_after_close: closed.world_t_object.into(),
        trace: run.trace,
        sim_time_s: w.t,
        steps: w.steps,
    }
}

/// Runs one robot trial of `scene` with `hand`. `human_grasp_centre_m` is the human hand's
/// grasp centre for the scene's grasp (see [`human_grasp_centre`]).
pub fn run_trial(
    hand: &HandModel,
    scene: &Scene,
    spec: &TrialSpec,
    human_grasp_centre_m: [f32; 3],
    sim: &SimParams,
    cp: &ControllerParams,
) -> Result<Trial> {
    run_trial_timed(hand, scene, spec, human_grasp_centre_m, sim, cp).map(|(t, _)| t)
}

/// [`run_trial`], also returning where its wall time went (steps and seconds per phase).
pub fn run_trial_timed(
    hand: &HandModel,
    scene: &Scene,
    spec: &TrialSpec,
    human_grasp_centre_m: [f32; 3],
    sim: &SimParams,
    cp: &ControllerParams,
) -> Result<(Trial, crate::sim::PhaseClock)> {
    guard(|| run_trial_inner(hand, scene, spec, human_grasp_centre_m, sim, cp))
}

/// Last line of defence: a panic inside the physics engine becomes an error for this trial.
fn guard<T>(f: impl FnOnce() -> Result<T>) -> Result<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).unwrap_or_else(|p| {
        let msg = p
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| p.downcast_ref::<String>().cloned())
            .unwrap_or_default();
        Err(Error::Sim(format!("the physics engine panicked: {msg}")))
    })
}

/// The robot's task (belief only) and the world (truth) at the trial's start pose.
fn start(
    hand: &HandModel,
    scene: &Scene,
    spec: &TrialSpec,
    human_grasp_centre_m: [f32; 3],
    sim: &SimParams,
    cp: &ControllerParams,
) -> Result<(RobotTask, Pose, SimWorld)> {
    let entry = hand.mapping_for(scene.grasp)?;
    let pre = hand.preshape(&entry.preshape)?;
    let believed = believed_pose(scene.world_t_object, &spec.object_error);
    // The robot's side: built from the belief only.
    let task = RobotTask {
        grasp: scene.grasp,
        believed_world_t_object: believed,
        object_t_palm: scene.object_t_palm,
        human_grasp_centre_m,
        known_fixtures: crate::execute::sensing::KnownFixtures::new(&scene.fixtures),
    };
    let base0 = start_pose(hand, &task, entry, cp)?;
    // The world: built from the truth.
    let w = SimWorld::build(
        hand,
        base0,
        &hand.tree.expand(&pre.open),
        &scene.object,
        scene.world_t_object,
        &scene.fixtures,
        sim,
    )?;
    Ok((task, believed, w))
}

/// How deep the hand starts inside the object or a fixture at a trial's start pose, m (a start
/// pose must be clear: `scene::START_PENETRATION_TOL_M`).
pub fn start_penetration(
    hand: &HandModel,
    scene: &Scene,
    spec: &TrialSpec,
    human_grasp_centre_m: [f32; 3],
    sim: &SimParams,
    cp: &ControllerParams,
) -> Result<f32> {
    Ok(start(hand, scene, spec, human_grasp_centre_m, sim, cp)?
        .2
        .hand_penetration())
}

fn run_trial_inner(
    hand: &HandModel,
    scene: &Scene,
    spec: &TrialSpec,
    human_grasp_centre_m: [f32; 3],
    sim: &SimParams,
    cp: &ControllerParams,
) -> Result<(Trial, crate::sim::PhaseClock)> {
    let (task, believed, mut w) = start(hand, scene, spec, human_grasp_centre_m, sim, cp)?;
    let start_penetration_m = w.hand_penetration();
    let mut monitor = crate::sim::monitor::Monitor::default();
    monitor.record.start_penetration_m = start_penetration_m;
    monitor.trial_started(&w);
    let mut io = RobotIo::new(hand, &mut w, cp.trace_every);
    io.monitor = monitor;
    let mut exec = execute(hand, &task, &mut io, sim, cp)?;
    let mut trace = std::mem::take(&mut io.trace);
    let mut monitor = std::mem::take(&mut io.monitor);
    drop(io);
    // The grasp is evaluated where closing ended, before the hold test moves anything.
    let closed = Closed::take(hand, &w);
    let hold = if spec.hold_test {
        let z0 = w.object_pose().translation.z;
        let mut io = RobotIo::new(hand, &mut w, cp.trace_every);
        io.trace = trace;
        io.monitor = monitor;
        lift(hand, &mut io, cp, sim, &mut exec.waypoints);
        trace = std::mem::take(&mut io.trace);
        monitor = std::mem::take(&mut io.monitor);
        drop(io);
        let rise = w.object_pose().translation.z - z0;
        let touched = !hand_object_contacts(hand, &w).is_empty();
        Some(Hold {
            lifted_m: cp.lift_m,
            object_rise_m: rise,
            held: touched && rise >= 0.8 * cp.lift_m,
        })
    } else {
        None
    };
    let run = Run {
        close: exec.close.clone(),
        execution: Some(exec),
        hold,
        trace,
        physics: monitor.record,
    };
    let clock = w.clock.clone();
    Ok((finish(hand, scene, &w, spec, believed, run, closed), clock))
}

/// The human reference grasp: the human hand's palm frame at p_h→o on the TRUE object pose,
/// preshape `mapping[G_h]` closed until stall. Deterministic.
pub fn run_human_reference(human: &HandModel, scene: &Scene, sim: &SimParams) -> Result<Trial> {
    guard(|| run_human_reference_inner(human, scene, sim))
}

/// The human reference's world, settled in the open preshape and ready to close: the palm
/// rigidly at p_h→o on the true object pose, the object fixed. Returns the world, the preshape
/// and the hand's start penetration, m (before settling).
pub fn human_reference_world<'h>(
    human: &'h HandModel,
    scene: &Scene,
    sim: &SimParams,
) -> Result<(SimWorld, &'h crate::model::hand::Preshape, f32)> {
    let (mut w, pre, base) = human_start_world(human, scene, sim)?;
    let start_penetration_m = w.hand_penetration();
    // The object stays where it was photographed: the reference never shoves it (it did, by a
    // different amount at every timestep, hands/human/README.md).
    w.fix_object();
    hold_open(human, &mut w, pre);
    for _ in 0..(sim.settle_s / sim.dt).round() as usize {
        w.drive_wrist(base);
        w.step();
    }
    Ok((w, pre, start_penetration_m))
}

/// The human reference's world as built: the palm at p_h→o on the true object pose, the hand
/// in its open preshape, nothing stepped yet. Returns the world, the preshape and the base pose.
fn human_start_world<'h>(
    human: &'h HandModel,
    scene: &Scene,
    sim: &SimParams,
) -> Result<(SimWorld, &'h crate::model::hand::Preshape, Pose)> {
    let entry = human.mapping_for(scene.grasp)?;
    let pre = human.preshape(&entry.preshape)?;
    let world_t_palm = scene.world_t_object * scene.object_t_palm;
    let base = world_t_palm * human.base_t_palm().inverse();
    let w = SimWorld::build_mounted(
        human,
        base,
        &human.tree.expand(&pre.open),
        (&scene.object, scene.world_t_object),
        &scene.fixtures,
        sim,
        crate::sim::Mount::Rigid,
    )?;
    Ok((w, pre, base))
}

/// How deep the human hand starts inside the object or a fixture in its reference's start pose
/// (the palm where the scene puts it, the open preshape), m; like a robot's start pose it must be
/// clear (`scene::START_PENETRATION_TOL_M`).
pub fn human_start_penetration(human: &HandModel, scene: &Scene, sim: &SimParams) -> Result<f32> {
    Ok(human_start_world(human, scene, sim)?.0.hand_penetration())
}

fn run_human_reference_inner(human: &HandModel, scene: &Scene, sim: &SimParams) -> Result<Trial> {
    let (mut w, pre, start_penetration_m) = human_reference_world(human, scene, sim)?;
    let mut monitor = crate::sim::monitor::Monitor::default();
    monitor.record.start_penetration_m = start_penetration_m;
    monitor.close_started(&w);
    let mut readout = crate::sim::contacts::Readout::default();
    let close = crate::sim::close::close(human, &mut w, pre, sim, |w| {
        monitor.observe_closing(human, w, readout.touching(human, w));
    });
    monitor.close_ended(&w);
    let closed = Closed::take(human, &w);
    let spec = TrialSpec::single(
        &human.name,
        &scene.name,
        super::spec::ObjectError::NONE,
        0,
        false,
    );
    let run = Run {
        execution: None,
        close,
        hold: None,
        trace: vec![],
        physics: monitor.record,
    };
    Ok(finish(
        human,
        scene,
        &w,
        &spec,
        scene.world_t_object,
        run,
        closed,
    ))
}

/// The human hand's grasp centre for a grasp (human mapping; zero without a human model).
pub fn human_grasp_centre(human: Option<&HandModel>, grasp: crate::grasp::GraspType) -> [f32; 3] {
    human
        .and_then(|h| h.mapping.get(&grasp))
        .map(|m| m.grasp_centre_m)
        .unwrap_or([0.0; 3])
}

/// Human-readable summary of a trial (the VF errors are added by `trial::TrialOutcome::describe`).
pub fn describe(t: &Trial) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let e = &t.spec.object_error;
    let _ = writeln!(
        s,
        "trial: hand {} scene {} grasp {} object error {:.0} mm @ {:.0} deg, seed {}",
        t.spec.hand,
        t.spec.scene,
        t.grasp,
        e.rho_m * 1e3,
        e.beta_rad.to_degrees(),
        t.spec.seed
    );
    if let Some(x) = &t.execution {
        let _ = writeln!(
            s,
            "  preshape {} ({}), {:?} approach along [{:.2}, {:.2}, {:.2}]",
            x.preshape,
            if x.volar { "volar" } else { "non-volar" },
            x.approach,
            x.approach_vector[0],
            x.approach_vector[1],
            x.approach_vector[2]
        );
        match &x.first_touch {
            Some(f) => {
                let _ = writeln!(
                    s,
                    "  first contact: {} ({}) at t = {:.2} s, {}",
                    f.link,
                    f.finger,
                    f.t,
                    f.reading()
                );
            }
            None => {
                let _ = writeln!(
                    s,
                    "  first contact: none during the approach{}",
                    if x.volar {
                        ""
                    } else {
                        " (non-volar: no feedback)"
                    }
                );
            }
        }
        let _ = writeln!(
            s,
            "  replans: {}{}",
            x.replans.len(),
            if x.replan_bound_hit {
                " (bound hit: closed anyway)"
            } else {
                ""
            }
        );
        for r in &x.replans {
            let _ = writeln!(s, "    {} touched at t = {:.2} s ({}); alpha {:.3}; goal [{:.1}, {:.1}, {:.1}] -> [{:.1}, {:.1}, {:.1}] mm", r.touch.link, r.touch.t, r.touch.reading(), r.alpha, r.goal_before[0] * 1e3, r.goal_before[1] * 1e3, r.goal_before[2] * 1e3, r.goal_after[0] * 1e3, r.goal_after[1] * 1e3, r.goal_after[2] * 1e3);
        }
        let _ = writeln!(
            s,
            "  palm contact on approach: {}",
            x.palm_contact_on_approach
        );
        if let Some((t, f)) = x.wrist_stop {
            let _ = writeln!(
                s,
                "  guarded stop: the wrist force rose {f:.1} N at t = {t:.2} s; the approach ended there"
            );
        }
    } else {
        let _ = writeln!(s, "  human reference grasp at the true object pose");
    }
    for b in &t.close.breakaways {
        let _ = writeln!(
            s,
            "  breakaway {} at t = {:.2} s ({:.1} deg)",
            b.leader,
            b.t,
            b.leader_q.to_degrees()
        );
    }
    let _ = writeln!(
        s,
        "  closing {:.2} s{}; final contacts by real finger (object frame):",
        t.close.duration_s,
        if t.close.timed_out {
            " (timed out)"
        } else {
            ""
        }
    );
    for f in &t.contact_set.fingers {
        // From the contacts themselves: a human reference's set carries no forces (tagged).
        let force: f32 = t
            .contacts
            .iter()
            .filter(|c| c.finger == f.finger)
            .map(|c| c.force_n.max(0.0))
            .sum();
        let _ = writeln!(
            s,
            "    {:<7} {:>2} patches, {:>6.2} N",
            f.finger,
            f.contacts.len(),
            force
        );
    }
    // The points in the object frame at the end of closing, as the VFs see them (the world
    // frame would put a disc on its stand 60 mm "above" its own surface).
    let inv = Pose::from(t.object_pose_after_close).inverse();
    for c in &t.contacts {
        let (p, n) = in_frame(&inv, c);
        let _ = writeln!(s, "      {:<7} {:<12} p [{:>6.1} {:>6.1} {:>6.1}] mm  n [{:>5.2} {:>5.2} {:>5.2}]  {:>6.2} N", c.finger, c.link, p.x * 1e3, p.y * 1e3, p.z * 1e3, n.x, n.y, n.z, c.force_n);
    }
    for c in &t.fixture_contacts {
        let _ = writeln!(
            s,
            "      {:<7} {:<12} on {:<9} p [{:>6.1} {:>6.1} {:>6.1}] mm (world)  {:>6.2} N",
            c.finger,
            c.link,
            c.body,
            c.point[0] * 1e3,
            c.point[1] * 1e3,
            c.point[2] * 1e3,
            c.force_n
        );
    }
    let ph = &t.physics;
    let peaks: Vec<String> = ph
        .peak_contact_force_n
        .iter()
        .map(|(b, f)| {
            format!(
                "{b} {f:.1} N / {:.1} mm deep",
                ph.max_penetration_m.get(b).copied().unwrap_or(0.0) * 1e3
            )
        })
        .collect();
    let _ = writeln!(
        s,
        "  peak contact force and penetration per body over the trial: {}",
        if peaks.is_empty() {
            "none".to_string()
        } else {
            peaks.join(", ")
        }
    );
    if !ph.self_contacts.is_empty() {
        let pairs: Vec<String> = ph
            .self_contacts
            .iter()
            .map(|(p, f)| format!("{} {f:.1} N", p.replace('|', "/")))
            .collect();
        let _ = writeln!(
            s,
            "  fingers touched each other: {} (deepest {:.1} mm)",
            pairs.join(", "),
            ph.max_penetration_m.get("hand").copied().unwrap_or(0.0) * 1e3
        );
    }
    if t.execution.is_some() {
        let _ = writeln!(
            s,
            "  object before closing: moved {:.1} mm (approach and replans); first touched by {}",
            ph.object_displacement_before_close_m * 1e3,
            match &ph.first_object_contact {
                Some((link, t_s)) => format!("{link} at t = {t_s:.2} s"),
                None => "nothing".to_string(),
            }
        );
    }
    let _ = writeln!(
        s,
        "  object while closing: moved {:.1} mm, peak speed {:.3} m/s; hand–object clearance at the end {:.1} mm",
        ph.object_displacement_close_m * 1e3,
        ph.object_peak_speed_close_m_s,
        ph.close_clearance_m * 1e3
    );
    let _ = writeln!(
        s,
        "  arm: peak wrist force {:.1} N, torque {:.2} N·m",
        ph.peak_wrist_force_n, ph.peak_wrist_torque_nm
    );
    if let Some(x) = &t.execution {
        let _ = writeln!(
            s,
            "  wrist sensor on the approaches: at most {:.1} N from its tare (the guard's quantity){}",
            x.approach_peak_wrist_departure_n,
            match x.wrist_stop {
                Some((t_s, f)) => format!("; guarded stop at t = {t_s:.2} s ({f:.1} N)"),
                None => String::new(),
            }
        );
    }
    if ph.start_penetration_m > crate::model::scene::START_PENETRATION_TOL_M {
        let _ = writeln!(
            s,
            "  WARNING: the hand started {:.1} mm inside the object or a fixture",
            ph.start_penetration_m * 1e3
        );
    }
    if let Some(h) = &t.hold {
        let _ = writeln!(
            s,
            "  hold: lifted {:.0} mm, object rose {:.1} mm -> {}",
            h.lifted_m * 1e3,
            h.object_rise_m * 1e3,
            if h.held {
                "held"
            } else if t.flags.no_contact {
                "nothing in the hand"
            } else {
                "dropped"
            }
        );
    }
    let f = &t.flags;
    let _ = writeln!(
        s,
        "  flags: bound_hit {} blow_up {} object_fell {} no_contact {} self_contact {} object_climbed {}",
        f.replan_bound_hit, f.blow_up, f.object_fell, f.no_contact, f.self_contact, f.object_climbed
    );
    s
}
