//! The convergence study (SPEC §3: "a result counts only if it survives halving the
//! timestep"): every trial of a sweep at its parameters, at half and a quarter of the timestep,
//! and with twice the solver iterations. A trial is converged when its outcome class — the
//! outcome (held, dropped, missed, …), the set of real fingers in contact and the robot/human VF
//! counts — is the same at every setting and its VF errors move less than 3 mm / 5°.

use super::spec::SweepSpec;
use crate::error::{Error, Result};
use crate::execute::TrialSpec;
use crate::model::Models;
use crate::trial::{Params, TrialRecord};
use serde::Serialize;
use std::fmt::Write;

/// Largest change of the VF position error a converged trial may show, mm.
pub const POSITION_TOL_MM: f64 = 3.0;
/// Largest change of the VF orientation error a converged trial may show, deg.
pub const ORIENTATION_TOL_DEG: f64 = 5.0;

/// One setting of the study.
#[derive(Clone, Debug, Serialize)]
pub struct Setting {
    /// Label, e.g. `dt/2`.
    pub label: String,
    /// The parameters.
    pub params: Params,
}

/// The settings: the given parameters, dt/2, dt/4, and 2× solver iterations.
pub fn settings(base: Params) -> Vec<Setting> {
    let mut half = base;
    half.sim.dt /= 2.0;
    let mut quarter = base;
    quarter.sim.dt /= 4.0;
    let mut iters = base;
    iters.sim.solver_iterations *= 2;
    vec![
        Setting {
            label: "defaults".into(),
            params: base,
        },
        Setting {
            label: "dt/2".into(),
            params: half,
        },
        Setting {
            label: "dt/4".into(),
            params: quarter,
        },
        Setting {
            label: "2x iterations".into(),
            params: iters,
        },
    ]
}

/// What a trial came to at one setting: the class that must not change, and the errors.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Class {
    /// Outcome (held, dropped, missed, …).
    pub outcome: String,
    /// Real fingers in contact at the end of closing.
    pub fingers: Vec<String>,
    /// Robot / human VF counts.
    pub vfs: (usize, usize),
}

/// One trial across the settings.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// Trial id.
    pub id: String,
    /// Class per setting (setting order).
    pub classes: Vec<Class>,
    /// VF position error per setting, mm.
    pub position_mm: Vec<Option<f64>>,
    /// VF orientation error per setting, deg.
    pub orientation_deg: Vec<Option<f64>>,
    /// Same class everywhere.
    pub same_class: bool,
    /// Largest change of the position error, mm (0 when never scored).
    pub position_spread_mm: f64,
    /// Largest change of the orientation error, deg.
    pub orientation_spread_deg: f64,
    /// Same class and errors within tolerance.
    pub converged: bool,
}

/// The study's result.
#[derive(Clone, Debug, Serialize)]
pub struct Study {
    /// Setting labels.
    pub settings: Vec<String>,
    /// One row per trial, in the sweep's order.
    pub rows: Vec<Row>,
}

fn spread(v: &[Option<f64>]) -> Option<f64> {
    let xs: Vec<f64> = v.iter().flatten().copied().collect();
    if !xs.is_empty() && xs.len() != v.len() {
        return None; // scored at some settings only: the class already differs
    }
    let lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    Some(if xs.is_empty() { 0.0 } else { hi - lo })
}

/// Runs every trial of `spec` at every setting (through the one trial door, in parallel).
pub fn study(models: &Models, spec: &SweepSpec) -> Result<Study> {
    let trials = spec.trials();
    if trials.is_empty() {
        return Err(Error::Usage("the sweep has no trials".into()));
    }
    // Each trial's own settings (a grid may vary dt); the labels are the same for all.
    let per_trial: Vec<Vec<Setting>> = trials
        .iter()
        .map(|t| spec.params_for(t).map(settings).map_err(Error::Usage))
        .collect::<Result<_>>()?;
    let mut sets: Vec<(String, Vec<TrialRecord>)> = Vec::new();
    for k in 0..per_trial[0].len() {
        let jobs: Vec<(TrialSpec, Params)> = trials
            .iter()
            .zip(&per_trial)
            .map(|(t, s)| (t.clone(), s[k].params))
            .collect();
        let outcomes = super::run::run_trials(models, &jobs)?;
        let records = outcomes.iter().map(|o| TrialRecord::of(o, "")).collect();
        sets.push((per_trial[0][k].label.clone(), records));
    }
    let rows = trials
        .iter()
        .enumerate()
        .map(|(i, t)| {
            let recs: Vec<&TrialRecord> = sets.iter().map(|(_, r)| &r[i]).collect();
            let classes: Vec<Class> = recs
                .iter()
                .map(|r| Class {
                    outcome: r.outcome.to_string(),
                    fingers: r.fingers.clone(),
                    vfs: (r.robot_vfs, r.human_vfs),
                })
                .collect();
            let position_mm: Vec<Option<f64>> = recs.iter().map(|r| r.position_error_mm).collect();
            let orientation_deg: Vec<Option<f64>> =
                recs.iter().map(|r| r.orientation_error_deg).collect();
            let same_class = classes.iter().all(|c| *c == classes[0]);
            let (ps, os) = (spread(&position_mm), spread(&orientation_deg));
            let converged = same_class
                && ps.is_some_and(|p| p < POSITION_TOL_MM)
                && os.is_some_and(|o| o < ORIENTATION_TOL_DEG);
            Row {
                id: t.id.clone(),
                classes,
                position_mm,
                orientation_deg,
                same_class,
                position_spread_mm: ps.unwrap_or(f64::NAN),
                orientation_spread_deg: os.unwrap_or(f64::NAN),
                converged,
            }
        })
        .collect();
    Ok(Study {
        settings: sets.iter().map(|(l, _)| l.clone()).collect(),
        rows,
    })
}

impl Study {
    /// Trials converged, of all.
    pub fn converged(&self) -> (usize, usize) {
        (
            self.rows.iter().filter(|r| r.converged).count(),
            self.rows.len(),
        )
    }

    /// The table as Markdown: one row per trial, its class at each setting, the spreads.
    pub fn markdown(&self) -> String {
        let mut s = String::new();
        let (c, n) = self.converged();
        let same = self.rows.iter().filter(|r| r.same_class).count();
        let _ = writeln!(
            s,
            "Convergence: {c} of {n} trials converged (same outcome, fingers in contact and VF counts at {}, and VF errors within {POSITION_TOL_MM} mm / {ORIENTATION_TOL_DEG}°); {same} of {n} keep their class.\n",
            self.settings.join(", ")
        );
        let _ = write!(s, "| trial |");
        for l in &self.settings {
            let _ = write!(s, " {l} |");
        }
        let _ = writeln!(s, " Δpos mm | Δori deg | converged |");
        let _ = writeln!(s, "|---|{}---|---|---|", "---|".repeat(self.settings.len()));
        for r in &self.rows {
            let _ = write!(s, "| {} |", r.id);
            for (k, c) in r.classes.iter().enumerate() {
                let e = r.position_mm[k]
                    .map(|p| format!(" {p:.1} mm"))
                    .unwrap_or_default();
                let _ = write!(
                    s,
                    " {} {} {}/{}{e} |",
                    c.outcome,
                    c.fingers.join("+"),
                    c.vfs.0,
                    c.vfs.1
                );
            }
            let f = |x: f64| {
                if x.is_nan() {
                    "–".to_string()
                } else {
                    format!("{x:.1}")
                }
            };
            let _ = writeln!(
                s,
                " {} | {} | {} |",
                f(r.position_spread_mm),
                f(r.orientation_spread_deg),
                if r.converged { "yes" } else { "**no**" }
            );
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::spread;

    #[test]
    fn a_trial_never_scored_has_no_spread_and_one_scored_at_some_settings_only_has_none() {
        // Missed at every setting: the class decides alone (nothing moved).
        assert_eq!(spread(&[None, None, None, None]), Some(0.0));
        // Scored at some settings only: undefined (the class differs anyway).
        assert_eq!(spread(&[Some(1.0), None, Some(2.0), Some(1.5)]), None);
        assert_eq!(
            spread(&[Some(1.0), Some(4.0), Some(2.0), Some(1.5)]),
            Some(3.0)
        );
    }
}
