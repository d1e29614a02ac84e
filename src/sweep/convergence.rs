//! The convergence study (SPEC §3: "a result counts only if it survives halving the
//! timestep"): every trial of a sweep at its parameters, at half and a quarter of the timestep,
//! and with twice the solver iterations. A trial is converged when its outcome class — the
//! outcome (held, dropped, missed, …), the set of real fingers in contact and the robot/human VF
//! counts — is the same at every setting and its VF errors move less than 3 mm / 5°.
//!
//! The human reference a trial is scored against is re-made at every setting, so a trial's VF
//! errors move with the robot's physics and with the reference's. Each trial is also scored
//! against the reference made at the defaults ([`Row::robot_converged`]: the robot's physics
//! alone, the reference held as fixed data, as the paper's photo-tagged contacts are), and each
//! reference is judged on its own ([`ReferenceRow`]), so that a verdict says where a change
//! came from.
//!
//! A fifth run, at the timestep changed by one part in a million ([`probe`]), tells knife edges
//! apart: a trial whose class or VF errors change under that change is decided by rounding, not
//! by the physics, and no finer timestep settles it (its outcome is a coin toss weighted by the
//! physics; a set of such perturbed runs would give its odds).
//!
//! Such a set is an ensemble (a sweep's `repeats` with `repeat_jitter`), and [`Group`] judges
//! it: a condition's ensemble, or every trial of one hand × scene (what a report row averages),
//! agrees across the settings when its held and scored counts stay within binomial noise
//! ([`count_tolerance`]) and its mean VF errors within 3 mm / 5°.

use super::criterion::verdict;
pub use super::criterion::{Class, Reading, ORIENTATION_TOL_DEG, POSITION_TOL_MM};
use super::spec::SweepSpec;
use crate::error::{Error, Result};
use crate::execute::TrialSpec;
use crate::model::Models;
use crate::trial::{Params, Reference, TrialOutcome, TrialRecord};
use serde::{Deserialize, Serialize};
use std::fmt::Write;
use std::sync::Arc;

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
    let half = base.at_half_timestep();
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
    /// VF position error per setting against the human reference made at the defaults, mm.
    pub fixed_reference_position_mm: Vec<Option<f64>>,
    /// VF orientation error per setting against the defaults' reference, deg.
    pub fixed_reference_orientation_deg: Vec<Option<f64>>,
    /// Converged when every setting is scored against the defaults' reference: the same
    /// criterion with the reference held fixed, so only the robot's physics moves.
    pub robot_converged: bool,
    /// Class and VF errors at the [`probe`] setting.
    pub probe: Reading,
    /// The probe changed the class, or moved a VF error by the tolerance or more, against the
    /// defaults: the trial sits on a knife edge.
    pub knife_edge: bool,
}

/// What moved in a trial that did not converge (docs/convergence.md, "At a glance").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Failure {
    /// The same class at every setting; a VF error moved by the tolerance or more.
    VfErrors,
    /// The same outcome at every setting; the fingers in contact or the VF counts changed.
    Contacts,
    /// The outcome changed.
    Outcome,
}

impl Row {
    /// What moved, for a trial that did not converge; `None` for one that did.
    pub fn failure(&self) -> Option<Failure> {
        if self.converged {
            None
        } else if self.same_class {
            Some(Failure::VfErrors)
        } else if self
            .classes
            .iter()
            .all(|c| c.outcome == self.classes[0].outcome)
        {
            Some(Failure::Contacts)
        } else {
            Some(Failure::Outcome)
        }
    }
}

/// One trial's row from its readings at the study's settings (the defaults first) and at the
/// probe.
pub fn row(id: &str, readings: &[Reading], probe: &Reading) -> Row {
    row_with_fixed_reference(id, readings, readings, probe)
}

/// [`row`], with the trial's readings scored against the human reference made at the defaults
/// too (`fixed`, setting order; `fixed[0]` is `readings[0]`).
pub fn row_with_fixed_reference(
    id: &str,
    readings: &[Reading],
    fixed: &[Reading],
    probe: &Reading,
) -> Row {
    let classes: Vec<Class> = readings.iter().map(|r| r.class.clone()).collect();
    let position_mm: Vec<Option<f64>> = readings.iter().map(|r| r.position_mm).collect();
    let orientation_deg: Vec<Option<f64>> = readings.iter().map(|r| r.orientation_deg).collect();
    let (converged, same_class, ps, os) = verdict(readings);
    let robot_converged = verdict(fixed).0;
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
        fixed_reference_position_mm: fixed.iter().map(|r| r.position_mm).collect(),
        fixed_reference_orientation_deg: fixed.iter().map(|r| r.orientation_deg).collect(),
        robot_converged,
        probe: probe.clone(),
        knife_edge,
    }
}

/// One scene's human reference across the settings, compared with the reference made at the
/// defaults (the first setting).
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ReferenceRow {
    /// Scene.
    pub scene: String,
    /// Real fingers in contact, per setting.
    pub fingers: Vec<Vec<String>>,
    /// VF count per setting (`None`: no reference or no decomposition).
    pub vfs: Vec<Option<usize>>,
    /// Mean distance of its VFs to the defaults' reference's matched VFs, per setting, mm.
    pub position_mm: Vec<Option<f64>>,
    /// Mean angle between them, per setting, deg.
    pub orientation_deg: Vec<Option<f64>>,
    /// Same fingers and VF count at every setting, and its VFs within 3 mm / 5° of the
    /// defaults' reference.
    pub converged: bool,
}

/// A scene's reference row from its reference at each setting (the defaults first).
pub fn reference_row(scene: &str, refs: &[Option<&Reference>]) -> ReferenceRow {
    fn vf<'a>(r: &Option<&'a Reference>) -> Option<&'a crate::vf::VfDecomposition> {
        r.and_then(|r| r.vf.as_ref().ok())
    }
    let base = vf(&refs[0]);
    let fingers: Vec<Vec<String>> = refs
        .iter()
        .map(|r| r.map(|r| r.trial.fingers_in_contact()).unwrap_or_default())
        .collect();
    let vfs: Vec<Option<usize>> = refs.iter().map(|r| vf(r).map(|d| d.vfs.len())).collect();
    let cmp: Vec<Option<crate::vf::VfComparison>> = refs
        .iter()
        .map(|r| Some(crate::vf::compare(vf(r)?, base?)))
        .collect();
    let position_mm: Vec<Option<f64>> = cmp
        .iter()
        .map(|c| c.as_ref().and_then(|c| c.position_error_mm))
        .collect();
    let orientation_deg: Vec<Option<f64>> = cmp
        .iter()
        .map(|c| c.as_ref().and_then(|c| c.orientation_error_deg))
        .collect();
    let converged = vfs[0].is_some()
        && fingers.iter().all(|f| *f == fingers[0])
        && vfs.iter().all(|v| *v == vfs[0])
        && position_mm
            .iter()
            .all(|p| p.is_some_and(|p| p < POSITION_TOL_MM))
        && orientation_deg
            .iter()
            .all(|o| o.is_some_and(|o| o < ORIENTATION_TOL_DEG));
    ReferenceRow {
        scene: scene.to_string(),
        fingers,
        vfs,
        position_mm,
        orientation_deg,
        converged,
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
    /// One row per scene: its human reference across the settings.
    pub references: Vec<ReferenceRow>,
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
    let n_settings = per_trial[0].len() - 1; // the probe is last
    let mut sets: Vec<(String, Vec<TrialRecord>)> = Vec::new();
    // Per setting: each trial scored against the defaults' reference; each trial's reference.
    let mut fixed: Vec<Vec<Reading>> = Vec::new();
    let mut refs: Vec<Vec<Option<Arc<Reference>>>> = Vec::new();
    for k in 0..=n_settings {
        let jobs: Vec<(TrialSpec, Params)> = trials
            .iter()
            .zip(&per_trial)
            .map(|(t, s)| (t.clone(), s[k].params))
            .collect();
        let outcomes = super::run::run_trials(models, &jobs)?;
        let records: Vec<TrialRecord> = outcomes.iter().map(|o| TrialRecord::of(o, "")).collect();
        if k < n_settings {
            let these: Vec<Option<Arc<Reference>>> =
                outcomes.iter().map(|o| o.reference.clone()).collect();
            let base = refs.first().unwrap_or(&these);
            fixed.push(
                outcomes
                    .iter()
                    .zip(&records)
                    .zip(base)
                    .map(|((o, r), b)| rescored(o, r, b.as_deref()))
                    .collect(),
            );
            refs.push(these);
        }
        sets.push((per_trial[0][k].label.clone(), records));
    }
    let probe_set = sets.pop().expect("the probe ran");
    let rows = trials
        .iter()
        .enumerate()
        .map(|(i, t)| {
            let readings: Vec<Reading> = sets.iter().map(|(_, r)| Reading::of(&r[i])).collect();
            let fixed: Vec<Reading> = fixed.iter().map(|f| f[i].clone()).collect();
            row_with_fixed_reference(&t.id, &readings, &fixed, &Reading::of(&probe_set.1[i]))
        })
        .collect();
    // One reference row per scene, from its first trial (every trial of a scene shares one
    // reference per setting).
    let mut references = Vec::new();
    let mut seen: Vec<&str> = Vec::new();
    for (i, t) in trials.iter().enumerate() {
        if seen.contains(&t.scene.as_str()) {
            continue;
        }
        seen.push(&t.scene);
        let per_setting: Vec<Option<&Reference>> = refs.iter().map(|r| r[i].as_deref()).collect();
        references.push(reference_row(&t.scene, &per_setting));
    }
    Ok(Study {
        settings: sets.iter().map(|(l, _)| l.clone()).collect(),
        probe: probe_set.0,
        rows,
        references,
    })
}

/// A trial's reading with its robot VFs scored against `base` (the reference made at the
/// defaults) instead of its own setting's reference; unchanged when either has no VFs.
fn rescored(o: &TrialOutcome, r: &TrialRecord, base: Option<&Reference>) -> Reading {
    let mut reading = Reading::of(r);
    if let (Some(robot), Some(Ok(human))) = (&o.robot_vf, base.map(|b| &b.vf)) {
        let c = crate::vf::compare(robot, human);
        reading.class.vfs.1 = c.human_vfs;
        reading.position_mm = c.position_error_mm;
        reading.orientation_deg = c.orientation_error_deg;
    }
    reading
}

/// A group of trials across the settings, judged by what its runs come to together: the
/// repeats of one condition (an ensemble, `repeat_jitter`) or every trial of one hand × scene.
/// A chaotic grasp can change its class between single runs at any resolution (a knife edge);
/// what a sweep's tables report — how often it holds, how far off on average — is converged when
/// those rates and means do not move with the resolution.
#[derive(Clone, Debug, Serialize)]
pub struct Group {
    /// The condition (trial id without its repeat) or `hand/scene`.
    pub key: String,
    /// Trials in the group.
    pub runs: usize,
    /// Trials held, per setting.
    pub held: Vec<usize>,
    /// Trials scored (a VF error: the hand touched), per setting.
    pub scored: Vec<usize>,
    /// Mean VF position error of the scored trials, per setting, mm.
    pub mean_position_mm: Vec<Option<f64>>,
    /// Mean VF orientation error of the scored trials, per setting, deg.
    pub mean_orientation_deg: Vec<Option<f64>>,
    /// Held and scored counts within [`count_tolerance`] of the defaults' at every setting, and
    /// the means within 3 mm / 5° of the defaults' (or scored at no setting).
    pub agrees: bool,
    /// What moved when it does not agree: `held`, `scored`, `position`, `orientation`.
    pub moved: Vec<&'static str>,
}

/// How far a count of `n` trials may move between two settings and still agree: two standard
/// deviations of the difference of two independent binomial counts at their pooled rate, at
/// least one trial. In a group of 10, held 10 and 9 agree (tolerance 1.9), 10 and 6 do not
/// (3.6); 5 and 9 agree (4.1: ten runs cannot tell 50 % from 90 % apart, which is why the
/// table gives n).
pub fn count_tolerance(a: usize, b: usize, n: usize) -> f64 {
    if n == 0 {
        return 0.0;
    }
    let p = (a + b) as f64 / (2 * n) as f64;
    (2.0 * (2.0 * n as f64 * p * (1.0 - p)).sqrt()).max(1.0)
}

fn group_of(key: String, rows: &[&Row]) -> Group {
    let settings = rows[0].classes.len();
    let runs = rows.len();
    let mut held = vec![0; settings];
    let mut scored = vec![0; settings];
    let mut mean_position_mm = vec![None; settings];
    let mut mean_orientation_deg = vec![None; settings];
    for k in 0..settings {
        held[k] = rows
            .iter()
            .filter(|r| r.classes[k].outcome == "held")
            .count();
        let pos: Vec<f64> = rows.iter().filter_map(|r| r.position_mm[k]).collect();
        let ori: Vec<f64> = rows.iter().filter_map(|r| r.orientation_deg[k]).collect();
        scored[k] = pos.len();
        let mean = |v: &[f64]| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
        mean_position_mm[k] = mean(&pos);
        mean_orientation_deg[k] = mean(&ori);
    }
    let counts_agree = |c: &[usize]| {
        c.iter()
            .all(|&x| (x as f64 - c[0] as f64).abs() <= count_tolerance(x, c[0], runs))
    };
    let means_agree = |m: &[Option<f64>], tol: f64| {
        m.iter().all(|x| match (x, m[0]) {
            (Some(a), Some(b)) => (a - b).abs() < tol,
            // Scored at neither, or at one setting only: then the scored counts differ by every
            // trial scored, which the count test judges.
            _ => true,
        })
    };
    let moved: Vec<&'static str> = [
        ("held", counts_agree(&held)),
        ("scored", counts_agree(&scored)),
        ("position", means_agree(&mean_position_mm, POSITION_TOL_MM)),
        (
            "orientation",
            means_agree(&mean_orientation_deg, ORIENTATION_TOL_DEG),
        ),
    ]
    .into_iter()
    .filter(|(_, ok)| !ok)
    .map(|(w, _)| w)
    .collect();
    let agrees = moved.is_empty();
    Group {
        key,
        runs,
        held,
        scored,
        mean_position_mm,
        mean_orientation_deg,
        agrees,
        moved,
    }
}

/// The condition of a trial id: the id without its `/rN` repeat.
fn condition_of(id: &str) -> String {
    match id.rsplit_once('/') {
        Some((c, r)) if r.starts_with('r') && r[1..].parse::<u32>().is_ok() => c.to_string(),
        _ => id.to_string(),
    }
}

/// `hand/scene` of a trial id.
fn hand_scene_of(id: &str) -> String {
    id.splitn(3, '/').take(2).collect::<Vec<_>>().join("/")
}

impl Study {
    /// The rows grouped by `key` of their ids, in order of first appearance.
    pub fn groups(&self, key: impl Fn(&str) -> String) -> Vec<Group> {
        let mut keys: Vec<String> = Vec::new();
        let mut members: Vec<Vec<&Row>> = Vec::new();
        for r in &self.rows {
            let k = key(&r.id);
            match keys.iter().position(|x| *x == k) {
                Some(i) => members[i].push(r),
                None => {
                    keys.push(k);
                    members.push(vec![r]);
                }
            }
        }
        keys.into_iter()
            .zip(&members)
            .map(|(k, m)| group_of(k, m))
            .collect()
    }

    /// Ensembles: the repeats of each condition together (empty when no condition repeats).
    pub fn ensembles(&self) -> Vec<Group> {
        let g = self.groups(condition_of);
        if g.iter().all(|g| g.runs < 2) {
            return Vec::new();
        }
        g
    }

    /// Every trial of one hand × scene together: what a sweep's table row reports.
    pub fn hand_scenes(&self) -> Vec<Group> {
        self.groups(hand_scene_of)
    }

    /// Trials converged, of all.
    pub fn converged(&self) -> (usize, usize) {
        (
            self.rows.iter().filter(|r| r.converged).count(),
            self.rows.len(),
        )
    }

    /// Trials converged against the human reference made at the defaults, of all.
    pub fn robot_converged(&self) -> (usize, usize) {
        (
            self.rows.iter().filter(|r| r.robot_converged).count(),
            self.rows.len(),
        )
    }

    /// Scenes whose human reference converged, of all.
    pub fn references_converged(&self) -> (usize, usize) {
        (
            self.references.iter().filter(|r| r.converged).count(),
            self.references.len(),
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
        if c < n {
            let count = |f: Failure| self.rows.iter().filter(|r| r.failure() == Some(f)).count();
            // Verbs agree with the count: "1 keeps its class", "2 keep their class".
            let says = |k: usize, one: &str, many: &str| {
                format!("{k} {}", if k == 1 { one } else { many })
            };
            let _ = writeln!(
                s,
                "Of the {}, {} (a VF error moves by the tolerance or more), {}, {}.\n",
                says(n - c, "that does not converge", "that do not converge"),
                says(
                    count(Failure::VfErrors),
                    "keeps its class",
                    "keep their class"
                ),
                says(
                    count(Failure::Contacts),
                    "keeps its outcome but changes the fingers in contact or the VF counts",
                    "keep their outcome but change the fingers in contact or the VF counts"
                ),
                says(
                    count(Failure::Outcome),
                    "changes its outcome",
                    "change their outcome"
                )
            );
        }
        let (rc, _) = self.robot_converged();
        let (hc, hn) = self.references_converged();
        let _ = writeln!(
            s,
            "Each trial is scored against the human reference re-made at each setting. Scored against the reference made at the defaults at every setting (the reference held fixed, so only the robot's physics moves: column \"robot alone\"), {rc} of {n} converge; the references themselves converge in {hc} of {hn} scenes (table below the trials).\n"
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
            " Δpos mm | Δori deg | converged | robot alone | {} | knife edge |",
            self.probe
        );
        let _ = writeln!(
            s,
            "|---|{}---|---|---|---|---|---|",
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
            let _ = write!(s, " {} |", if r.robot_converged { "yes" } else { "**no**" });
            s += &cell(&r.probe.class, r.probe.position_mm);
            let _ = writeln!(s, " {} |", if r.knife_edge { "**yes**" } else { "no" });
        }
        self.reference_table(&mut s);
        let ens = self.ensembles();
        if !ens.is_empty() {
            let a = ens.iter().filter(|g| g.agrees).count();
            let _ = writeln!(
                s,
                "\nEnsembles: the repeats of each condition together. {a} of {} conditions agree at every setting (held and scored counts within two standard deviations of a binomial difference, at least 1; mean VF errors within {POSITION_TOL_MM} mm / {ORIENTATION_TOL_DEG}°).\n",
                ens.len()
            );
            self.group_table(&mut s, "condition", &ens);
        }
        let hs = self.hand_scenes();
        if hs.len() == ens.len() {
            return s; // one condition per hand × scene: the same table again
        }
        let a = hs.iter().filter(|g| g.agrees).count();
        let _ = writeln!(
            s,
            "\nBy hand × scene: every trial of one hand and scene together, as a sweep's report row counts them. {a} of {} agree at every setting (same test).\n",
            hs.len()
        );
        self.group_table(&mut s, "hand / scene", &hs);
        s
    }

    fn reference_table(&self, s: &mut String) {
        if self.references.is_empty() {
            return;
        }
        let _ = writeln!(
            s,
            "\nHuman references: each scene's reference re-made at every setting and compared with the one made at the defaults (fingers in contact, VF count, mean distance / angle of its VFs to the defaults' matched VFs). Converged: same fingers and VF count everywhere, within {POSITION_TOL_MM} mm / {ORIENTATION_TOL_DEG}°.\n"
        );
        let _ = write!(s, "| scene |");
        for l in &self.settings {
            let _ = write!(s, " {l} |");
        }
        let _ = writeln!(s, " converged |");
        let _ = writeln!(s, "|---|{}---|", "---|".repeat(self.settings.len()));
        for r in &self.references {
            let _ = write!(s, "| {} |", r.scene);
            for k in 0..r.fingers.len() {
                let vfs = r.vfs[k].map_or("–".to_string(), |v| v.to_string());
                let d = match (r.position_mm[k], r.orientation_deg[k]) {
                    (Some(p), Some(o)) => format!(", {p:.1} mm / {o:.1}°"),
                    _ => String::new(),
                };
                let _ = write!(s, " {} {vfs} VFs{d} |", r.fingers[k].join("+"));
            }
            let _ = writeln!(s, " {} |", if r.converged { "yes" } else { "**no**" });
        }
    }

    fn group_table(&self, s: &mut String, what: &str, groups: &[Group]) {
        let _ = write!(s, "| {what} | n |");
        for l in &self.settings {
            let _ = write!(s, " {l} |");
        }
        let _ = writeln!(s, " agrees |");
        let _ = writeln!(s, "|---|---|{}---|", "---|".repeat(self.settings.len()));
        for g in groups {
            let _ = write!(s, "| {} | {} |", g.key, g.runs);
            for k in 0..g.held.len() {
                let m = match (g.mean_position_mm[k], g.mean_orientation_deg[k]) {
                    (Some(p), Some(o)) => format!(", {p:.1} mm / {o:.1}°"),
                    _ => String::new(),
                };
                let _ = write!(s, " held {} scored {}{m} |", g.held[k], g.scored[k]);
            }
            let verdict = if g.agrees {
                "yes".to_string()
            } else {
                format!("**no** ({})", g.moved.join(", "))
            };
            let _ = writeln!(s, " {verdict} |");
        }
    }
}

/// How a study differs from an earlier one (`converge --compare EARLIER.json`): the counts over
/// the trials both studied, and which trials moved. What every "Tried … and not adopted"
/// section of docs/convergence.md reports for a lever.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct StudyDiff {
    /// Trials in both studies.
    pub common: usize,
    /// Converged among them: earlier, now.
    pub converged: [usize; 2],
    /// Keep their class among them: earlier, now.
    pub same_class: [usize; 2],
    /// Knife edges among them: earlier, now.
    pub knife_edges: [usize; 2],
    /// Converged earlier, not now.
    pub lost: Vec<String>,
    /// Converged now, not earlier.
    pub gained: Vec<String>,
    /// Trials whose class at the first setting (the study's defaults) differs.
    pub class_changed: Vec<String>,
    /// Trials only the earlier study has.
    pub only_earlier: Vec<String>,
    /// Trials only this study has.
    pub only_now: Vec<String>,
}

/// What a comparison needs of an earlier study's row (`converge --json`: `study.rows[i]`).
#[derive(Clone, Debug, Deserialize)]
struct EarlierRow {
    converged: bool,
    same_class: bool,
    knife_edge: bool,
    classes: Vec<serde_json::Value>,
}

/// An earlier study, read from the document `converge --json` writes, to compare a new one
/// with (`converge --compare`).
#[derive(Clone, Debug)]
pub struct EarlierStudy {
    rows: std::collections::BTreeMap<String, EarlierRow>,
}

impl EarlierStudy {
    /// Reads the rows of a `converge --json` document; `Err` says what it lacks.
    pub fn from_json(doc: &serde_json::Value) -> std::result::Result<Self, String> {
        let rows = doc
            .pointer("/study/rows")
            .and_then(|r| r.as_array())
            .ok_or("not a study written by `graspmap converge --json` (it has no study.rows)")?;
        let mut by_id = std::collections::BTreeMap::new();
        for (i, r) in rows.iter().enumerate() {
            let id = r["id"]
                .as_str()
                .ok_or_else(|| format!("study.rows[{i}]: no string 'id'"))?;
            let row =
                EarlierRow::deserialize(r).map_err(|e| format!("study.rows[{i}] ('{id}'): {e}"))?;
            if row.classes.is_empty() {
                return Err(format!("study.rows[{i}] ('{id}'): no classes"));
            }
            if by_id.insert(id.to_string(), row).is_some() {
                return Err(format!("study.rows[{i}]: trial '{id}' twice"));
            }
        }
        Ok(EarlierStudy { rows: by_id })
    }

    /// How `now` differs from this study.
    pub fn diff(&self, now: &Study) -> StudyDiff {
        let mut d = StudyDiff::default();
        let tally = |n: &mut [usize; 2], was: bool, is: bool| {
            n[0] += was as usize;
            n[1] += is as usize;
        };
        for r in &now.rows {
            let Some(b) = self.rows.get(&r.id) else {
                d.only_now.push(r.id.clone());
                continue;
            };
            d.common += 1;
            tally(&mut d.converged, b.converged, r.converged);
            tally(&mut d.same_class, b.same_class, r.same_class);
            tally(&mut d.knife_edges, b.knife_edge, r.knife_edge);
            match (b.converged, r.converged) {
                (true, false) => d.lost.push(r.id.clone()),
                (false, true) => d.gained.push(r.id.clone()),
                _ => {}
            }
            // Compared as JSON, the form the earlier study was written in.
            let first = r.classes.first().and_then(|c| serde_json::to_value(c).ok());
            if first.as_ref() != Some(&b.classes[0]) {
                d.class_changed.push(r.id.clone());
            }
        }
        let now_ids: std::collections::BTreeSet<&str> =
            now.rows.iter().map(|r| r.id.as_str()).collect();
        d.only_earlier = self
            .rows
            .keys()
            .filter(|id| !now_ids.contains(id.as_str()))
            .cloned()
            .collect();
        d
    }
}

impl StudyDiff {
    /// The comparison as Markdown, `earlier` naming the earlier study.
    pub fn markdown(&self, earlier: &str) -> String {
        let list = |ids: &[String]| {
            if ids.is_empty() {
                String::new()
            } else {
                format!(": {}", ids.join(", "))
            }
        };
        let mut s = format!(
            "Against {earlier} ({} {} in both): converged {} → {}, keep class {} → {}, knife edges {} → {}.\n\n- lost {}{}\n- gained {}{}\n- class at the defaults changed in {}{}\n",
            self.common,
            if self.common == 1 { "trial" } else { "trials" },
            self.converged[0],
            self.converged[1],
            self.same_class[0],
            self.same_class[1],
            self.knife_edges[0],
            self.knife_edges[1],
            self.lost.len(),
            list(&self.lost),
            self.gained.len(),
            list(&self.gained),
            self.class_changed.len(),
            list(&self.class_changed),
        );
        if !self.only_earlier.is_empty() {
            s += &format!("- only in {earlier}: {}\n", self.only_earlier.join(", "));
        }
        if !self.only_now.is_empty() {
            s += &format!("- only in this study: {}\n", self.only_now.join(", "));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::{
        condition_of, count_tolerance, hand_scene_of, row, row_with_fixed_reference, Class,
        Failure, Reading, Study,
    };
    use crate::sweep::criterion::spread;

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
    fn a_trial_that_does_not_converge_says_what_moved() {
        let held = |f: &[&str], o| reading("held", f, Some(10.0), Some(o));
        let four = |r: [Reading; 4]| row("t", &r, &r[0].clone());
        let steady = four([
            held(&["f1", "f2"], 20.0),
            held(&["f1", "f2"], 21.0),
            held(&["f1", "f2"], 20.5),
            held(&["f1", "f2"], 22.0),
        ]);
        assert_eq!(steady.failure(), None);
        let turned = four([
            held(&["f1", "f2"], 20.0),
            held(&["f1", "f2"], 21.0),
            held(&["f1", "f2"], 27.0),
            held(&["f1", "f2"], 22.0),
        ]);
        assert_eq!(turned.failure(), Some(Failure::VfErrors));
        let finger = four([
            held(&["f1", "f2"], 20.0),
            held(&["f1"], 21.0),
            held(&["f1", "f2"], 20.5),
            held(&["f1", "f2"], 22.0),
        ]);
        assert_eq!(finger.failure(), Some(Failure::Contacts));
        let dropped = four([
            held(&["f1", "f2"], 20.0),
            held(&["f1", "f2"], 21.0),
            reading("dropped", &["f1", "f2"], Some(10.0), Some(20.5)),
            held(&["f1", "f2"], 22.0),
        ]);
        assert_eq!(dropped.failure(), Some(Failure::Outcome));
        let st = Study {
            settings: vec!["a".into(), "b".into(), "c".into(), "d".into()],
            probe: "p".into(),
            rows: vec![steady.clone(), turned.clone(), finger.clone(), dropped],
            references: Vec::new(),
        };
        assert!(
            st.markdown().contains("Of the 3 that do not converge, 1 keeps its class (a VF error moves by the tolerance or more), 1 keeps its outcome but changes the fingers in contact or the VF counts, 1 changes its outcome."),
            "{}",
            st.markdown()
        );
        // Any other count takes the plural.
        let st = Study {
            rows: vec![turned.clone(), turned, finger.clone(), finger, steady],
            ..st
        };
        assert!(
            st.markdown().contains("Of the 4 that do not converge, 2 keep their class (a VF error moves by the tolerance or more), 2 keep their outcome but change the fingers in contact or the VF counts, 0 change their outcome."),
            "{}",
            st.markdown()
        );
    }

    #[test]
    fn a_change_of_the_reference_alone_is_told_from_one_of_the_robot() {
        let held = |p, o| reading("held", &["f1", "f2"], Some(p), Some(o));
        // The robot's VFs stay put; the reference re-made at dt/4 moved, so its error moved 8°.
        let own = [held(10.0, 20.0), held(10.2, 21.0), held(10.1, 28.0)];
        let fixed = [held(10.0, 20.0), held(10.2, 21.0), held(10.1, 20.5)];
        let r = row_with_fixed_reference("t", &own, &fixed, &own[0]);
        assert!(!r.converged && r.robot_converged);
        assert_eq!(r.fixed_reference_orientation_deg[2], Some(20.5));
        // The robot moved: not converged either way.
        let fixed = [held(10.0, 20.0), held(14.0, 21.0), held(10.1, 20.5)];
        let r = row_with_fixed_reference("t", &own, &fixed, &own[0]);
        assert!(!r.converged && !r.robot_converged);
        // `row` scores against each setting's own reference only.
        assert!(!row("t", &own, &own[0]).robot_converged);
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

    #[test]
    fn groups_judge_rates_and_means_not_single_runs() {
        assert_eq!(condition_of("barrett/pinch/none/r3"), "barrett/pinch/none");
        assert_eq!(
            condition_of("barrett/pinch/none/rx"),
            "barrett/pinch/none/rx"
        );
        assert_eq!(
            hand_scene_of("barrett/pinch/rho50mm_beta0deg/r0"),
            "barrett/pinch"
        );
        assert!((count_tolerance(10, 9, 10) - 1.949).abs() < 1e-3);
        assert!(count_tolerance(10, 10, 10) == 1.0 && count_tolerance(0, 0, 10) == 1.0);
        assert!(count_tolerance(10, 6, 10) < 4.0 && count_tolerance(5, 9, 10) > 4.0);
        let held = |p: f64| reading("held", &["f1", "f2"], Some(p), Some(20.0));
        let dropped = |p: f64| reading("dropped", &["f1"], Some(p), Some(20.0));
        // Ten repeats of one condition: at dt/2 two runs flip to dropped and the errors move by
        // 1 mm — no single run converges in class, but the ensemble agrees.
        let mut rows = Vec::new();
        for i in 0..10 {
            let a = held(10.0);
            let b = if i < 2 { dropped(11.0) } else { held(11.0) };
            rows.push(row(&format!("h/s/none/r{i}"), &[a.clone(), b], &a));
        }
        // A second condition: held at the defaults, dropped in 8 of 10 at dt/2.
        for i in 0..10 {
            let a = held(5.0);
            let b = if i < 8 { dropped(5.0) } else { held(5.0) };
            rows.push(row(
                &format!("h/s/rho50mm_beta0deg/r{i}"),
                &[a.clone(), b],
                &a,
            ));
        }
        let st = Study {
            settings: vec!["defaults".into(), "dt/2".into()],
            probe: "p".into(),
            rows,
            references: vec![],
        };
        let e = st.ensembles();
        assert_eq!(e.len(), 2);
        assert_eq!((e[0].runs, e[0].held.clone()), (10, vec![10, 8]));
        assert!(e[0].agrees, "{:?}", e[0]);
        assert_eq!(e[1].held, vec![10, 2]);
        assert!(!e[1].agrees && e[1].moved == ["held"], "{:?}", e[1].moved);
        // One hand × scene of 20 trials: 20 vs 10 held does not agree.
        let hs = st.hand_scenes();
        assert_eq!(
            (hs.len(), hs[0].runs, hs[0].held.clone()),
            (1, 20, vec![20, 10])
        );
        assert!(!hs[0].agrees);
        // Means beyond the tolerance: 3 mm moved on average fails, scored counts equal.
        let rows: Vec<_> = (0..4)
            .map(|i| {
                row(
                    &format!("h/s/none/r{i}"),
                    &[held(10.0), held(13.0)],
                    &held(10.0),
                )
            })
            .collect();
        let st = Study {
            settings: vec!["a".into(), "b".into()],
            probe: "p".into(),
            rows,
            references: vec![],
        };
        assert_eq!(st.ensembles()[0].moved, ["position"]);
        assert!(st.markdown().contains("0 of 1 conditions agree"));
        assert!(st.markdown().contains("**no** (position)"));
        // Without repeats there are no ensembles, and the markdown has no ensemble table.
        let one = Study {
            settings: vec!["a".into(), "b".into()],
            probe: "p".into(),
            rows: vec![row("h/s/none/r0", &[held(1.0), held(1.0)], &held(1.0))],
            references: vec![],
        };
        assert!(one.ensembles().is_empty());
        assert!(!one.markdown().contains("Ensembles:"));
        assert!(one.markdown().contains("1 of 1 agree"));
    }
}
