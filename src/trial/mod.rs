//! One trial and its evaluation: the single door every command goes through (`run`, `sweep`,
//! `replay`, `demo`, `pipeline`, `bench`).
//!
//! What one trial does, in order:
//! 1. resolve the hand, the scene and the [`Params`] (defaults ← sweep `params` ← grid values);
//! 2. the human reference grasp of the scene (the human hand at p_h→o on the TRUE object pose,
//!    closing its preshape; shared by every trial of that scene and physics setting);
//! 3. the robot trial (`execute::run_trial`: mapping → preshape → approach → tactile loop →
//!    close → hold), given only the believed object pose;
//! 4. the virtual-finger decompositions of both contact sets and their comparison (SPEC §4);
//! 5. a typed [`Status`]: a failure is data for that trial, never a crash of the run.
//!
//! The result, a [`TrialOutcome`], is plain data: the log writer, the sweep's records and the
//! reports read it and recompute nothing.

pub mod params;
pub mod record;

pub use params::Params;
pub use record::{HalfTimestep, Outcome, RecordStatus, TrialRecord};

use crate::error::{Error, Result};
use crate::execute::trial::human_grasp_centre;
use crate::execute::{run_human_reference, run_trial_timed, Trial, TrialSpec};
use crate::model::models::HUMAN;
use crate::model::Models;
use crate::vf::{VfComparison, VfDecomposition};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// The stage of a trial that failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    /// The human reference grasp of the scene.
    Reference,
    /// The robot trial (an error or an engine panic before it finished).
    Robot,
    /// The robot trial finished with a non-finite state (physics blow-up).
    Physics,
    /// The virtual-finger evaluation.
    Vf,
}

/// How a trial ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Ran and scored.
    Ok,
    /// Could not be run or scored.
    Failed {
        /// Where.
        stage: Stage,
        /// Why, with the values involved.
        reason: String,
    },
}

impl Status {
    /// `true` for [`Status::Ok`].
    pub fn is_ok(&self) -> bool {
        matches!(self, Status::Ok)
    }
}

/// The human reference grasp of a scene and its virtual fingers.
#[derive(Clone, Debug)]
pub struct Reference {
    /// The human trial.
    pub trial: Trial,
    /// Its VF decomposition (an error message if the decomposition failed).
    pub vf: std::result::Result<VfDecomposition, String>,
}

/// A reference shared by the trials that are scored against it, or why it could not be made.
pub type SharedReference = std::result::Result<Arc<Reference>, String>;

/// Everything one trial produced: plain data for logs, records and reports.
#[derive(Clone, Debug)]
pub struct TrialOutcome {
    /// What was asked.
    pub spec: TrialSpec,
    /// The parameters it ran with.
    pub params: Params,
    /// Human grasp id of the scene.
    pub grasp: u8,
    /// The robot trial (for `hand = human`: the human reference itself); `None` if it failed
    /// before finishing.
    pub trial: Option<Trial>,
    /// The human reference it is scored against (`None` if that failed).
    pub reference: Option<Arc<Reference>>,
    /// VF decomposition of the robot's contacts.
    pub robot_vf: Option<VfDecomposition>,
    /// VF decomposition of the human reference's contacts.
    pub human_vf: Option<VfDecomposition>,
    /// Robot vs human VFs.
    pub comparison: Option<VfComparison>,
    /// Ferrari–Canny ε and GWS volume of the robot's final contacts (`None` without a trial).
    pub quality: Option<crate::quality::GraspQuality>,
    /// How it ended.
    pub status: Status,
    /// Steps and wall time per phase of the robot trial (`graspmap bench`; not a result).
    pub clock: Option<crate::sim::PhaseClock>,
}

/// The human reference grasp of scene `scene` with `params` (only the physics settings matter).
pub fn reference(models: &Models, scene: &str, params: &Params) -> Result<Reference> {
    params.validate().map_err(Error::Usage)?;
    let sc = models.scene(scene)?;
    let trial = run_human_reference(&models.human, sc, &params.sim)?;
    let vf = crate::vf::decompose(&trial.contact_set).map_err(|e| e.to_string());
    Ok(Reference { trial, vf })
}

/// Runs one trial end to end (the reference included). `Err` only for bad configuration
/// (unknown hand or scene, parameters out of range); a trial that fails is an `Ok` outcome with
/// a failed [`Status`].
pub fn run(models: &Models, spec: &TrialSpec, params: &Params) -> Result<TrialOutcome> {
    let r = reference(models, &spec.scene, params)
        .map(Arc::new)
        .map_err(|e| e.to_string());
    run_against(models, spec, params, &r)
}

/// Runs one trial against a reference made earlier (a sweep makes one per scene and physics
/// setting and shares it).
pub fn run_against(
    models: &Models,
    spec: &TrialSpec,
    params: &Params,
    reference: &SharedReference,
) -> Result<TrialOutcome> {
    params.validate().map_err(Error::Usage)?;
    let scene = models.scene(&spec.scene)?;
    let mut o = TrialOutcome {
        spec: spec.clone(),
        params: *params,
        grasp: scene.grasp.id(),
        trial: None,
        reference: reference.as_ref().ok().cloned(),
        robot_vf: None,
        human_vf: None,
        comparison: None,
        quality: None,
        status: Status::Ok,
        clock: None,
    };
    let fail = |o: &mut TrialOutcome, stage, reason: String| {
        o.status = Status::Failed { stage, reason };
    };
    let r = match reference {
        Ok(r) => r,
        Err(e) => {
            fail(
                &mut o,
                Stage::Reference,
                format!("human reference failed: {e}"),
            );
            return Ok(o);
        }
    };
    if spec.hand == HUMAN && !models.hands.contains_key(HUMAN) {
        // The human reference run as a trial of its own: nothing to compare it with.
        o.trial = Some(r.trial.clone());
        return Ok(o);
    }
    let hand = models.hand(&spec.hand)?;
    let hc = human_grasp_centre(Some(&models.human), scene.grasp);
    let t = match run_trial_timed(hand, scene, spec, hc, &params.sim, &params.controller) {
        Ok((t, clock)) => {
            o.clock = Some(clock);
            t
        }
        Err(e) => {
            fail(&mut o, Stage::Robot, e.to_string());
            return Ok(o);
        }
    };
    o.quality = Some(quality_of(&t.contact_set, scene, &params.sim));
    let vfs = (crate::vf::decompose(&t.contact_set), r.vf.as_ref());
    let blow_up = t.flags.blow_up;
    o.trial = Some(t);
    match vfs {
        (Ok(a), Ok(b)) => {
            o.comparison = Some(crate::vf::compare(&a, b));
            o.robot_vf = Some(a);
            o.human_vf = Some(b.clone());
            if blow_up {
                fail(
                    &mut o,
                    Stage::Physics,
                    "physics blow-up (non-finite state)".into(),
                );
            }
        }
        (Err(e), _) => fail(&mut o, Stage::Vf, format!("VF evaluation: {e}")),
        (_, Err(e)) => fail(&mut o, Stage::Vf, format!("VF evaluation: {e}")),
    }
    Ok(o)
}

/// The quality scores of a contact set (object frame) on `scene`'s object: torques about its
/// centre of mass, scaled by its largest radius about it; μ as the simulation combines the hand's
/// and the object's coefficients (Rapier's default rule, the average).
pub fn quality_of(
    set: &crate::vf::ContactSet,
    scene: &crate::model::Scene,
    sim: &crate::sim::SimParams,
) -> crate::quality::GraspQuality {
    let obj = &scene.object;
    let com = obj.com;
    let rho = obj.radius_about(com) as f64;
    let q = crate::quality::QualitySettings {
        mu: 0.5 * (sim.hand_friction as f64 + obj.props.friction as f64),
        ..Default::default()
    };
    crate::quality::grasp_quality(set, [com.x as f64, com.y as f64, com.z as f64], rho, q)
}

/// How deep the hand starts inside the object or a fixture at the start pose of `spec`, m
/// (nothing is simulated).
pub fn start_penetration(models: &Models, spec: &TrialSpec, params: &Params) -> Result<f32> {
    params.validate().map_err(Error::Usage)?;
    let scene = models.scene(&spec.scene)?;
    let hand = models.hand(&spec.hand)?;
    let hc = human_grasp_centre(Some(&models.human), scene.grasp);
    crate::execute::trial::start_penetration(hand, scene, spec, hc, &params.sim, &params.controller)
}

/// How deep the human hand starts inside the object or a fixture in the start pose of scene
/// `scene`'s human reference (the palm where the scene puts it, the open preshape), m (nothing
/// is simulated).
pub fn human_start_penetration(models: &Models, scene: &str, params: &Params) -> Result<f32> {
    params.validate().map_err(Error::Usage)?;
    crate::execute::trial::human_start_penetration(&models.human, models.scene(scene)?, &params.sim)
}

impl TrialOutcome {
    /// Human-readable summary: what the robot did, its contacts, and the VF errors.
    pub fn describe(&self) -> String {
        let Some(t) = &self.trial else {
            return match &self.status {
                Status::Failed { stage, reason } => {
                    format!("trial {}: failed ({stage:?}): {reason}\n", self.spec.id)
                }
                Status::Ok => format!("trial {}: no trial\n", self.spec.id),
            };
        };
        let mut s = crate::execute::trial::describe(t);
        if let Some(q) = &self.quality {
            s.push_str(&format!(
                "  grasp quality: Ferrari-Canny epsilon {:.4}{}, GWS volume {:.4e} ({} contacts)\n",
                q.epsilon,
                if q.force_closure {
                    " (force closure)"
                } else {
                    " (no force closure)"
                },
                q.volume,
                q.contacts
            ));
        }
        match (&self.robot_vf, &self.human_vf, &self.comparison) {
            (Some(a), Some(b), Some(c)) => {
                s.push_str(&format!("  robot VFs: {a}  human VFs: {b}  {c}"));
            }
            _ => {
                if let Status::Failed {
                    stage: Stage::Vf,
                    reason,
                } = &self.status
                {
                    s.push_str(&format!("  {reason}\n"));
                }
            }
        }
        // The class a sweep's tables count this trial in, said in words (a human reference
        // has no robot comparison and no class).
        if self.comparison.is_none() && matches!(self.status, Status::Ok) {
            return s;
        }
        let outcome = Outcome::of(self);
        s.push_str(&format!("  outcome: {outcome} ({})\n", outcome.meaning()));
        s
    }
}
