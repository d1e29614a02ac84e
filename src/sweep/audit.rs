//! `graspmap audit DIR`: the physical-faithfulness checks of a finished sweep, from its trial
//! records (`DIR/trials/*.json`). Each criterion (issue «Physically faithful grasps», "what must
//! hold afterwards") says which trials it applies to, how many pass, how many must, and which
//! trials violate it with the offending figure, worst first. Pure: records in, table out.

use crate::sim::SimParams;
use crate::trial::{Outcome, TrialRecord};
use std::fmt::Write;

/// The condition class of the perfect-data trials.
pub const PERFECT: &str = "none";

/// One criterion over the trials it applies to.
#[derive(Clone, Debug, PartialEq)]
pub struct Check {
    /// What must hold.
    pub criterion: String,
    /// Which trials it applies to (`perfect data`, `pose errors`, `all`).
    pub applies_to: String,
    /// Trials it applies to.
    pub n: usize,
    /// Trials that pass.
    pub pass: usize,
    /// Trials that must pass.
    pub required: usize,
    /// Violating trials (`id: figure`), worst first.
    pub violations: Vec<String>,
}

impl Check {
    /// Whether enough trials pass (a criterion over no trial holds vacuously).
    pub fn holds(&self) -> bool {
        self.pass >= self.required
    }
}

/// A test of one record: `None` when it passes, `Some((badness, figure))` when it does not.
type Test<'a> = Box<dyn Fn(&TrialRecord) -> Option<(f64, String)> + 'a>;

fn check(
    records: &[&TrialRecord],
    criterion: String,
    applies_to: &str,
    share_required: f64,
    test: Test<'_>,
) -> Check {
    let mut bad: Vec<(f64, String)> = records
        .iter()
        .filter_map(|r| test(r).map(|(b, f)| (b, format!("{}: {f}", r.plan.id))))
        .collect();
    bad.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    let n = records.len();
    Check {
        criterion,
        applies_to: applies_to.into(),
        n,
        pass: n - bad.len(),
        required: (n as f64 * share_required - 1e-9).ceil() as usize,
        violations: bad.into_iter().map(|(_, f)| f).collect(),
    }
}

/// A failed record (could not be run) violates every criterion it is checked against.
fn failed(r: &TrialRecord) -> Option<(f64, String)> {
    (!r.status.is_ok()).then(|| (f64::INFINITY, "failed".to_string()))
}

/// A test that fails a record when `bad`, ranked and shown by one figure of it.
fn figure_test<'a>(
    bad: impl Fn(&TrialRecord) -> bool + 'a,
    value: impl Fn(&TrialRecord) -> f32 + 'a,
    show: impl Fn(f32) -> String + 'a,
) -> Test<'a> {
    Box::new(move |r| failed(r).or_else(|| bad(r).then(|| (value(r) as f64, show(value(r))))))
}

/// A test that the object moved less than 10 mm (the bound while closing, and what the
/// report calls shoved before closing), by the record's figure `shift` (m).
fn moved_under_10_mm(shift: fn(&TrialRecord) -> f32) -> Test<'static> {
    figure_test(
        move |r| shift(r) >= crate::trial::record::SHOVED_BEFORE_CLOSE_M,
        shift,
        |v| format!("{:.1} mm", v * 1e3),
    )
}

/// Runs every check. `sim_of` gives a record's simulation parameters (the arm's limits: the
/// sweep's, with the record's grid values); the criteria name the first record's. Failed records
/// (could not be run) count as violations of every criterion they apply to.
pub fn audit(records: &[TrialRecord], sim_of: &dyn Fn(&TrialRecord) -> SimParams) -> Vec<Check> {
    let perfect: Vec<&TrialRecord> = records.iter().filter(|r| r.plan.class == PERFECT).collect();
    let errors: Vec<&TrialRecord> = records.iter().filter(|r| r.plan.class != PERFECT).collect();
    let all: Vec<&TrialRecord> = records.iter().collect();
    let sim = records.first().map(sim_of).unwrap_or_default();
    let (f_lim, t_lim) = (sim.arm_force_limit_n, sim.arm_torque_limit_nm);
    let arm = move |r: &TrialRecord| {
        failed(r).or_else(|| {
            let s = sim_of(r);
            (r.outcome == Outcome::ArmLimit).then(|| {
                (
                    (r.peak_wrist_force_n / s.arm_force_limit_n)
                        .max(r.peak_wrist_torque_nm / s.arm_torque_limit_nm)
                        as f64,
                    format!(
                        "wrist {:.1} N / {:.2} N·m",
                        r.peak_wrist_force_n, r.peak_wrist_torque_nm
                    ),
                )
            })
        })
    };
    let mut checks = vec![
        check(
            &perfect,
            "held the 10 cm lift".into(),
            "perfect data",
            1.0,
            Box::new(move |r| {
                failed(r)
                    .or_else(|| (r.outcome != Outcome::Held).then(|| (1.0, r.outcome.to_string())))
            }),
        ),
        check(
            &perfect,
            format!("hand–fixture force ≤ the arm's limit ({f_lim:.0} N)"),
            "perfect data",
            1.0,
            figure_test(
                |r| r.peak_fixture_force_n > sim_of(r).arm_force_limit_n,
                |r| r.peak_fixture_force_n,
                |v| format!("{v:.1} N"),
            ),
        ),
        check(
            &perfect,
            "no penetration deeper than 2 mm".into(),
            "perfect data",
            1.0,
            figure_test(
                |r| r.max_penetration_m > 0.002,
                |r| r.max_penetration_m,
                |v| format!("{:.1} mm", v * 1e3),
            ),
        ),
        check(
            &perfect,
            "object moved < 10 mm while the hand closed".into(),
            "perfect data",
            1.0,
            moved_under_10_mm(|r| r.object_shift_close_m),
        ),
        check(
            &perfect,
            "object moved < 10 mm before the hand closed (approach, replans)".into(),
            "perfect data",
            1.0,
            moved_under_10_mm(|r| r.object_shift_before_close_m),
        ),
        check(
            &perfect,
            "every human VF matched by a robot VF (in at least 10 of every 12)".into(),
            "perfect data",
            10.0 / 12.0,
            Box::new(move |r| {
                failed(r).or_else(|| {
                    (!r.unmatched_human.is_empty()).then(|| {
                        (
                            r.unmatched_human.len() as f64,
                            format!(
                                "unmatched {}",
                                r.unmatched_human
                                    .iter()
                                    .map(|v| v.join("+"))
                                    .collect::<Vec<_>>()
                                    .join(", ")
                            ),
                        )
                    })
                })
            }),
        ),
        check(
            &perfect,
            format!("the arm never reached its limits ({f_lim:.0} N, {t_lim:.0} N·m)"),
            "perfect data",
            1.0,
            Box::new(arm),
        ),
        check(
            &errors,
            format!("the arm never reached its limits ({f_lim:.0} N, {t_lim:.0} N·m)"),
            "pose errors",
            1.0,
            Box::new(arm),
        ),
        check(
            &errors,
            "no object left the table at more than 1 m/s".into(),
            "pose errors",
            1.0,
            figure_test(
                |r| {
                    r.flags.iter().any(|f| f == "object_fell")
                        && r.object_peak_speed_close_m_s > 1.0
                },
                |r| r.object_peak_speed_close_m_s,
                |v| format!("left the table at {v:.2} m/s"),
            ),
        ),
        check(
            &all,
            "the hand started clear (≤ 0.5 mm inside anything)".into(),
            "all",
            1.0,
            figure_test(
                |r| r.start_penetration_m > 0.0005,
                |r| r.start_penetration_m,
                |v| format!("{:.1} mm", v * 1e3),
            ),
        ),
    ];
    // SPEC §3, where the sweep checked it (`timestep_check`): every result survives dt/2.
    if records.iter().any(|r| r.half_timestep.is_some()) {
        for (set, name) in [(&perfect, "perfect data"), (&errors, "pose errors")] {
            checks.push(check(
                set,
                "the result survives halving the timestep (SPEC §3)".into(),
                name,
                1.0,
                Box::new(|r| failed(r).or_else(|| unresolved(r))),
            ));
        }
    }
    checks
}

/// A result that changed at half the timestep (or was not checked there), shown by both
/// settings' class and errors; ranked by the larger VF error change.
fn unresolved(r: &TrialRecord) -> Option<(f64, String)> {
    let Some(h) = &r.half_timestep else {
        return Some((f64::INFINITY, "not checked at dt/2".into()));
    };
    if h.survives {
        return None;
    }
    let d = |a: Option<f64>, b: Option<f64>| match (a, b) {
        (Some(a), Some(b)) => (a - b).abs(),
        _ => f64::INFINITY,
    };
    let bad = d(r.position_error_mm, h.position_error_mm)
        .max(d(r.orientation_error_deg, h.orientation_error_deg));
    Some((bad, super::criterion::both_settings(r, h, 1)))
}

/// [`audit`] with the arm's limits of `spec` (its parameters and each trial's grid values).
pub fn of_sweep(spec: &super::SweepSpec, records: &[TrialRecord]) -> Vec<Check> {
    audit(records, &|r: &TrialRecord| {
        spec.params_for(&r.plan).map(|p| p.sim).unwrap_or_default()
    })
}

/// The checks as a Markdown table (violations: the five worst, then how many more).
pub fn markdown(checks: &[Check]) -> String {
    let mut s = String::new();
    let held = checks.iter().filter(|c| c.holds()).count();
    let _ = writeln!(s, "Audit: {held} of {} criteria hold.\n", checks.len());
    let _ = writeln!(
        s,
        "| criterion | trials | pass | must pass | holds | violations (worst first) |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|");
    for c in checks {
        let mut v: Vec<String> = c.violations.iter().take(5).cloned().collect();
        if c.violations.len() > 5 {
            v.push(format!("… {} more", c.violations.len() - 5));
        }
        let _ = writeln!(
            s,
            "| {} | {} ({}) | {} | {} | {} | {} |",
            c.criterion,
            c.n,
            c.applies_to,
            c.pass,
            c.required,
            if c.holds() { "yes" } else { "**no**" },
            if v.is_empty() {
                "–".into()
            } else {
                v.join("; ")
            }
        );
    }
    s
}
