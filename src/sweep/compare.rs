//! `graspmap compare DIR`: which hand imitates which grasp best, from a finished sweep's trial
//! records (`DIR/trials/*.json`): per condition class and grasp, the hands ranked by VF position
//! error, then orientation error (scored trials only; a hand with none scored ranks last and
//! says so), with scored/trials, misses, hold rate, unmatched human VFs and the grasp quality
//! scores (Ferrari–Canny ε, GWS volume: [`crate::quality`]) beside every mean.
//! Writes `compare.md` and `compare.svg` (the Fig. 3 layout with one bar per hand).

use super::report::{summarize, SummaryRow};
use crate::error::{io_err, write_atomic, Error, Result};
use crate::trial::TrialRecord;
use std::fmt::Write;
use std::path::Path;

/// Reads every trial record of a sweep folder (in file-name order).
pub fn read_records(dir: &Path) -> Result<Vec<TrialRecord>> {
    let t = dir.join("trials");
    let rd = std::fs::read_dir(&t).map_err(|e| io_err(&t, e))?;
    let mut files: Vec<_> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    files.sort();
    let mut out = Vec::new();
    for f in files {
        let bytes = std::fs::read(&f).map_err(|e| io_err(&f, e))?;
        let r: TrialRecord = serde_json::from_slice(&bytes)
            .map_err(|e| Error::parse(&f, format!("not a trial record: {e}")))?;
        out.push(r);
    }
    out.sort_by_key(|r| r.plan.index);
    Ok(out)
}

/// Ranking order: scored rows first by mean position error, then orientation error, then name.
fn rank(rows: &mut [&SummaryRow]) {
    rows.sort_by(|a, b| {
        let key = |r: &SummaryRow| {
            (
                r.position_error_mm.mean.is_none(),
                r.position_error_mm.mean.unwrap_or(f64::INFINITY),
                r.orientation_error_deg.mean.unwrap_or(f64::INFINITY),
            )
        };
        let (ka, kb) = (key(a), key(b));
        ka.0.cmp(&kb.0)
            .then(ka.1.total_cmp(&kb.1))
            .then(ka.2.total_cmp(&kb.2))
            .then(a.hand.cmp(&b.hand))
    });
}

/// The text of compare.md.
pub fn compare_md(records: &[TrialRecord]) -> String {
    let rows = summarize(records);
    let mut hands: Vec<&str> = rows.iter().map(|r| r.hand.as_str()).collect();
    hands.sort();
    hands.dedup();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Hand comparison\n\n{} trials of {} hands ({}). Per condition and grasp the hands are ranked by mean VF position error, then orientation error, over their **scored** trials (n = scored/trials); a hand with no scored trial ranks last. Hold = share of the trials whose object followed the lift. Quality of the final grasp (the scores GraspIt! and Simox report; `graspmap::quality`): Ferrari–Canny ε (the largest origin-centred ball in the grasp wrench space of the contacts, unit normal forces, μ as simulated, 8-edge cones, torques over the object's largest radius; 0 without force closure) and the GWS volume, means over the trials that touched the object at the end of closing (n = touched; FC = share in force closure); missed = closed without touching it, pushed away = touched it earlier, not at the end of closing.\n",
        records.len(),
        hands.len(),
        hands.join(", ")
    );
    let _ = writeln!(s, "![VF errors per hand](compare.svg)\n");
    let mut classes: Vec<&str> = rows.iter().map(|r| r.condition.as_str()).collect();
    classes.sort();
    classes.dedup();
    let mut grasps: Vec<(u8, &str)> = rows
        .iter()
        .map(|r| (r.grasp, r.grasp_label.as_str()))
        .collect();
    grasps.sort();
    grasps.dedup();
    // Best hand per grasp and condition, one line each: by VF error, then by grasp quality.
    grasp_table(&mut s, "Best hand per grasp", &grasps, &classes, |g, c| {
        let mut rs: Vec<&SummaryRow> = rows
            .iter()
            .filter(|r| r.grasp == g && r.condition == c)
            .collect();
        rank(&mut rs);
        match rs.first() {
            Some(r) if r.position_error_mm.mean.is_some() => format!(
                "{} ({:.1} mm, n = {}/{})",
                r.hand,
                r.position_error_mm.mean.unwrap_or_default(),
                r.scored,
                r.trials
            ),
            _ => "none scored".into(),
        }
    });
    grasp_table(
        &mut s,
        "Best grasp quality per grasp (mean ε)",
        &grasps,
        &classes,
        |g, c| {
            let best = rows
                .iter()
                .filter(|r| r.grasp == g && r.condition == c)
                .filter_map(|r| r.epsilon.mean.map(|e| (e, r)))
                .max_by(|a, b| a.0.total_cmp(&b.0).then(b.1.hand.cmp(&a.1.hand)));
            match best {
                Some((e, r)) if e > 0.0 => {
                    format!("{} (ε {}, n = {})", r.hand, fmt_eps(e), r.epsilon.n)
                }
                _ => "none in force closure".into(),
            }
        },
    );
    for c in &classes {
        let _ = writeln!(s, "## Condition `{c}`\n");
        let _ = writeln!(s, "| grasp | rank | hand | scored/trials | missed / pushed away | position error (mm) | orientation error (deg) | hold | unmatched human VFs | ε (n touched) | FC | GWS volume |");
        let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|");
        for (g, label) in &grasps {
            let mut rs: Vec<&SummaryRow> = rows
                .iter()
                .filter(|r| r.grasp == *g && r.condition == *c)
                .collect();
            rank(&mut rs);
            for (i, r) in rs.iter().enumerate() {
                let m = |x: Option<f64>| {
                    x.map_or("– (none scored)".to_string(), |v| format!("{v:.1}"))
                };
                let un: usize = r.unmatched_human.values().sum();
                let quality = match (r.epsilon.mean, r.gws_volume.mean, r.force_closure_rate) {
                    (Some(e), Some(v), Some(fc)) => {
                        format!(
                            "{} ({}) | {:.0} % | {v:.3}",
                            fmt_eps(e),
                            r.epsilon.n,
                            fc * 100.0
                        )
                    }
                    _ => "– (none touched) | – | –".to_string(),
                };
                let _ = writeln!(
                    s,
                    "| {g} {label} | {} | {} | {}/{} | {} / {} | {} | {} | {} | {un} | {quality} |",
                    i + 1,
                    r.hand,
                    r.scored,
                    r.trials,
                    r.outcomes.get("missed").copied().unwrap_or(0),
                    r.outcomes.get("pushed_away").copied().unwrap_or(0),
                    m(r.position_error_mm.mean),
                    m(r.orientation_error_deg.mean),
                    r.hold_rate
                        .map_or("–".into(), |h| format!("{:.0} %", h * 100.0)),
                );
            }
        }
        let _ = writeln!(s);
    }
    s
}

/// A "## title" table with one row per grasp and one column per condition class.
fn grasp_table(
    s: &mut String,
    title: &str,
    grasps: &[(u8, &str)],
    classes: &[&str],
    cell: impl Fn(u8, &str) -> String,
) {
    let _ = writeln!(s, "## {title}\n");
    let _ = write!(s, "| grasp |");
    for c in classes {
        let _ = write!(s, " `{c}` |");
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "|---|{}", "---|".repeat(classes.len()));
    for (g, label) in grasps {
        let _ = write!(s, "| {g} {label} |");
        for c in classes {
            let _ = write!(s, " {} |", cell(*g, c));
        }
        let _ = writeln!(s);
    }
    let _ = writeln!(s);
}

/// ε with three decimals; a positive ε below 0.0005 (force closure, barely) reads "< 0.001",
/// never "0.000".
pub fn fmt_eps(e: f64) -> String {
    if e > 0.0 && e < 0.0005 {
        "< 0.001".into()
    } else {
        format!("{e:.3}")
    }
}

/// Writes `out/compare.md` and `out/compare.svg` for the sweep in `dir`.
pub fn write_compare(dir: &Path, out: &Path) -> Result<usize> {
    let records = read_records(dir)?;
    if records.is_empty() {
        return Err(Error::Usage(format!(
            "{}: no trial records in trials/ (run a sweep into it first)",
            dir.display()
        )));
    }
    std::fs::create_dir_all(out).map_err(|e| io_err(out, e))?;
    write_atomic(&out.join("compare.md"), compare_md(&records).as_bytes())?;
    let svg = super::report::errors_svg(&summarize(&records))?;
    write_atomic(&out.join("compare.svg"), svg.as_bytes())?;
    Ok(records.len())
}
