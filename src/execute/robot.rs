//! The robot side of a trial. It is given a [`RobotTask`] (what the robot believes: the
//! believed object pose and the human grasp) and a [`RobotIo`] (what it can do and sense:
//! move the wrist, drive joints, read joint encoders and contact/tactile sensors). Neither
//! holds the true object pose or a handle to the object body: the separation is in the types.

use super::sensing::{KnownFixtures, Senses, Sensor};
use crate::error::{Error, Result};
use crate::grasp::GraspType;
use crate::math::{Pose, Vec3};
use crate::model::hand::{MappingEntry, Preshape};
use crate::model::HandModel;
use crate::sim::close::{close, hold_open, sample, CloseOutcome, JointSample};
use crate::sim::contacts::{pad_cells, Readout, Touching};
use crate::sim::{SimParams, SimWorld};
use serde::{Deserialize, Serialize};

/// Side or top approach (SPEC §3.3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Approach {
    /// Horizontal, along the horizontal part of the palm normal.
    Side,
    /// Vertical, downwards.
    Top,
}

/// What the robot is told: everything is in the world frame of its belief.
#[derive(Clone, Debug)]
pub struct RobotTask {
    /// Human grasp G_h.
    pub grasp: GraspType,
    /// Believed object pose p̂_o (world).
    pub believed_world_t_object: Pose,
    /// Human palm frame in the object frame (p_h→o, o_h→o).
    pub object_t_palm: Pose,
    /// The human's grasp centre for this grasp in its palm frame, m (human mapping: x, y from
    /// `grasp_centre_xy_m`, z = its standoff; zero for volar human grasps).
    pub human_grasp_centre_m: [f32; 3],
    /// The fixtures' geometry (table, stands), known exactly, as the table is to a real robot.
    pub known_fixtures: KnownFixtures,
}

/// Controller settings (SPEC §3 choices; defaults documented in the README).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerParams {
    /// Approach starts this far before the goal along a, m (default: 0.10).
    pub approach_distance_m: f32,
    /// Volar approach continues this far past the goal before giving up, m (default: 0.08, more
    /// than the 5 cm pose errors of the experiments so a contact is always sought).
    pub overshoot_m: f32,
    /// Approach and retreat speed, m/s (default: 0.15).
    pub speed_m_s: f32,
    /// Initial α of the replanning rule (default: 0.5).
    pub alpha0: f32,
    /// Maximum number of replans before closing anyway (flagged) (default: 8).
    pub max_replans: usize,
    /// "Roughly horizontal" palm normal: within this angle of the table plane, deg (default: 45).
    pub side_angle_deg: f32,
    /// Hold test: lift height, m (default: 0.10).
    pub lift_m: f32,
    /// Hold test: lift speed, m/s (default: 0.10).
    pub lift_speed_m_s: f32,
    /// Hold test: dwell at the top before measuring, s (default: 0.3).
    pub hold_s: f32,
    /// Record a trace sample every this many steps (default: 8, i.e. 60 Hz at dt 1/480 s: the
    /// rate the logs had at 1/240 s; the log is ~10 % of a trial's wall time at 120 Hz).
    pub trace_every: usize,
    /// Guarded move: an approach stops when the wrist force departs from its value at the
    /// start (the hand's weight) by more than this, N (default: 30; the arm's limit is 150).
    /// That is how an arm-mounted hand notices a collision anywhere, sensor or not.
    pub wrist_guard_n: f32,
    /// Each approach accelerates from rest to `speed_m_s` over this time, s (default: 0.1): a
    /// real arm ramps its speed, and a velocity step would jerk the fingers on their motors
    /// hard enough to read as a touch.
    pub accel_s: f32,
    /// Volar approaches: the arm's external-wrench observer reading more than this is a touch,
    /// located on the force's line of action, N (default: 3; 0 turns it off). The observer reads the force
    /// the world applies to the hand, without the hand's own inertia and the coupling's
    /// transients that the tared F/T reading carries (7.4 N at the end of an approach, about
    /// 19 N after a retreat), so it can be far more sensitive than `wrist_guard_n`, which
    /// stays the arm's safety stop on every approach. A record written before it existed
    /// (2026-12-25) reads 0, the behaviour it was made with, so its log still replays.
    #[serde(default)]
    pub wrist_touch_n: f32,
    /// The observer's time constant, s (default: 0.01; first-order low-pass).
    pub observer_time_constant_s: f32,
    /// A touch felt through the wrist (the observer or the guard) is located where the force's
    /// line of action enters the hand's own surface (its link shapes at the encoders' joint
    /// angles: intrinsic contact sensing), falling back to the line's point nearest the palm
    /// centre when the line misses the hand (default: false — the point nearest the palm
    /// centre; studied in docs/convergence.md, "Tried 2026-12-25": 61 of 84 trials converge
    /// with it, 63 without). A record written before it existed reads false, as it ran.
    #[serde(default)]
    pub touch_on_hand: bool,
}

impl Default for ControllerParams {
    fn default() -> Self {
        ControllerParams {
            approach_distance_m: 0.10,
            overshoot_m: 0.08,
            speed_m_s: 0.15,
            alpha0: 0.5,
            max_replans: 8,
            side_angle_deg: 45.0,
            lift_m: 0.10,
            lift_speed_m_s: 0.10,
            hold_s: 0.3,
            trace_every: 8,
            wrist_guard_n: 30.0,
            accel_s: 0.1,
            wrist_touch_n: 3.0,
            observer_time_constant_s: 0.01,
            touch_on_hand: false,
        }
    }
}

impl ControllerParams {
    /// Checks ranges (so no setting can make a trial hang or run away); returns a message
    /// naming the bad field.
    pub fn validate(&self) -> std::result::Result<(), String> {
        let range = |v: f32, lo: f32, hi: f32, n: &str, open_lo: bool| {
            let ok = v.is_finite() && v <= hi && if open_lo { v > lo } else { v >= lo };
            if ok {
                Ok(())
            } else {
                Err(format!(
                    "{n} must be in {}{lo}, {hi}], got {v}",
                    if open_lo { "(" } else { "[" }
                ))
            }
        };
        range(
            self.approach_distance_m,
            0.0,
            1.0,
            "approach_distance_m",
            false,
        )?;
        range(self.overshoot_m, 0.0, 1.0, "overshoot_m", false)?;
        range(self.speed_m_s, 0.0, 5.0, "speed_m_s", true)?;
        range(self.alpha0, 0.0, 1.0, "alpha0", false)?;
        range(self.side_angle_deg, 0.0, 90.0, "side_angle_deg", false)?;
        range(self.lift_m, 0.0, 1.0, "lift_m", false)?;
        range(self.lift_speed_m_s, 0.0, 5.0, "lift_speed_m_s", true)?;
        range(self.hold_s, 0.0, 60.0, "hold_s", false)?;
        range(self.wrist_guard_n, 0.0, 1000.0, "wrist_guard_n", true)?;
        range(self.accel_s, 0.0, 10.0, "accel_s", false)?;
        range(self.wrist_touch_n, 0.0, 1000.0, "wrist_touch_n", false)?;
        range(
            self.observer_time_constant_s,
            0.0,
            1.0,
            "observer_time_constant_s",
            true,
        )?;
        if self.max_replans > 100 {
            return Err(format!(
                "max_replans must be <= 100, got {}",
                self.max_replans
            ));
        }
        if self.trace_every == 0 || self.trace_every > 10_000 {
            return Err(format!(
                "trace_every must be in [1, 10000], got {}",
                self.trace_every
            ));
        }
        Ok(())
    }
}

/// The robot's actuators and sensors on a simulated world.
pub struct RobotIo<'a> {
    hand: &'a HandModel,
    w: &'a mut SimWorld,
    /// Trace sink: joint states, wrist pose and palm force every `trace_every` steps.
    pub trace: Vec<TraceSample>,
    trace_every: usize,
    /// The harness's record of the trial's physics (peaks, object motion); the controller
    /// never reads it.
    pub(crate) monitor: crate::sim::monitor::Monitor,
    /// The last step's physical hand contacts (read once per step into reused buffers;
    /// sensors filter them).
    readout: Readout,
    /// The external-wrench observer's low-pass state (force N, torque about the wrist N·m)
    /// and its gain per step (0: not observed).
    observer: (Vec3, Vec3),
    observer_gain: f32,
}

/// One trace sample.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct TraceSample {
    /// Joint values (one per URDF joint).
    pub joints: JointSample,
    /// Wrist (hand base) position, world, m.
    pub wrist: [f32; 3],
    /// Wrist (hand base) orientation, world, quaternion x, y, z, w (the compliant arm lets it
    /// turn away from the plan's).
    #[serde(default = "identity_xyzw")]
    pub wrist_xyzw: [f32; 4],
    /// Object pose, world (so a log shows the object move and lift).
    #[serde(default)]
    pub object: Option<crate::math::PoseRecord>,
    /// Per-cell palm-pad normal force, N.
    pub palm_cells: Vec<f32>,
    /// The wrist force/torque sensor: force (N) and torque about the wrist (N·m) the arm
    /// applies to the hand, world frame, raw (the hand's weight included; the guard subtracts
    /// [`Execution::wrist_tare`]).
    #[serde(default)]
    pub wrist_force: [f32; 3],
    /// See `wrist_force`.
    #[serde(default)]
    pub wrist_torque: [f32; 3],
}

fn identity_xyzw() -> [f32; 4] {
    [0.0, 0.0, 0.0, 1.0]
}

impl<'a> RobotIo<'a> {
    /// Wraps a world for the controller.
    pub fn new(hand: &'a HandModel, w: &'a mut SimWorld, trace_every: usize) -> Self {
        RobotIo {
            hand,
            w,
            trace: Vec::new(),
            trace_every: trace_every.max(1),
            monitor: Default::default(),
            readout: Readout::default(),
            observer: (Vec3::ZERO, Vec3::ZERO),
            observer_gain: 0.0,
        }
    }
    /// Simulated time, s.
    pub fn t(&self) -> f32 {
        self.w.t
    }
    fn record(&mut self) {
        let contacts = self.readout.touching(self.hand, self.w);
        if self.w.steps % self.trace_every as u64 == 0 {
            self.trace.push(trace_sample(self.hand, self.w, contacts));
        }
        self.monitor.observe(self.hand, self.w, contacts);
        if self.observer_gain > 0.0 {
            let (f, t) =
                crate::sim::contacts::external_wrench(self.w, self.w.wrist_pose().translation);
            let g = self.observer_gain;
            self.observer.0 += (f - self.observer.0) * g;
            self.observer.1 += (t - self.observer.1) * g;
        }
    }
    /// Runs the arm's external-wrench observer from now on, every step, low-passed with time
    /// constant `tau_s` (a real observer's bandwidth: an impact is an impulse, and a raw
    /// per-step force peak of it scales with 1/dt).
    pub fn observe_external_wrench(&mut self, tau_s: f32, dt: f32) {
        self.observer_gain = 1.0 - (-dt / tau_s.max(1e-6)).exp();
    }
    /// Commands the wrist (hand base pose) for the next step and steps the world.
    pub fn step_to(&mut self, world_t_base: Pose) {
        self.w.drive_wrist(world_t_base);
        self.w.step();
        self.record();
    }
    /// Wrist force/torque sensor: the force (N) and torque about the wrist (N·m) the arm
    /// applies to the hand, world frame.
    pub fn wrist_wrench(&self) -> (Vec3, Vec3) {
        self.w.wrist_wrench()
    }
    /// The arm's external-wrench observer ([`RobotIo::observe_external_wrench`]): force (N)
    /// and torque about the wrist (N·m) the world applies to the hand, world frame, low-passed
    /// (`contacts::external_wrench` is the instantaneous value).
    pub fn external_wrench(&self) -> (Vec3, Vec3) {
        self.observer
    }
    /// Hand base pose as commanded.
    pub fn wrist(&self) -> Pose {
        self.w.wrist_pose()
    }
    /// Tares the touch sensors on the hand as it is now (settled in the preshape).
    pub fn tare_senses(&self, fixtures: KnownFixtures) -> Senses {
        Senses::tare(self.hand, self.w, fixtures)
    }
    /// Where a force's line of action enters the hand ([`super::sensing::line_entry_on_hand`]).
    pub fn line_entry_on_hand(&self, on_line: Vec3, into_hand: Vec3) -> Option<Vec3> {
        super::sensing::line_entry_on_hand(self.hand, self.w, on_line, into_hand)
    }
    /// What the hand's sensors report this step (pads, joint torques; `sensing`).
    pub fn feel(&self, senses: &mut Senses) -> Option<super::sensing::Felt> {
        senses.feel(self.hand, self.w, self.readout.last())
    }
    /// Holds the open preshape.
    pub fn hold_open(&mut self, pre: &Preshape) {
        hold_open(self.hand, self.w, pre);
    }
    /// Closes the synergy (the wrist stays where the last command put it).
    pub fn close(&mut self, pre: &Preshape, params: &SimParams) -> CloseOutcome {
        let hand = self.hand;
        let every = self.trace_every as u64;
        let mut trace = std::mem::take(&mut self.trace);
        let mut monitor = std::mem::take(&mut self.monitor);
        let mut readout = std::mem::take(&mut self.readout);
        monitor.close_started(self.w);
        let out = close(hand, self.w, pre, params, |w| {
            let contacts = readout.touching(hand, w);
            if w.steps % every == 0 {
                trace.push(trace_sample(hand, w, contacts));
            }
            monitor.observe_closing(hand, w, contacts);
        });
        monitor.close_ended(self.w);
        self.trace = trace;
        self.monitor = monitor;
        self.readout = readout;
        out
    }
    /// Marks the start of a trial phase (for the wall-time profile only).
    pub fn enter(&mut self, phase: crate::sim::Phase) {
        self.w.clock.enter(phase);
    }
    /// Marks the end of the running phase.
    pub fn leave(&mut self) {
        self.w.clock.stop();
    }
    /// Non-finite state detected.
    pub fn blew_up(&self) -> bool {
        self.w.has_non_finite()
    }
}

fn trace_sample(hand: &HandModel, w: &SimWorld, contacts: &[Touching]) -> TraceSample {
    let wrist = w.wrist_pose();
    let q = wrist.rotation;
    let (f, tq) = w.wrist_wrench();
    TraceSample {
        joints: sample(hand, w),
        wrist: crate::math::arr(wrist.translation),
        wrist_xyzw: [q.x, q.y, q.z, q.w],
        object: Some(w.object_pose().into()),
        palm_cells: pad_cells(hand, hand.palm_pad, contacts),
        wrist_force: crate::math::arr(f),
        wrist_torque: crate::math::arr(tq),
    }
}

/// First touch during an approach.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Touch {
    /// Time, s.
    pub t: f32,
    /// Link that touched.
    pub link: String,
    /// Its real finger.
    pub finger: String,
    /// Contact point, world, m.
    pub point: [f32; 3],
    /// Reading: normal force (pad, wrist), N; torque rise (joint torque), N·m.
    pub force_n: f32,
    /// On the palm pad?
    pub palm: bool,
    /// The sensor that felt it.
    #[serde(default)]
    pub sensor: Sensor,
}

impl Touch {
    /// The reading with its sensor and unit: "palm pad 7.6 N", "joint torque 0.11 N·m".
    pub fn reading(&self) -> String {
        match self.sensor {
            Sensor::Pad => format!("pad {:.2} N", self.force_n),
            Sensor::JointTorque => format!("joint torque +{:.3} N·m", self.force_n),
            Sensor::Wrist => format!("wrist force {:.1} N", self.force_n),
            Sensor::ExternalForce => format!("external force {:.1} N", self.force_n),
        }
    }
}

/// One replanning step of the volar loop.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Replan {
    /// The finger contact that triggered it.
    pub touch: Touch,
    /// α used.
    pub alpha: f32,
    /// Goal before, world, m.
    pub goal_before: [f32; 3],
    /// Goal after p ← α·p_c + (1−α)·p.
    pub goal_after: [f32; 3],
}

/// A palm-frame waypoint of the executed plan (SPEC §7).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Waypoint {
    /// "start", "approach", "contact", "retreat", "close", "lift".
    pub kind: String,
    /// Palm frame position, world, m.
    pub position: [f32; 3],
    /// Palm frame orientation, world, quaternion [x, y, z, w].
    pub orientation_xyzw: [f32; 4],
    /// Time reached, s.
    pub t: f32,
}

/// What the robot did (the controller's output; the evaluation adds the truth).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Execution {
    /// Preshape used.
    pub preshape: String,
    /// Volar strategy?
    pub volar: bool,
    /// Side or top.
    pub approach: Approach,
    /// Unit approach vector a, world.
    pub approach_vector: [f32; 3],
    /// First touch of any approach (None: nothing touched).
    pub first_touch: Option<Touch>,
    /// Replans of the volar loop.
    pub replans: Vec<Replan>,
    /// The replan bound was hit (closed anyway).
    pub replan_bound_hit: bool,
    /// The approach ended on a palm contact.
    pub palm_contact_on_approach: bool,
    /// Closing outcome.
    pub close: CloseOutcome,
    /// Palm-frame waypoints.
    pub waypoints: Vec<Waypoint>,
    /// Preshape open joint values, by joint name.
    pub preshape_joints: Vec<(String, f32)>,
    /// A guarded stop: the approach ended because the wrist force rose past
    /// `wrist_guard_n` (time s, force departure N).
    #[serde(default)]
    pub wrist_stop: Option<(f32, f32)>,
    /// The wrist force the guard was zeroed on (the settled hand's weight, world, N): a
    /// guarded move compares the wrist force with this.
    #[serde(default)]
    pub wrist_tare: Option<[f32; 3]>,
    /// The largest departure of the wrist force from its tare over every step of the
    /// approaches (the guard's quantity, N; retreats not included): how near the guard came.
    #[serde(default)]
    pub approach_peak_wrist_departure_n: f32,
}

fn palm_pose_to_base(hand: &HandModel, world_t_palm: Pose) -> Pose {
    world_t_palm * hand.base_t_palm().inverse()
}

/// Chooses side or top and the approach vector from the (believed-frame) palm normal.
pub fn approach_for(palm_normal_world: Vec3, side_angle_deg: f32) -> (Approach, Vec3) {
    let n = palm_normal_world.normalize_or_zero();
    let horiz = Vec3::new(n.x, n.y, 0.0);
    // Angle to the table plane = asin(|n.z|).
    if n.z.abs() < side_angle_deg.to_radians().sin() && horiz.length() > 1e-6 {
        (Approach::Side, horiz.normalize())
    } else {
        (Approach::Top, -Vec3::Z)
    }
}

fn waypoint(kind: &str, p: Pose, t: f32) -> Waypoint {
    let q = p.rotation;
    Waypoint {
        kind: kind.into(),
        position: crate::math::arr(p.translation),
        orientation_xyzw: [q.x, q.y, q.z, q.w],
        t,
    }
}

/// The hand's start pose for a task (palm at the approach start of the first approach).
pub fn start_pose(
    hand: &HandModel,
    task: &RobotTask,
    entry: &MappingEntry,
    cp: &ControllerParams,
) -> Result<Pose> {
    let (palm0, _, a, goal) = plan_frame(task, entry, cp);
    let back = cp.approach_distance_m + hand.reach_along_normal(hand.preshape(&entry.preshape)?);
    Ok(palm_pose_to_base(
        hand,
        Pose::from_parts(goal - a * back, palm0.rotation),
    ))
}

/// Palm pose on the believed object, approach (kind and vector) and the goal of the approach.
fn plan_frame(
    task: &RobotTask,
    entry: &MappingEntry,
    cp: &ControllerParams,
) -> (Pose, Approach, Vec3, Vec3) {
    let palm = task.believed_world_t_object * task.object_t_palm;
    let (approach, a) = approach_for(palm.rotation * Vec3::Z, cp.side_angle_deg);
    // p − δ, generalised: put the robot's grasp centre (palm frame: xy offset, z = δ, so the
    // fingertips, not the palm, meet the object) where the human's grasp centre was. Volar
    // grasps end on a palm contact, so only the xy part moves their approach line: a hand
    // whose fingers wrap far from its palm centre (Karlsruhe) meets the object there.
    let mut d =
        crate::math::vec3(task.human_grasp_centre_m) - crate::math::vec3(entry.grasp_centre_m);
    if entry.volar {
        d.z = 0.0;
    }
    let goal = palm.translation + palm.rotation * d;
    (palm, approach, a, goal)
}

/// Runs Algorithm 1 (SPEC §3) on the robot interface. The world must have been built with the
/// hand at [`start_pose`] in the preshape's open configuration.
pub fn execute(
    hand: &HandModel,
    task: &RobotTask,
    io: &mut RobotIo,
    sim: &SimParams,
    cp: &ControllerParams,
) -> Result<Execution> {
    let entry = hand.mapping_for(task.grasp)?;
    let pre = hand.preshape(&entry.preshape)?;
    let (palm, approach, a, mut goal) = plan_frame(task, entry, cp);
    let rot = palm.rotation;
    let at = |p: Vec3| Pose::from_parts(p, rot);
    let dt = sim.dt;
    let step_len = cp.speed_m_s * dt;
    let mut waypoints = Vec::new();
    io.hold_open(pre);
    io.enter(crate::sim::Phase::Settle);
    // Settle in the preshape at the start, clear of the object by the hand's reach.
    let back = cp.approach_distance_m + hand.reach_along_normal(pre);
    let start = goal - a * back;
    let settle = (sim.settle_s / dt).round() as usize;
    for _ in 0..settle {
        io.step_to(palm_pose_to_base(hand, at(start)));
    }
    waypoints.push(waypoint("start", at(start), io.t()));
    // Tare the wrist sensor on the settled hand (its weight), as a real F/T sensor is.
    let tare = io.wrist_wrench();
    let observed_touch = entry.volar && cp.wrist_touch_n > 0.0;
    if observed_touch {
        io.observe_external_wrench(cp.observer_time_constant_s, dt);
    }
    let mut wrist_stop = None;
    let mut peak_departure = 0.0f32;
    let mut senses = io.tare_senses(task.known_fixtures.clone());
    let mut first_touch = None;
    let mut replans = Vec::new();
    let mut alpha = cp.alpha0;
    let mut palm_contact = false;
    let mut bound_hit = false;
    let mut pos = start;
    io.enter(crate::sim::Phase::Approach);
    loop {
        // Approach along a from the current start towards the goal (volar: until a touch).
        let end = goal
            + if entry.volar {
                a * cp.overshoot_m
            } else {
                Vec3::ZERO
            };
        let mut touch: Option<Touch> = None;
        for k in 1.. {
            let left = (end - pos).dot(a).max(0.0);
            if left <= 1e-7 {
                break;
            }
            let ramp = (k as f32 * dt / cp.accel_s.max(dt)).min(1.0);
            pos += a * (step_len * ramp).min(left);
            io.step_to(palm_pose_to_base(hand, at(pos)));
            if io.blew_up() {
                return Err(Error::Sim("non-finite state during the approach".into()));
            }
            if entry.volar {
                if let Some(f) = io.feel(&mut senses) {
                    touch = Some(Touch {
                        t: io.t(),
                        link: f.link,
                        finger: f.finger,
                        point: crate::math::arr(f.point),
                        force_n: f.reading,
                        palm: f.palm,
                        sensor: f.sensor,
                    });
                    break;
                }
            }
            // A touch no pad or joint felt, located on the line of action of the force the wrist
            // reports: where it enters the hand, else where it passes nearest the palm centre.
            // `into_hand`: the observer reads the force on the hand, the tared F/T sensor the
            // arm's extra push against it.
            let wrench_touch = |f: Vec3, tq: Vec3, into_hand: Vec3, sensor: Sensor| {
                let on_line = ft_contact_point(io.wrist(), f, tq, at(pos).translation);
                let point = cp
                    .touch_on_hand
                    .then(|| io.line_entry_on_hand(on_line, into_hand))
                    .flatten()
                    .unwrap_or(on_line);
                Touch {
                    t: io.t(),
                    link: "wrist".into(),
                    finger: match sensor {
                        Sensor::ExternalForce => "(external force)",
                        _ => "(wrist force)",
                    }
                    .into(),
                    point: crate::math::arr(point),
                    force_n: f.length(),
                    palm: false,
                    sensor,
                }
            };
            // Volar: the arm's external-force observer (light touches).
            if observed_touch {
                let (f, tq) = io.external_wrench();
                if f.length() > cp.wrist_touch_n {
                    touch = Some(wrench_touch(f, tq, f, Sensor::ExternalForce));
                    break;
                }
            }
            // Guarded move: something pushes back harder than any intended touch. Volar: a touch
            // located from the wrist wrench; otherwise stop here.
            let (f, tq) = io.wrist_wrench();
            let (df, dtq) = (f - tare.0, tq - tare.1);
            let departure = df.length();
            peak_departure = peak_departure.max(departure);
            if departure > cp.wrist_guard_n {
                if entry.volar {
                    touch = Some(wrench_touch(df, dtq, -df, Sensor::Wrist));
                } else {
                    wrist_stop = Some((io.t(), departure));
                }
                break;
            }
        }
        waypoints.push(waypoint(
            if touch.is_some() {
                "contact"
            } else {
                "approach"
            },
            at(pos),
            io.t(),
        ));
        if wrist_stop.is_some() {
            break;
        }
        let Some(t) = touch else { break };
        if first_touch.is_none() {
            first_touch = Some(t.clone());
        }
        if t.palm {
            palm_contact = true;
            break;
        }
        if replans.len() >= cp.max_replans {
            bound_hit = true;
            break;
        }
        // Finger first: retreat along −a, replan the goal towards the contact, approach again.
        let pc = crate::math::vec3(t.point);
        let new_goal = pc * alpha + goal * (1.0 - alpha);
        // The retreat ends on the new approach line, as far back as the first start.
        let retreat_to = new_goal - a * back;
        let dist = (retreat_to - pos).length();
        let n = (dist / step_len).ceil().max(1.0) as usize;
        let from = pos;
        for k in 1..=n {
            pos = from.lerp(retreat_to, k as f32 / n as f32);
            io.step_to(palm_pose_to_base(hand, at(pos)));
        }
        waypoints.push(waypoint("retreat", at(pos), io.t()));
        replans.push(Replan {
            touch: t,
            alpha,
            goal_before: crate::math::arr(goal),
            goal_after: crate::math::arr(new_goal),
        });
        goal = new_goal;
        alpha *= alpha;
    }
    waypoints.push(waypoint("close", at(pos), io.t()));
    io.observer_gain = 0.0; // the approaches are over: nothing reads it any more
    io.enter(crate::sim::Phase::Close);
    let close = io.close(pre, sim);
    io.leave();
    Ok(Execution {
        preshape: pre.name.clone(),
        volar: entry.volar,
        approach,
        approach_vector: crate::math::arr(a),
        first_touch,
        replans,
        replan_bound_hit: bound_hit,
        palm_contact_on_approach: palm_contact,
        close,
        waypoints,
        preshape_joints: pre
            .open
            .iter()
            .map(|(j, v)| (hand.tree.joint_ref(*j).name.clone(), *v))
            .collect(),
        wrist_stop,
        wrist_tare: Some(crate::math::arr(tare.0)),
        approach_peak_wrist_departure_n: peak_departure,
    })
}

/// Where a single contact force acts, from the wrist wrench it causes (tare removed): the
/// contact pushes the hand with −`df`, so the arm's extra torque about the wrist is
/// `(p − o) × df`; the line of action is `o + (df × dt)/|df|² + λ·df`. The point on that line
/// nearest the palm centre stands for the contact (a wrist sensor cannot tell where along its
/// line a force acts).
pub fn ft_contact_point(world_t_wrist: Pose, df: Vec3, dt: Vec3, palm_centre: Vec3) -> Vec3 {
    let o = world_t_wrist.translation;
    let n2 = df.length_squared().max(1e-12);
    let p0 = o + df.cross(dt) / n2;
    let d = df / n2.sqrt();
    p0 + d * (palm_centre - p0).dot(d)
}

/// Hold test: lift the wrist by `lift_m` and dwell; the caller measures the object.
pub fn lift(
    hand: &HandModel,
    io: &mut RobotIo,
    cp: &ControllerParams,
    sim: &SimParams,
    waypoints: &mut Vec<Waypoint>,
) {
    io.enter(crate::sim::Phase::Hold);
    let base0 = io.wrist();
    let n = (cp.lift_m / (cp.lift_speed_m_s * sim.dt)).ceil().max(1.0) as usize;
    for k in 1..=n {
        let p = Pose::from_parts(
            base0.translation + Vec3::Z * (cp.lift_m * k as f32 / n as f32),
            base0.rotation,
        );
        io.step_to(p);
    }
    let top = io.wrist();
    for _ in 0..(cp.hold_s / sim.dt).round() as usize {
        io.step_to(top);
    }
    waypoints.push(waypoint("lift", top * hand.base_t_palm(), io.t()));
    io.leave();
}
