//! The convergence criterion, pure: what a trial came to at one setting (its class and VF
//! errors) and whether runs at several settings agree — shared by the convergence study
//! (`graspmap converge`) and the sweep's timestep check (`timestep_check`).

use crate::trial::TrialRecord;
use serde::Serialize;

/// Largest change of the VF position error a converged trial may show, mm.
pub const POSITION_TOL_MM: f64 = 3.0;
/// Largest change of the VF orientation error a converged trial may show, deg.
pub const ORIENTATION_TOL_DEG: f64 = 5.0;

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

/// Whether readings (one per setting) are converged — the same class everywhere and the VF
/// errors within tolerance — with the same-class test and the two spreads it judged.
pub(crate) fn verdict(readings: &[Reading]) -> (bool, bool, Option<f64>, Option<f64>) {
    let same_class = readings.iter().all(|r| r.class == readings[0].class);
    let pos: Vec<Option<f64>> = readings.iter().map(|r| r.position_mm).collect();
    let ori: Vec<Option<f64>> = readings.iter().map(|r| r.orientation_deg).collect();
    let (ps, os) = (spread(&pos), spread(&ori));
    let ok = same_class
        && ps.is_some_and(|p| p < POSITION_TOL_MM)
        && os.is_some_and(|o| o < ORIENTATION_TOL_DEG);
    (ok, same_class, ps, os)
}

pub(crate) fn spread(v: &[Option<f64>]) -> Option<f64> {
    let xs: Vec<f64> = v.iter().flatten().copied().collect();
    if !xs.is_empty() && xs.len() != v.len() {
        return None; // scored at some settings only: the class already differs
    }
    let lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    Some(if xs.is_empty() { 0.0 } else { hi - lo })
}

/// What `half`, the trial `main` re-run at half the timestep, came to, and whether `main`
/// survives it: the study's criterion over the two settings (same class, VF errors within
/// [`POSITION_TOL_MM`] / [`ORIENTATION_TOL_DEG`]). A failed run at either setting does not survive.
pub fn half_timestep(main: &TrialRecord, half: &TrialRecord) -> crate::trial::HalfTimestep {
    let both_ok = main.status.is_ok() && half.status.is_ok();
    crate::trial::HalfTimestep {
        outcome: half.outcome,
        fingers: half.fingers.clone(),
        vfs: (half.robot_vfs, half.human_vfs),
        position_error_mm: half.position_error_mm,
        orientation_error_deg: half.orientation_error_deg,
        survives: both_ok && verdict(&[Reading::of(main), Reading::of(half)]).0,
    }
}

/// Both settings of a checked trial in one phrase — `held f1+f2+f3+palm 2/2 23.5 mm / 31.1° at
/// dt, held f1+f2+f3+palm 2/2 30.5 mm / 30.2° at dt/2` — VF errors to `decimals` places.
pub fn both_settings(r: &TrialRecord, h: &crate::trial::HalfTimestep, decimals: usize) -> String {
    let err = |p: Option<f64>, o: Option<f64>| match (p, o) {
        (Some(p), Some(o)) => format!(" {p:.decimals$} mm / {o:.decimals$}°"),
        _ => String::new(),
    };
    format!(
        "{} {} {}/{}{} at dt, {} {} {}/{}{} at dt/2",
        r.outcome,
        r.fingers.join("+"),
        r.robot_vfs,
        r.human_vfs,
        err(r.position_error_mm, r.orientation_error_deg),
        h.outcome,
        h.fingers.join("+"),
        h.vfs.0,
        h.vfs.1,
        err(h.position_error_mm, h.orientation_error_deg)
    )
}
