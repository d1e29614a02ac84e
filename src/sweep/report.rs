//! Sweep outputs made from trial records: `trials.csv` (one row per trial, for pandas),
//! `summary.json` (per hand × grasp × condition class), `report.md` and `errors.svg` (the
//! paper's error figure: position / orientation × no error / ρ, grasps on x, a bar per hand with
//! the min–max spread over directions). Deterministic: same records → same bytes.

use super::spec::SweepSpec;
use crate::error::{Error, Result};
use crate::trial::{Outcome, TrialRecord};
use crate::GraspType;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write;

/// Mean, standard deviation, min and max of a metric over the trials of a group.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Stat {
    /// Values that entered (trials with the metric defined).
    pub n: usize,
    /// Mean.
    pub mean: Option<f64>,
    /// Population standard deviation.
    pub std: Option<f64>,
    /// Minimum.
    pub min: Option<f64>,
    /// Maximum.
    pub max: Option<f64>,
}

fn stat(v: &[f64]) -> Stat {
    if v.is_empty() {
        return Stat {
            n: 0,
            mean: None,
            std: None,
            min: None,
            max: None,
        };
    }
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
    let r = |x: f64| (x * 1e6).round() / 1e6;
    Stat {
        n: v.len(),
        mean: Some(r(mean)),
        std: Some(r(var.sqrt())),
        min: Some(r(v.iter().cloned().fold(f64::INFINITY, f64::min))),
        max: Some(r(v.iter().cloned().fold(f64::NEG_INFINITY, f64::max))),
    }
}

/// One row of `summary.json`.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct SummaryRow {
    /// Hand.
    pub hand: String,
    /// Grasp id.
    pub grasp: u8,
    /// Grasp label.
    pub grasp_label: String,
    /// Condition class (`none`, `rho50mm`, …).
    pub condition: String,
    /// The swept parameter values of the group (`name=value/...`; absent without a grid).
    #[serde(skip_serializing_if = "String::is_empty")]
    pub params: String,
    /// Trials.
    pub trials: usize,
    /// Trials with a VF error (the n of the error statistics); with the timestep check, only
    /// those that survived it.
    pub scored: usize,
    /// With the timestep check (sweep spec `timestep_check`): trials whose class or VF errors
    /// changed at half the timestep — left out of the error statistics.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unresolved: Option<usize>,
    /// Failed trials.
    pub failed: usize,
    /// Trials that moved the object 10 mm or more before the hand closed (approach, replans):
    /// [`TrialRecord::shoved_before_close`].
    #[serde(default)]
    pub shoved_before_close: usize,
    /// Trials by outcome (`held`, `dropped`, `grasped`, `missed`, `pushed_away`, `arm_limit`,
    /// `failed`).
    pub outcomes: BTreeMap<String, usize>,
    /// VF position error, mm.
    pub position_error_mm: Stat,
    /// VF orientation error, deg.
    pub orientation_error_deg: Stat,
    /// Mean robot VF count.
    pub robot_vfs_mean: f64,
    /// Human VF count (the reference: same for every trial of a scene).
    pub human_vfs: usize,
    /// How often each human VF (by member fingers) had no robot partner.
    pub unmatched_human: BTreeMap<String, usize>,
    /// Mean number of replans.
    pub replans_mean: f64,
    /// Trials whose replan bound was hit.
    pub bound_hit: usize,
    /// Fraction of hold tests passed.
    pub hold_rate: Option<f64>,
    /// Ferrari–Canny ε of the final grasp, over the trials that touched the object (n says
    /// how many; a grasp without force closure enters as 0).
    pub epsilon: Stat,
    /// Share of those trials in force closure (ε > 0).
    pub force_closure_rate: Option<f64>,
    /// Grasp-wrench-space volume, over the same trials.
    pub gws_volume: Stat,
}

/// Trials by outcome (`held`, `dropped`, …).
pub(crate) fn count_outcomes<'a>(
    records: impl IntoIterator<Item = &'a TrialRecord>,
) -> BTreeMap<String, usize> {
    let mut outcomes = BTreeMap::new();
    for r in records {
        *outcomes.entry(r.outcome.to_string()).or_insert(0) += 1;
    }
    outcomes
}

fn label(g: u8) -> String {
    GraspType::try_from(g)
        .map(|g| g.label().to_string())
        .unwrap_or_else(|_| format!("grasp {g}"))
}

/// Groups records into summary rows, in (hand, grasp, condition, parameter values) order.
pub fn summarize(records: &[TrialRecord]) -> Vec<SummaryRow> {
    type Key = (String, u8, String, String);
    let mut groups: BTreeMap<Key, Vec<&TrialRecord>> = BTreeMap::new();
    for r in records {
        groups
            .entry((
                r.plan.hand.clone(),
                r.grasp,
                r.plan.class.clone(),
                r.plan.params_label(),
            ))
            .or_default()
            .push(r);
    }
    groups
        .into_iter()
        .map(|((hand, grasp, condition, params), rs)| {
            let ok: Vec<&&TrialRecord> = rs.iter().filter(|r| r.status.is_ok()).collect();
            // A result counts only if it survived halving the timestep (when that was checked).
            let pos: Vec<f64> = ok
                .iter()
                .filter(|r| r.counts())
                .filter_map(|r| r.position_error_mm)
                .collect();
            let ori: Vec<f64> = ok
                .iter()
                .filter(|r| r.counts())
                .filter_map(|r| r.orientation_error_deg)
                .collect();
            let unresolved = rs.iter().any(|r| r.half_timestep.is_some()).then(|| {
                ok.iter()
                    .filter(|r| r.half_timestep.as_ref().is_some_and(|h| !h.survives))
                    .count()
            });
            let mut unmatched = BTreeMap::new();
            for r in &ok {
                for u in &r.unmatched_human {
                    *unmatched.entry(u.join("+")).or_insert(0) += 1;
                }
            }
            let holds: Vec<bool> = ok.iter().filter_map(|r| r.held).collect();
            // Grasp quality of the trials that ended touching the object.
            let touched: Vec<&&&TrialRecord> = ok
                .iter()
                .filter(|r| !matches!(r.outcome, Outcome::Missed | Outcome::PushedAway))
                .collect();
            let eps: Vec<f64> = touched.iter().filter_map(|r| r.epsilon).collect();
            let vol: Vec<f64> = touched.iter().filter_map(|r| r.gws_volume).collect();
            let outcomes = count_outcomes(rs.iter().copied());
            let n = ok.len().max(1) as f64;
            SummaryRow {
                hand,
                grasp,
                grasp_label: label(grasp),
                condition,
                params,
                trials: rs.len(),
                scored: pos.len(),
                unresolved,
                failed: rs.len() - ok.len(),
                shoved_before_close: ok.iter().filter(|r| r.shoved_before_close()).count(),
                outcomes,
                position_error_mm: stat(&pos),
                orientation_error_deg: stat(&ori),
                robot_vfs_mean: (ok.iter().map(|r| r.robot_vfs as f64).sum::<f64>() / n * 1e6)
                    .round()
                    / 1e6,
                human_vfs: ok.first().map(|r| r.human_vfs).unwrap_or(0),
                unmatched_human: unmatched,
                replans_mean: (ok.iter().map(|r| r.replans as f64).sum::<f64>() / n * 1e6).round()
                    / 1e6,
                bound_hit: ok.iter().filter(|r| r.bound_hit).count(),
                hold_rate: if holds.is_empty() {
                    None
                } else {
                    Some(
                        ((holds.iter().filter(|h| **h).count() as f64 / holds.len() as f64) * 1e6)
                            .round()
                            / 1e6,
                    )
                },
                force_closure_rate: (!eps.is_empty()).then(|| {
                    (eps.iter().filter(|e| **e > 0.0).count() as f64 / eps.len() as f64 * 1e6)
                        .round()
                        / 1e6
                }),
                epsilon: stat(&eps),
                gws_volume: stat(&vol),
            }
        })
        .collect()
}

fn opt(v: Option<f64>, p: usize) -> String {
    v.map(|x| format!("{x:.p$}")).unwrap_or_default()
}

/// `trials.csv` text: one row per trial; a sweep with a `param_grid` gets one more column per
/// swept parameter, after `steps`.
pub fn trials_csv(records: &[TrialRecord]) -> String {
    let grid: Vec<String> = records
        .iter()
        .flat_map(|r| r.plan.params.keys().cloned())
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    let mut s = String::from("index,id,hand,scene,grasp,condition,class,rho_m,beta_deg,yaw_deg,repeat,seed,status,error,preshape,volar,approach,first_touch,replans,bound_hit,palm_contact,fingers,held,object_rise_mm,robot_vfs,human_vfs,position_error_mm,orientation_error_deg,unmatched_human,c_eff_robot,flags,sim_time_s,steps,outcome,peak_object_force_n,peak_fixture_force_n,max_penetration_mm,object_shift_close_mm,object_peak_speed_close_m_s,peak_wrist_force_n,peak_wrist_torque_nm,start_penetration_mm,epsilon,gws_volume,close_clearance_mm,object_shift_before_close_mm,first_object_link,approach_wrist_departure_n");
    let checked = records.iter().any(|r| r.half_timestep.is_some());
    if checked {
        s.push_str(",half_dt_survives,half_dt_outcome,half_dt_fingers,half_dt_vfs,half_dt_position_error_mm,half_dt_orientation_error_deg");
    }
    for g in &grid {
        s.push(',');
        s.push_str(g);
    }
    s.push('\n');
    for r in records {
        let p = &r.plan;
        let q = |x: &str| {
            if x.contains([',', '"']) {
                format!("\"{}\"", x.replace('"', "\"\""))
            } else {
                x.to_string()
            }
        };
        let _ = write!(
            s,
            "{},{},{},{},{},{},{},{:.6},{:.3},{:.3},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{:.6},{},{:.4},{}",
            p.index,
            p.id,
            p.hand,
            p.scene,
            r.grasp,
            p.condition,
            p.class,
            p.object_error.rho_m,
            p.object_error.beta_rad.to_degrees(),
            p.object_error.yaw_rad.to_degrees(),
            p.repeat,
            p.seed,
            r.status,
            q(r.error.as_deref().unwrap_or("")),
            r.preshape,
            r.volar,
            r.approach,
            r.first_touch,
            r.replans,
            r.bound_hit,
            r.palm_contact,
            r.fingers.join(";"),
            r.held.map(|h| h.to_string()).unwrap_or_default(),
            opt(r.object_rise_m.map(|x| x as f64 * 1e3), 2),
            r.robot_vfs,
            r.human_vfs,
            opt(r.position_error_mm, 3),
            opt(r.orientation_error_deg, 3),
            r.unmatched_human.iter().map(|u| u.join("+")).collect::<Vec<_>>().join(";"),
            r.c_eff_robot,
            r.flags.join(";"),
            r.sim_time_s,
            r.steps
        );
        let _ = write!(
            s,
            ",{},{:.3},{:.3},{:.3},{:.3},{:.4},{:.3},{:.3},{:.3}",
            r.outcome,
            r.peak_object_force_n,
            r.peak_fixture_force_n,
            r.max_penetration_m * 1e3,
            r.object_shift_close_m * 1e3,
            r.object_peak_speed_close_m_s,
            r.peak_wrist_force_n,
            r.peak_wrist_torque_nm,
            r.start_penetration_m * 1e3
        );
        let _ = write!(
            s,
            ",{},{}",
            opt(r.epsilon, 5),
            r.gws_volume.map(|v| format!("{v:.4e}")).unwrap_or_default()
        );
        let _ = write!(
            s,
            ",{:.2},{:.3},{},{:.3}",
            r.close_clearance_m * 1e3,
            r.object_shift_before_close_m * 1e3,
            q(&r.first_object_link),
            r.approach_wrist_departure_n
        );
        if checked {
            match &r.half_timestep {
                Some(h) => {
                    let _ = write!(
                        s,
                        ",{},{},{},{}/{},{},{}",
                        h.survives,
                        h.outcome,
                        h.fingers.join(";"),
                        h.vfs.0,
                        h.vfs.1,
                        opt(h.position_error_mm, 3),
                        opt(h.orientation_error_deg, 3)
                    );
                }
                None => s.push_str(",,,,,,"),
            }
        }
        for g in &grid {
            let v = p.params.get(g).map(|v| v.to_string()).unwrap_or_default();
            let _ = write!(s, ",{v}");
        }
        s.push('\n');
    }
    s
}

/// `report.md` text: the outcome counts, then per condition one row per hand × grasp (and
/// parameter values) with scored/total, misses, drops and failures beside every mean.
pub fn report_md(
    spec: &SweepSpec,
    rows: &[SummaryRow],
    records: &[TrialRecord],
    figure: bool,
) -> String {
    let mut s = String::new();
    let outcomes = count_outcomes(records);
    let scored = records
        .iter()
        .filter(|r| r.position_error_mm.is_some() && r.counts())
        .count();
    let checked = records.iter().filter(|r| r.half_timestep.is_some()).count();
    let unresolved = records.iter().filter(|r| !r.counts()).count();
    let counts = [
        "held",
        "dropped",
        "grasped",
        "missed",
        "pushed_away",
        "arm_limit",
        "failed",
    ]
    .iter()
    .filter_map(|k| outcomes.get(*k).map(|n| format!("{n} {k}")))
    .collect::<Vec<_>>()
    .join(", ");
    let hash = records
        .first()
        .map(|r| r.config_hash.as_str())
        .unwrap_or("-");
    let commit = crate::GIT_COMMIT.unwrap_or("not recorded");
    let _ = writeln!(s, "# Sweep '{}'\n\n{}\n", spec.name, spec.description);
    let _ = writeln!(
        s,
        "graspmap {}, git commit {commit}, configuration {hash}.\n",
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(s, "{} trials: {counts}. {scored} of them scored{} (a VF error exists: the robot touched the object and at least one robot VF was matched to a human one). Missed = the hand closed without touching the object; pushed away = it touched the object before the end of closing (approach or closing) but no longer touched it then; dropped = touching at the end of closing, but the object did not follow the 10 cm lift. VF errors are against the human reference grasp of each scene; with unequal VF counts they are lower bounds (see `unmatched`). Position error mm, orientation error deg, as mean ± std [min, max] over the scored trials of the condition (n = the scored column).\n", records.len(), if checked > 0 { " and resolved at half the timestep" } else { "" });
    if checked > 0 {
        let _ = writeln!(s, "Every trial was run again at half the timestep (`timestep_check`; SPEC §3: a result counts only if it survives halving the timestep): {checked} checked, **{unresolved} unresolved** — their outcome, fingers in contact or VF counts changed there, or a VF error moved by 3 mm / 5° or more (the convergence study's criterion, docs/convergence.md). Unresolved trials are counted in the outcome columns but left out of every VF error statistic (\"scored/trials (k unresolved)\"); `half_dt_*` in trials.csv say what each came to at dt/2.\n");
    }
    let held: Vec<&TrialRecord> = records
        .iter()
        .filter(|r| r.outcome == Outcome::Held)
        .collect();
    let climbed = held
        .iter()
        .filter(|r| r.flags.iter().any(|f| f == "object_climbed"))
        .count();
    let mut misses: Vec<f32> = records
        .iter()
        .filter(|r| matches!(r.outcome, Outcome::Missed | Outcome::PushedAway))
        .map(|r| r.close_clearance_m * 1e3)
        .collect();
    if !misses.is_empty() {
        misses.sort_by(f32::total_cmp);
        let _ = writeln!(s, "The {} misses and pushes ended {:.1} mm (median; {:.1} to {:.1}) from the object: the smallest hand–object distance at the end of closing, `close_clearance_mm` in trials.csv.\n", misses.len(), misses[misses.len() / 2], misses[0], misses[misses.len() - 1]);
    }
    let shoved: Vec<&TrialRecord> = records.iter().filter(|r| r.shoved_before_close()).collect();
    if let Some(most) = shoved.iter().max_by(|a, b| {
        a.object_shift_before_close_m
            .total_cmp(&b.object_shift_before_close_m)
    }) {
        let held = shoved.iter().filter(|r| r.outcome == Outcome::Held).count();
        let unsensed = shoved.iter().filter(|r| r.first_touch.is_empty()).count();
        let _ = writeln!(s, "{} of {} trials moved the object 10 mm or more before the hand closed, on the approach or its replans ({held} of them then held it; {unsensed} sensed no touch on the way; largest {:.1} mm, `{}`). Their VF errors are taken where the object ended, but the grasp was made on a shoved object: `object_shift_before_close_mm` in trials.csv; `graspmap run` names the link that touched it first.\n", shoved.len(), records.len(), most.object_shift_before_close_m * 1e3, most.plan.id);
    }
    if climbed > 0 {
        let _ = writeln!(s, "Of the {} held trials, {climbed} are flagged `object_climbed`: the object rose more than 5 mm beyond the lift, climbing in the hand: Rapier solves the arm's motors again after each substep's positions are integrated and friction hands that velocity to what the hand holds, a solver artefact that shrinks with the timestep and can hide a slow slip (docs/rapier-notes.md §5.21) — read those holds with care.\n", held.len());
    }
    let _ = writeln!(s, "![VF errors](errors.svg)\n");
    if figure {
        let _ = writeln!(s, "![Hands × grasps, perfect data: end of closing and the robot vs human contacts and VFs](fig2.png)\n");
    }
    let _ = writeln!(s, "Everything in one page, with every trial's key frames and replay command: [report.html](report.html) (written beside this file by the sweep; not committed to the repository).\n");
    let mut classes: Vec<String> = rows.iter().map(|r| r.condition.clone()).collect();
    classes.sort();
    classes.dedup();
    let grid = rows.iter().any(|r| !r.params.is_empty());
    for c in classes {
        let _ = writeln!(s, "## Condition `{c}`\n");
        let (pc, pd) = if grid {
            (" parameters |", "---|")
        } else {
            ("", "")
        };
        let _ = writeln!(s, "| hand | grasp |{pc} {} |", ROW_HEADS.join(" | "));
        let _ = writeln!(s, "|---|---|{pd}{}", "---|".repeat(ROW_HEADS.len()));
        for r in rows.iter().filter(|r| r.condition == c) {
            let _ = writeln!(s, "{}", report_row(r, grid));
        }
        let _ = writeln!(s);
    }
    let _ = writeln!(s, "## Physical faithfulness\n");
    let _ = writeln!(s, "What a real hand and arm could not have done, per criterion over the trials it applies to (`graspmap audit DIR` prints the same table; perfect data = condition `none`).\n");
    let _ = write!(
        s,
        "{}",
        super::audit::markdown(&super::audit::of_sweep(spec, records))
    );
    s
}

/// The columns of a report row after hand, grasp and (with a grid) parameters, as
/// [`report_row`] fills them (report.md and report.html).
pub(crate) const ROW_HEADS: [&str; 13] = [
    "scored/trials",
    "missed",
    "pushed away",
    "dropped",
    "arm limit",
    "failed",
    "shoved before closing",
    "position error (mm)",
    "orientation error (deg)",
    "VFs robot/human",
    "unmatched human VFs",
    "replans",
    "hold",
];

pub(crate) fn report_row(r: &SummaryRow, grid: bool) -> String {
    let st = |x: &Stat| match (x.mean, x.std, x.min, x.max) {
        (Some(m), Some(sd), Some(lo), Some(hi)) if x.n > 1 => {
            format!("{m:.1} ± {sd:.1} [{lo:.1}, {hi:.1}]")
        }
        (Some(m), _, _, _) => format!("{m:.1}"),
        _ if r.unresolved.is_some_and(|u| u > 0) => "– (none resolved)".into(),
        _ => "– (none scored)".into(),
    };
    let un = if r.unmatched_human.is_empty() {
        "–".to_string()
    } else {
        r.unmatched_human
            .iter()
            .map(|(k, v)| format!("{k} ×{v}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let n = |k: &str| r.outcomes.get(k).copied().unwrap_or(0);
    format!(
        "| {} | {} {} |{} {}/{} | {} | {} | {} | {} | {} | {} | {} | {} | {:.1}/{} | {} | {:.2} | {} |",
        r.hand,
        r.grasp,
        r.grasp_label,
        if grid {
            format!(" {} |", r.params)
        } else {
            String::new()
        },
        r.scored,
        match r.unresolved {
            Some(u) => format!("{} ({u} unresolved)", r.trials),
            None => r.trials.to_string(),
        },
        n("missed"),
        n("pushed_away"),
        n("dropped"),
        n("arm_limit"),
        r.failed,
        r.shoved_before_close,
        st(&r.position_error_mm),
        st(&r.orientation_error_deg),
        r.robot_vfs_mean,
        r.human_vfs,
        un,
        r.replans_mean,
        r.hold_rate
            .map(|h| format!("{:.0} %", h * 100.0))
            .unwrap_or("–".into())
    )
}

/// `errors.svg`: 2 × 2 panels (position / orientation × first two condition classes).
pub fn errors_svg(rows: &[SummaryRow]) -> Result<String> {
    use plotters::prelude::*;
    let mut classes: Vec<String> = rows.iter().map(|r| r.condition.clone()).collect();
    classes.sort_by_key(|c| (c != "none", c.clone()));
    classes.dedup();
    classes.truncate(2);
    // One bar series per hand, or per hand and parameter values in a sweep with a grid.
    let series = |r: &SummaryRow| {
        if r.params.is_empty() {
            r.hand.clone()
        } else {
            format!("{} {}", r.hand, r.params)
        }
    };
    let hands: Vec<String> = {
        let mut h: Vec<String> = rows.iter().map(series).collect();
        h.sort();
        h.dedup();
        h
    };
    let grasps: Vec<u8> = GraspType::ALL
        .iter()
        .map(|g| g.id())
        .filter(|g| rows.iter().any(|r| r.grasp == *g))
        .collect();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1100, 720)).into_drawing_area();
        root.fill(&WHITE)
            .map_err(|e| Error::encode("errors.svg", e))?;
        let panels = root.split_evenly((2, classes.len().max(1)));
        let colors = [
            RGBColor(31, 119, 180),
            RGBColor(255, 127, 14),
            RGBColor(44, 160, 44),
            RGBColor(214, 39, 40),
            RGBColor(148, 103, 189),
            RGBColor(140, 86, 75),
            RGBColor(227, 119, 194),
            RGBColor(127, 127, 127),
        ];
        for (pi, area) in panels.iter().enumerate() {
            let metric = pi / classes.len().max(1);
            let class = classes
                .get(pi % classes.len().max(1))
                .cloned()
                .unwrap_or_default();
            let get = |r: &SummaryRow| {
                if metric == 0 {
                    r.position_error_mm.clone()
                } else {
                    r.orientation_error_deg.clone()
                }
            };
            let ymax = rows
                .iter()
                .filter(|r| r.condition == class)
                .filter_map(|r| get(r).max)
                .fold(1.0f64, f64::max)
                * 1.15;
            let title = format!(
                "{} error ({}), {}",
                if metric == 0 {
                    "VF position"
                } else {
                    "VF orientation"
                },
                if metric == 0 { "mm" } else { "deg" },
                if class == "none" {
                    "no error".to_string()
                } else {
                    class.clone()
                }
            );
            let mut chart = ChartBuilder::on(area)
                .caption(title, ("sans-serif", 16))
                .margin(8)
                .x_label_area_size(30)
                .y_label_area_size(45)
                .build_cartesian_2d(0f64..grasps.len() as f64, 0f64..ymax)
                .map_err(|e| Error::encode("errors.svg", e))?;
            let gl = grasps.clone();
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(grasps.len() * 2 + 1)
                .x_label_formatter(&move |x| {
                    let i = x.floor() as usize;
                    if (x - i as f64 - 0.5).abs() < 0.26 && i < gl.len() {
                        label(gl[i])
                    } else {
                        String::new()
                    }
                })
                .draw()
                .map_err(|e| Error::encode("errors.svg", e))?;
            let w = 0.8 / hands.len().max(1) as f64;
            for (hi, h) in hands.iter().enumerate() {
                let c = colors[hi % colors.len()];
                for (gi, g) in grasps.iter().enumerate() {
                    let Some(r) = rows
                        .iter()
                        .find(|r| series(r) == *h && r.grasp == *g && r.condition == class)
                    else {
                        continue;
                    };
                    let st = get(r);
                    let x0 = gi as f64 + 0.1 + hi as f64 * w;
                    let xm = x0 + w * 0.45;
                    // Every slot says how many trials it averages; an empty one says so.
                    let label_at = |y: f64, text: String| {
                        Text::new(text, (x0, y), ("sans-serif", 9).into_font().color(&BLACK))
                    };
                    let Some(m) = st.mean else {
                        chart
                            .draw_series(std::iter::once(label_at(
                                ymax * 0.03,
                                format!("0/{}", r.trials),
                            )))
                            .map_err(|e| Error::encode("errors.svg", e))?;
                        chart
                            .draw_series(std::iter::once(Cross::new(
                                (xm, ymax * 0.01),
                                4,
                                c.stroke_width(2),
                            )))
                            .map_err(|e| Error::encode("errors.svg", e))?;
                        continue;
                    };
                    let top = st.max.unwrap_or(m).max(m);
                    chart
                        .draw_series(std::iter::once(label_at(
                            top + ymax * 0.045,
                            format!("{}/{}", st.n, r.trials),
                        )))
                        .map_err(|e| Error::encode("errors.svg", e))?;
                    chart
                        .draw_series(std::iter::once(Rectangle::new(
                            [(x0, 0.0), (x0 + w * 0.9, m)],
                            c.filled(),
                        )))
                        .map_err(|e| Error::encode("errors.svg", e))?;
                    if let (Some(lo), Some(hi2)) = (st.min, st.max) {
                        chart
                            .draw_series(std::iter::once(PathElement::new(
                                vec![(xm, lo), (xm, hi2)],
                                BLACK.stroke_width(1),
                            )))
                            .map_err(|e| Error::encode("errors.svg", e))?;
                    }
                }
                if pi == 0 {
                    chart
                        .draw_series(std::iter::once(Rectangle::new(
                            [(0.0, 0.0), (0.0, 0.0)],
                            c.filled(),
                        )))
                        .map_err(|e| Error::encode("errors.svg", e))?
                        .label(h.clone())
                        .legend(move |(x, y)| {
                            Rectangle::new([(x, y - 5), (x + 12, y + 5)], c.filled())
                        });
                }
            }
            if pi == 0 {
                chart
                    .configure_series_labels()
                    .border_style(BLACK)
                    .background_style(WHITE.mix(0.8))
                    .draw()
                    .map_err(|e| Error::encode("errors.svg", e))?;
            }
        }
        root.present().map_err(|e| Error::encode("errors.svg", e))?;
    }
    Ok(svg)
}
