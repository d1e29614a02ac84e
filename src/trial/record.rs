//! One finished trial as a flat, plain-data record: what `trials.csv`, `summary.json` and
//! the report are made from. Written per trial (atomically) so a killed sweep loses nothing
//! finished and `--resume` knows what is done.

use super::{Stage, Status, TrialOutcome};
use crate::execute::TrialSpec;
use serde::{Deserialize, Serialize};

/// An object moved this far (m) or more before the hand closed was shoved on the approach:
/// counted by the report, and forbidden under perfect data by the audit.
pub const SHOVED_BEFORE_CLOSE_M: f32 = 0.01;

/// A trial's outcome, flattened.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct TrialRecord {
    /// The trial (id, hand, scene, condition, error, seed, grid values).
    pub plan: TrialSpec,
    /// Fingerprint of the configuration that produced it (spec + input files + version).
    pub config_hash: String,
    /// Human grasp id.
    pub grasp: u8,
    /// `ok` or `failed`.
    pub status: RecordStatus,
    /// The stage that failed (absent when ok).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub failed_stage: Option<Stage>,
    /// Why it failed.
    pub error: Option<String>,
    /// Preshape used.
    pub preshape: String,
    /// Volar strategy.
    pub volar: bool,
    /// `side` / `top`.
    pub approach: String,
    /// First-touch link ("" when none).
    pub first_touch: String,
    /// Replans.
    pub replans: usize,
    /// Replan bound hit.
    pub bound_hit: bool,
    /// Palm contact ended the approach.
    pub palm_contact: bool,
    /// Real fingers in contact at the end of closing.
    pub fingers: Vec<String>,
    /// Hold test result.
    pub held: Option<bool>,
    /// Object rise in the hold test, m.
    pub object_rise_m: Option<f32>,
    /// Robot VF count.
    pub robot_vfs: usize,
    /// Human VF count.
    pub human_vfs: usize,
    /// VF position error, mm (lower bound when counts differ).
    pub position_error_mm: Option<f64>,
    /// VF orientation error, deg.
    pub orientation_error_deg: Option<f64>,
    /// Human VFs without a robot partner.
    pub unmatched_human: Vec<Vec<String>>,
    /// Robot C_eff.
    pub c_eff_robot: f64,
    /// Flags raised (blow_up, object_fell, no_contact, self_contact).
    pub flags: Vec<String>,
    /// Simulated time, s.
    pub sim_time_s: f32,
    /// Physics steps.
    pub steps: u64,
    /// What happened: held, dropped, missed (closed without touching the object), pushed_away
    /// (touched it before the end of closing, not touching it then), grasped (touched, no hold
    /// test), arm_limit, failed.
    pub outcome: Outcome,
    /// Largest total hand force on the object in any step, N.
    pub peak_object_force_n: f32,
    /// Largest total hand force on any fixture (table, stand) in any step, N.
    pub peak_fixture_force_n: f32,
    /// Deepest geometric penetration of a hand link into anything, m.
    pub max_penetration_m: f32,
    /// How far the object moved while the hand closed, m.
    pub object_shift_close_m: f32,
    /// The object's largest speed while the hand closed, m/s.
    pub object_peak_speed_close_m_s: f32,
    /// How far the object moved before the hand closed (approach and replans), m: a shove the
    /// sensors did not feel.
    #[serde(default)]
    pub object_shift_before_close_m: f32,
    /// The hand link that touched the object first (ground truth; `first_touch` is what the
    /// sensors felt first), empty if none did.
    #[serde(default)]
    pub first_object_link: String,
    /// The largest departure of the wrist sensor from its tare on the approaches, N (what the
    /// guard compares with `wrist_guard_n`; 0 for the human reference).
    #[serde(default)]
    pub approach_wrist_departure_n: f32,
    /// Largest wrist force the arm applied, N.
    pub peak_wrist_force_n: f32,
    /// Largest wrist torque the arm applied, N·m.
    pub peak_wrist_torque_nm: f32,
    /// How deep the hand started inside the object or a fixture, m (a start pose must be clear).
    pub start_penetration_m: f32,
    /// The smallest hand–object distance at the end of closing, m (0 when touching): how far a
    /// missed grasp missed by.
    #[serde(default)]
    pub close_clearance_m: f32,
    /// Ferrari–Canny ε of the final contacts (0 without force closure; `None` without a
    /// trial). See [`crate::quality`].
    #[serde(default)]
    pub epsilon: Option<f64>,
    /// Grasp-wrench-space volume of the final contacts.
    #[serde(default)]
    pub gws_volume: Option<f64>,
    /// The same trial run again at half the timestep (sweep spec `timestep_check`): what it came
    /// to there and whether this result survives it (SPEC §3). `None` when not checked.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub half_timestep: Option<HalfTimestep>,
}

/// A trial re-run at half the timestep, as its record keeps it: the class the convergence study
/// compares (outcome, real fingers in contact, VF counts) and the VF errors.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct HalfTimestep {
    /// Outcome at dt/2.
    pub outcome: Outcome,
    /// Real fingers in contact at the end of closing, at dt/2.
    pub fingers: Vec<String>,
    /// Robot / human VF counts at dt/2.
    pub vfs: (usize, usize),
    /// VF position error at dt/2, mm.
    pub position_error_mm: Option<f64>,
    /// VF orientation error at dt/2, deg.
    pub orientation_error_deg: Option<f64>,
    /// Same class at dt and dt/2 and VF errors within the convergence study's tolerances
    /// (3 mm, 5°): the result counts. Tables average only results that survive.
    pub survives: bool,
}

impl TrialRecord {
    /// Whether this result counts in a table's means: it survived halving the timestep, or it
    /// was not checked.
    pub fn counts(&self) -> bool {
        self.half_timestep.as_ref().is_none_or(|h| h.survives)
    }
}

/// What a trial came to, as the report counts it.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// The object followed the 10 cm lift.
    Held,
    /// Touched, but the object did not follow the lift.
    Dropped,
    /// Touched; no hold test was run.
    Grasped,
    /// The hand never touched the object before the end of closing.
    Missed,
    /// The hand touched the object before the end of closing (approach, replans or closing) but
    /// no longer touched it then: it pushed or knocked the object away.
    PushedAway,
    /// The arm reached its force or torque limit (it yielded instead of pushing through).
    ArmLimit,
    /// Could not be run or scored.
    Failed,
}

impl Outcome {
    /// The class of a trial: `Failed` unless it ran and was scored against a human reference.
    pub fn of(o: &TrialOutcome) -> Outcome {
        let (Status::Ok, Some(t), Some(_), Some(_)) =
            (&o.status, &o.trial, &o.robot_vf, &o.comparison)
        else {
            return Outcome::Failed;
        };
        let (phys, f) = (&t.physics, &t.flags);
        if phys.peak_wrist_force_n >= 0.99 * o.params.sim.arm_force_limit_n
            || phys.peak_wrist_torque_nm >= 0.99 * o.params.sim.arm_torque_limit_nm
        {
            Outcome::ArmLimit
        } else if f.no_contact && phys.object_touched_before_close_end {
            Outcome::PushedAway
        } else if f.no_contact {
            Outcome::Missed
        } else {
            match t.hold.as_ref().map(|h| h.held) {
                Some(true) => Outcome::Held,
                Some(false) => Outcome::Dropped,
                None => Outcome::Grasped,
            }
        }
    }

    /// What the class means, in words (`run` prints it beside the class).
    pub fn meaning(&self) -> &'static str {
        match self {
            Outcome::Held => "touching at the end of closing, and the object followed the lift",
            Outcome::Dropped => {
                "touching at the end of closing, but the object did not follow the lift"
            }
            Outcome::Grasped => "touching at the end of closing; no hold test",
            Outcome::Missed => "the hand closed without ever touching the object",
            Outcome::PushedAway => {
                "the hand touched the object before the end of closing but not at its end"
            }
            Outcome::ArmLimit => "the arm reached its force or torque limit and yielded",
            Outcome::Failed => "not run or not scored",
        }
    }
}

impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Outcome::Held => "held",
            Outcome::Dropped => "dropped",
            Outcome::Grasped => "grasped",
            Outcome::Missed => "missed",
            Outcome::PushedAway => "pushed_away",
            Outcome::ArmLimit => "arm_limit",
            Outcome::Failed => "failed",
        })
    }
}

/// A record's status, as written in `trials.csv` and the records (`ok` / `failed`).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum RecordStatus {
    /// The trial ran and was scored.
    Ok,
    /// The trial could not be run or scored (see `error`).
    Failed,
}

impl RecordStatus {
    /// `true` for [`RecordStatus::Ok`].
    pub fn is_ok(self) -> bool {
        self == RecordStatus::Ok
    }
}

impl std::fmt::Display for RecordStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            RecordStatus::Ok => "ok",
            RecordStatus::Failed => "failed",
        })
    }
}

impl TrialRecord {
    /// The flat record of an outcome; `hash` is the configuration fingerprint.
    pub fn of(o: &TrialOutcome, hash: &str) -> TrialRecord {
        let mut r = match (&o.trial, &o.robot_vf, &o.comparison) {
            (Some(t), Some(robot), Some(cmp)) => {
                let e = t.execution.as_ref();
                let phys = &t.physics;
                let f = &t.flags;
                let mut flags = Vec::new();
                for (on, n) in [
                    (f.blow_up, "blow_up"),
                    (f.object_fell, "object_fell"),
                    (f.no_contact, "no_contact"),
                    (f.self_contact, "self_contact"),
                    (f.object_climbed, "object_climbed"),
                ] {
                    if on {
                        flags.push(n.to_string());
                    }
                }
                TrialRecord {
                    preshape: e.map(|e| e.preshape.clone()).unwrap_or_default(),
                    volar: e.map(|e| e.volar).unwrap_or(false),
                    approach: e
                        .map(|e| format!("{:?}", e.approach).to_lowercase())
                        .unwrap_or_default(),
                    first_touch: e
                        .and_then(|e| e.first_touch.as_ref())
                        .map(|f| f.link.clone())
                        .unwrap_or_default(),
                    replans: e.map(|e| e.replans.len()).unwrap_or(0),
                    bound_hit: f.replan_bound_hit,
                    palm_contact: e.map(|e| e.palm_contact_on_approach).unwrap_or(false),
                    fingers: t.fingers_in_contact(),
                    held: t.hold.as_ref().map(|h| h.held),
                    object_rise_m: t.hold.as_ref().map(|h| h.object_rise_m),
                    robot_vfs: cmp.robot_vfs,
                    human_vfs: cmp.human_vfs,
                    position_error_mm: cmp.position_error_mm,
                    orientation_error_deg: cmp.orientation_error_deg,
                    unmatched_human: cmp.unmatched_human.clone(),
                    c_eff_robot: robot.c_eff,
                    flags,
                    sim_time_s: t.sim_time_s,
                    steps: t.steps,
                    outcome: Outcome::of(o),
                    peak_object_force_n: phys
                        .peak_contact_force_n
                        .get("object")
                        .copied()
                        .unwrap_or(0.0),
                    peak_fixture_force_n: phys
                        .peak_contact_force_n
                        .iter()
                        .filter(|(b, _)| b.as_str() != "object")
                        .map(|(_, f)| *f)
                        .fold(0.0, f32::max),
                    max_penetration_m: phys.max_penetration_m.values().copied().fold(0.0, f32::max),
                    object_shift_close_m: phys.object_displacement_close_m,
                    object_peak_speed_close_m_s: phys.object_peak_speed_close_m_s,
                    object_shift_before_close_m: phys.object_displacement_before_close_m,
                    first_object_link: (phys.first_object_contact.as_ref())
                        .map(|(link, _)| link.clone())
                        .unwrap_or_default(),
                    approach_wrist_departure_n: (t.execution.as_ref())
                        .map_or(0.0, |x| x.approach_peak_wrist_departure_n),
                    peak_wrist_force_n: phys.peak_wrist_force_n,
                    peak_wrist_torque_nm: phys.peak_wrist_torque_nm,
                    start_penetration_m: phys.start_penetration_m,
                    close_clearance_m: phys.close_clearance_m,
                    epsilon: o.quality.map(|q| q.epsilon),
                    gws_volume: o.quality.map(|q| q.volume),
                    half_timestep: None,
                    ..TrialRecord::empty(o, hash)
                }
            }
            _ => TrialRecord::empty(o, hash),
        };
        if let Status::Failed { stage, reason } = &o.status {
            r.status = RecordStatus::Failed;
            r.outcome = Outcome::Failed;
            r.failed_stage = Some(*stage);
            r.error = Some(reason.clone());
        }
        r
    }

    /// Whether the object moved [`SHOVED_BEFORE_CLOSE_M`] or more before the hand closed.
    pub fn shoved_before_close(&self) -> bool {
        self.object_shift_before_close_m >= SHOVED_BEFORE_CLOSE_M
    }

    /// A record with the outcome's identity and no results.
    fn empty(o: &TrialOutcome, hash: &str) -> TrialRecord {
        TrialRecord {
            plan: o.spec.clone(),
            config_hash: hash.to_string(),
            grasp: o.grasp,
            status: RecordStatus::Ok,
            failed_stage: None,
            error: None,
            preshape: String::new(),
            volar: false,
            approach: String::new(),
            first_touch: String::new(),
            replans: 0,
            bound_hit: false,
            palm_contact: false,
            fingers: vec![],
            held: None,
            object_rise_m: None,
            robot_vfs: 0,
            human_vfs: 0,
            position_error_mm: None,
            orientation_error_deg: None,
            unmatched_human: vec![],
            c_eff_robot: 0.0,
            flags: vec![],
            sim_time_s: 0.0,
            steps: 0,
            outcome: Outcome::Failed,
            peak_object_force_n: 0.0,
            peak_fixture_force_n: 0.0,
            max_penetration_m: 0.0,
            object_shift_close_m: 0.0,
            object_peak_speed_close_m_s: 0.0,
            object_shift_before_close_m: 0.0,
            first_object_link: String::new(),
            approach_wrist_departure_n: 0.0,
            peak_wrist_force_n: 0.0,
            peak_wrist_torque_nm: 0.0,
            start_penetration_m: 0.0,
            close_clearance_m: 0.0,
            epsilon: None,
            gws_volume: None,
            half_timestep: None,
        }
    }

    /// File name of this record / log (the id with `/` replaced).
    pub fn file_stem(id: &str) -> String {
        id.replace('/', "__")
    }
}
