//! The convergence study (SPEC §3: "a result counts only if it survives halving the
//! timestep"): every trial of a sweep at its parameters, at half and a quarter of the timestep,
//! and with twice the solver iterations. A trial is converged when its outcome class — the
//! outcome (held, dropped, missed, …), the set of real fingers in contact and the robot/human VF
//! counts — is the same at every setting and its VF errors move less than 3 mm / 5°.
//!
//! A fifth run, at the timestep changed by one part in a million ([`probe`]), tells knife edges
//! apart: a trial whose class or VF errors change under that change is decided by rounding, not
//! by the physics, and no finer timestep settles it (its outcome is a coin toss weighted by the
//! physics; a set of such perturbed runs would give its odds).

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

/// Relative change of the timestep in the knife-edge probe.
pub const KNIFE_EDGE_REL_DT: f32 = 1e-6;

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

/// The knife-edge probe: the given parameters with the timestep larger by
/// [`KNIFE_EDGE_REL_DT`] (a few ulps of an `f32` dt: physically nothing, numerically another
/// run).
pub fn probe(base: Params) -> Setting {
    let mut p = base;
    p.sim.dt *= 1.0 + KNIFE_EDGE_REL_DT;
    Setting {
        label: format!("dt×(1+{KNIFE_EDGE_REL_DT:e})"),
        params: p,
    }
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
    /// Class and VF errors at the [`probe`] setting.
    pub probe: Reading,
    /// The probe changed the class, or moved a VF error by the tolerance or more, against the
    /// defaults: the trial sits on a knife edge.
    pub knife_edge: bool,
}

/// What one run of a trial came to: its class and VF errors (mm, deg).
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Reading {
    /// Outcome, fingers, VF counts.
    pub class: Class,
    /// VF position error, mm.
    pub position_mm: Option<f64>,
    /// VF orientation error, deg.
    pub orientation_deg: Option<f64>,
}

impl Reading {
    /// The reading of a trial record.
    pub fn of(r: &TrialRecord) -> Reading {
        Reading {
            class: Class {
                outcome: r.outcome.to_string(),
                fingers: r.fingers.clone(),
                vfs: (r.robot_vfs, r.human_vfs),
            },
            position_mm: r.position_error_mm,
            orientation_deg: r.orientation_error_deg,
        }
    }
}

/// One trial's row from its readings at the study's settings (the defaults first) and at the
/// probe.
pub fn row(id: &str, readings: &[Reading], probe: &Reading) -> Row {
    let classes: Vec<Class> = readings.iter().map(|r| r.class.clone()).collect();
    let position_mm: Vec<Option<f64>> = readings.iter().map(|r| r.position_mm).collect();
    let orientation_deg: Vec<Option<f64>> = readings.iter().map(|r| r.orientation_deg).collect();
    let same_class = classes.iter().all(|c| *c == classes[0]);
    let (ps, os) = (spread(&position_mm), spread(&orientation_deg));
    let converged = same_class
        && ps.is_some_and(|p| p < POSITION_TOL_MM)
        && os.is_some_and(|o| o < ORIENTATION_TOL_DEG);
    let d = &readings[0];
    let moved = |a: Option<f64>, b: Option<f64>, tol: f64| match (a, b) {
        (Some(a), Some(b)) => (a - b).abs() >= tol,
        (None, None) => false,
        _ => true,
    };
    let knife_edge = probe.class != d.class
        || moved(probe.position_mm, d.position_mm, POSITION_TOL_MM)
        || moved(
            probe.orientation_deg,
            d.orientation_deg,
            ORIENTATION_TOL_DEG,
        );
    Row {
        id: id.to_string(),
        classes,
        position_mm,
        orientation_deg,
        same_class,
        position_spread_mm: ps.unwrap_or(f64::NAN),
        orientation_spread_deg: os.unwrap_or(f64::NAN),
        converged,
        probe: probe.clone(),
        knife_edge,
    }
}

/// The study's result.
#[derive(Clone, Debug, Serialize)]
pub struct Study {
    /// Setting labels.
    pub settings: Vec<String>,
    /// The probe's label.
    pub probe: String,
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
    // Each trial's own settings (a grid may vary dt), the probe last; the labels are the same
    // for all.
    let per_trial: Vec<Vec<Setting>> = trials
        .iter()
        .map(|t| {
            spec.params_for(t).map_err(Error::Usage).map(|p| {
                let mut s = settings(p);
                s.push(probe(p));
                s
            })
        })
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
    let probe_set = sets.pop().expect("the probe ran");
    let rows = trials
        .iter()
        .enumerate()
        .map(|(i, t)| {
            let readings: Vec<Reading> = sets.iter().map(|(_, r)| Reading::of(&r[i])).collect();
            row(&t.id, &readings, &Reading::of(&probe_set.1[i]))
        })
        .collect();
    Ok(Study {
        settings: sets.iter().map(|(l, _)| l.clone()).collect(),
        probe: probe_set.0,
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

    /// Knife edges (the probe changed the class or a VF error), of all; and of those, how many
    /// the criterion counted converged.
    pub fn knife_edges(&self) -> (usize, usize) {
        let k = self.rows.iter().filter(|r| r.knife_edge);
        (k.clone().count(), k.filter(|r| r.converged).count())
    }

    /// The table as Markdown: one row per trial, its class at each setting and at the probe,
    /// the spreads, converged, knife edge.
    pub fn markdown(&self) -> String {
        let mut s = String::new();
        let (c, n) = self.converged();
        let same = self.rows.iter().filter(|r| r.same_class).count();
        let (k, kc) = self.knife_edges();
        let _ = writeln!(
            s,
            "Convergence: {c} of {n} trials converged (same outcome, fingers in contact and VF counts at {}, and VF errors within {POSITION_TOL_MM} mm / {ORIENTATION_TOL_DEG}°); {same} of {n} keep their class. Knife edges: {k} of {n} change their class or a VF error by the tolerance at {} (the timestep changed by one part in 10⁶), {kc} of them among the converged.\n",
            self.settings.join(", "),
            self.probe
        );
        let cell = |c: &Class, e: Option<f64>| {
            let e = e.map(|p| format!(" {p:.1} mm")).unwrap_or_default();
            format!(
                " {} {} {}/{}{e} |",
                c.outcome,
                c.fingers.join("+"),
                c.vfs.0,
                c.vfs.1
            )
        };
        let _ = write!(s, "| trial |");
        for l in &self.settings {
            let _ = write!(s, " {l} |");
        }
        let _ = writeln!(
            s,
            " Δpos mm | Δori deg | converged | {} | knife edge |",
            self.probe
        );
        let _ = writeln!(
            s,
            "|---|{}---|---|---|---|---|",
            "---|".repeat(self.settings.len())
        );
        for r in &self.rows {
            let _ = write!(s, "| {} |", r.id);
            for (k, c) in r.classes.iter().enumerate() {
                s += &cell(c, r.position_mm[k]);
            }
            let f = |x: f64| {
                if x.is_nan() {
                    "–".to_string()
                } else {
                    format!("{x:.1}")
                }
            };
            let _ = write!(
                s,
                " {} | {} | {} |",
                f(r.position_spread_mm),
                f(r.orientation_spread_deg),
                if r.converged { "yes" } else { "**no**" }
            );
            s += &cell(&r.probe.class, r.probe.position_mm);
            let _ = writeln!(s, " {} |", if r.knife_edge { "**yes**" } else { "no" });
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::{row, spread, Class, Reading};

    fn reading(outcome: &str, fingers: &[&str], pos: Option<f64>, ori: Option<f64>) -> Reading {
        Reading {
            class: Class {
                outcome: outcome.into(),
                fingers: fingers.iter().map(|f| f.to_string()).collect(),
                vfs: (2, 2),
            },
            position_mm: pos,
            orientation_deg: ori,
        }
    }

    #[test]
    fn a_knife_edge_is_a_class_or_error_change_under_the_probe_converged_or_not() {
        let held = |p, o| reading("held", &["f1", "f2"], Some(p), Some(o));
        let four = [
            held(10.0, 20.0),
            held(10.5, 21.0),
            held(11.0, 20.5),
            held(10.2, 22.0),
        ];
        // Converged and steady under the probe.
        let r = row("t", &four, &held(10.4, 21.0));
        assert!(r.converged && !r.knife_edge);
        // Converged, but a finger drops out at the probe: a knife edge all the same.
        let r = row(
            "t",
            &four,
            &reading("held", &["f1"], Some(10.0), Some(20.0)),
        );
        assert!(r.converged && r.knife_edge);
        // The probe moves the orientation error by the tolerance: knife edge.
        assert!(row("t", &four, &held(10.0, 25.0)).knife_edge);
        assert!(!row("t", &four, &held(12.9, 24.9)).knife_edge);
        // Scored at the defaults, not at the probe.
        assert!(row("t", &four, &reading("held", &["f1", "f2"], None, None)).knife_edge);
        // Not converged (dt/4 drops) and steady under the probe: a resolution problem, not an edge.
        let mut moved = four.clone();
        moved[2] = reading("dropped", &["f1", "f2"], Some(11.0), Some(20.5));
        let r = row("t", &moved, &held(10.1, 20.1));
        assert!(!r.converged && !r.same_class && !r.knife_edge);
    }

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
