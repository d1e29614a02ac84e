//! One finished sweep trial as a flat, plain-data record: what `trials.csv`, `summary.json` and
//! the report are made from. Written per trial (atomically) so a killed sweep loses nothing
//! finished and `--resume` knows what is done.

use super::spec::PlannedTrial;
use crate::execute::Trial;
use crate::vf::{VfComparison, VfDecomposition};
use serde::{Deserialize, Serialize};

/// A trial's outcome, flattened.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct TrialRecord {
    /// The planned trial (id, hand, scene, condition, error, seed).
    pub plan: PlannedTrial,
    /// Fingerprint of the configuration that produced it (spec + input files + version).
    pub config_hash: String,
    /// Human grasp id.
    pub grasp: u8,
    /// `ok` or `failed`.
    pub status: String,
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
}

impl TrialRecord {
    /// A record from a finished trial and its VF evaluation.
    pub fn ok(
        plan: &PlannedTrial,
        hash: &str,
        t: &Trial,
        robot: &VfDecomposition,
        cmp: &VfComparison,
    ) -> TrialRecord {
        let e = t.execution.as_ref();
        let f = &t.flags;
        let mut flags = Vec::new();
        for (on, n) in [
            (f.blow_up, "blow_up"),
            (f.object_fell, "object_fell"),
            (f.no_contact, "no_contact"),
            (f.self_contact, "self_contact"),
        ] {
            if on {
                flags.push(n.to_string());
            }
        }
        TrialRecord {
            plan: plan.clone(),
            config_hash: hash.to_string(),
            grasp: t.grasp,
            status: if f.blow_up {
                "failed".into()
            } else {
                "ok".into()
            },
            error: f
                .blow_up
                .then(|| "physics blow-up (non-finite state)".to_string()),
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
        }
    }

    /// A record of a trial that could not be run.
    pub fn failed(plan: &PlannedTrial, hash: &str, grasp: u8, err: String) -> TrialRecord {
        TrialRecord {
            plan: plan.clone(),
            config_hash: hash.to_string(),
            grasp,
            status: "failed".into(),
            error: Some(err),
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
        }
    }

    /// File name of this record / log (the id with `/` replaced).
    pub fn file_stem(id: &str) -> String {
        id.replace('/', "__")
    }
}
