//! Every output file of a sweep, written from its records (and, for the pictures, its logs):
//! `trials.csv`, `summary.json`, `errors.svg`, `fig2.png`, `report.md`, `report.html`.

use super::SweepSpec;
use crate::error::{write_atomic, Result};
use crate::trial::TrialRecord;
use std::path::Path;

/// Writes `trials.csv`, `summary.json`, `report.md`, `errors.svg` and `report.html` into `out`,
/// and `fig2.png` when `out/logs/` holds the perfect-data trials' logs; report.html inlines the
/// trials' pictures up to [`INLINE_STRIPS_MAX`](super::html::INLINE_STRIPS_MAX) trials, beyond
/// that it links `strips/*.png`.
pub fn write_report(out: &Path, spec: &SweepSpec, records: &[TrialRecord]) -> Result<()> {
    write_report_with(out, spec, records, super::html::INLINE_STRIPS_MAX)
}

/// [`write_report`] with the number of trials up to which report.html inlines its pictures.
pub fn write_report_with(
    out: &Path,
    spec: &SweepSpec,
    records: &[TrialRecord],
    inline_strips_max: usize,
) -> Result<()> {
    let rows = super::report::summarize(records);
    write_atomic(
        &out.join("trials.csv"),
        super::report::trials_csv(records).as_bytes(),
    )?;
    let outcomes = super::report::count_outcomes(records);
    let summary = serde_json::json!({ "sweep": spec.name, "trials": records.len(), "failed": records.iter().filter(|r| !r.status.is_ok()).count(), "outcomes": outcomes, "rows": rows });
    write_atomic(
        &out.join("summary.json"),
        crate::error::to_json_pretty(&summary, "summary.json")?.as_bytes(),
    )?;
    let svg = super::report::errors_svg(&rows)?;
    write_atomic(&out.join("errors.svg"), svg.as_bytes())?;
    // Pictures come from the logs, each read once; a log that cannot be drawn costs its
    // picture, not the report. Only the perfect-data trials' logs (the figure's, reused for
    // their strips) are held decoded at once.
    let perfect_records: Vec<&TrialRecord> = records
        .iter()
        .filter(|r| r.plan.condition == "none" && r.plan.repeat == 0)
        .filter(|r| out.join(super::html::log_of(r)).is_file())
        .collect();
    let perfect_logs = super::html::logged_trials(out, &perfect_records);
    let perfect: Vec<(&TrialRecord, Option<&crate::render::LoggedTrial>)> = perfect_records
        .iter()
        .zip(&perfect_logs)
        .map(|(r, t)| (*r, t.as_ref()))
        .collect();
    let figure = if perfect.is_empty() {
        None
    } else if let Some((r, _)) = perfect.iter().find(|(_, t)| t.is_none()) {
        eprintln!(
            "warning: no fig2.png: the log of {} cannot be read",
            r.plan.id
        );
        None
    } else {
        let cells: Vec<(&str, &crate::render::LoggedTrial)> = perfect
            .iter()
            .filter_map(|(r, t)| Some((r.plan.hand.as_str(), (*t)?)))
            .collect();
        match crate::render::figure::figure_of_trials(&cells) {
            Ok(img) => {
                let png = img.png();
                write_atomic(&out.join("fig2.png"), &png)?;
                Some(png)
            }
            Err(e) => {
                eprintln!("warning: no fig2.png: {e}");
                None
            }
        }
    };
    let md = super::report::report_md(spec, &rows, records, figure.is_some());
    write_atomic(&out.join("report.md"), md.as_bytes())?;
    let to_files = records.len() > inline_strips_max;
    let pictures = super::html::trial_pictures(out, records, &perfect, to_files);
    drop(perfect_logs);
    // Streamed into a temporary file renamed into place, like `write_atomic`.
    let page = out.join("report.html");
    let tmp = out.join("report.html.tmp");
    let mut sink = super::html::FileSink::create(&tmp)?;
    super::html::write_report_html(
        &mut sink,
        spec,
        &rows,
        records,
        &md,
        &svg,
        figure.as_deref(),
        &pictures,
    );
    sink.finish()?;
    std::fs::rename(&tmp, &page).map_err(|e| crate::error::io_err(&page, e))
}
