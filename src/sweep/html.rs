//! `report.html`: everything of a sweep in one self-contained file (no network; images inline
//! as data URIs): the VF error figure, the hands × grasps figure, the summary tables, a
//! sortable, filterable table of every trial, and per trial its key-frame strip, event timeline,
//! contacts and the `graspmap replay` command that reproduces it. The static parts work without
//! JavaScript; a few lines of it sort, filter and open a trial's details.

use super::report::SummaryRow;
use super::SweepSpec;
use crate::render::LoggedTrial;
use crate::trial::TrialRecord;
use base64::Engine;
use rayon::prelude::*;
use std::fmt::Write;
use std::path::Path;

/// Size of one key frame in a trial's strip, px.
pub const STRIP_FRAME: (usize, usize) = (176, 132);

/// Escapes text for HTML.
pub fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            _ => o.push(c),
        }
    }
    o
}

fn data_uri(mime: &str, bytes: &[u8]) -> String {
    format!(
        "data:{mime};base64,{}",
        base64::engine::general_purpose::STANDARD.encode(bytes)
    )
}

/// Sweeps of more trials than this write their trial strips as `strips/*.png` beside
/// report.html instead of inlining them (~20 KB a trial: 17 MB of HTML, held in memory while it
/// is written, at 840 trials).
pub const INLINE_STRIPS_MAX: usize = 500;

/// Where a trial's strip is: inline PNG bytes, or a file of the sweep folder.
pub enum Strip {
    /// PNG-encoded (a decoded strip is ~0.35 MB, its PNG ~20 KB).
    Inline(Vec<u8>),
    /// Path relative to the sweep folder (`strips/<trial>.png`).
    File(String),
}

/// What the report shows of one trial's log (absent when the sweep ran without logs).
pub struct TrialPictures {
    /// Key-frame strip (start, first touch, replans, closed, lifted) and the contact comparison.
    pub strip: Strip,
    /// Names of the strip's frames, in order.
    pub frames: Vec<String>,
    /// Event timeline: (t, kind).
    pub events: Vec<(f32, String)>,
    /// Hand–object contacts at the end of closing: (real finger, link, normal force N).
    pub contacts: Vec<(String, String, f32)>,
    /// The log's path relative to the sweep folder.
    pub log: String,
}

/// Reads the log of every given trial that has one in `out/logs/` (in parallel). A log that
/// cannot be read is reported on stderr and left out, never an error of the sweep (its results
/// are already written). `None` = no usable log. Holds every decoded log at once (~2 MB each):
/// for the few trials of a figure, not for a whole sweep (see [`trial_pictures`]).
pub fn logged_trials(out: &Path, records: &[&TrialRecord]) -> Vec<Option<LoggedTrial>> {
    records.par_iter().map(|r| logged_trial(out, r)).collect()
}

fn logged_trial(out: &Path, r: &TrialRecord) -> Option<LoggedTrial> {
    let path = out.join(log_of(r));
    if !path.is_file() {
        return None;
    }
    match crate::log::read::read_log(&path).and_then(|l| LoggedTrial::from_log(&l)) {
        Ok(t) => Some(t),
        Err(e) => {
            eprintln!("warning: report.html: no pictures of {}: {e}", r.plan.id);
            None
        }
    }
}

/// A record's log, relative to the sweep folder.
pub fn log_of(r: &TrialRecord) -> String {
    format!("logs/{}.mcap", TrialRecord::file_stem(&r.plan.id))
}

/// Draws the key-frame strip of every trial that has a log in `out/logs/` (in parallel; each
/// picture depends only on its log). Each log is decoded, drawn and dropped in turn, so memory
/// holds the PNGs, not the logs: a sweep's report costs ~20 KB per trial, not ~2 MB. `decoded`
/// holds logs the caller already read (by trial id; `None` = unreadable, already reported):
/// those are not read again. With `to_files`, each strip is written to `out/strips/` as it is
/// drawn and only its path kept (memory then holds no pictures at all); a strip that cannot
/// be written is reported on stderr and left out.
pub fn trial_pictures(
    out: &Path,
    records: &[TrialRecord],
    decoded: &[(&TrialRecord, Option<&LoggedTrial>)],
    to_files: bool,
) -> Vec<Option<TrialPictures>> {
    let dir = out.join("strips");
    if to_files {
        if let Err(e) = std::fs::create_dir_all(&dir) {
            eprintln!("warning: report.html: no pictures: {}: {e}", dir.display());
            return records.iter().map(|_| None).collect();
        }
    }
    let dir = to_files.then_some(dir.as_path());
    records
        .par_iter()
        .map(
            |r| match decoded.iter().find(|(d, _)| d.plan.id == r.plan.id) {
                Some((_, t)) => t.and_then(|t| pictures_of(t, r, dir)),
                None => logged_trial(out, r).and_then(|t| pictures_of(&t, r, dir)),
            },
        )
        .collect()
}

fn pictures_of(t: &LoggedTrial, r: &TrialRecord, dir: Option<&Path>) -> Option<TrialPictures> {
    let frames = t.key_frames();
    let (w, h) = STRIP_FRAME;
    let png = crate::render::strip_with_comparison(t, &frames, w, h).png();
    let strip = match dir {
        None => Strip::Inline(png),
        Some(dir) => {
            let name = format!("{}.png", TrialRecord::file_stem(&r.plan.id));
            if let Err(e) = crate::error::write_atomic(&dir.join(&name), &png) {
                eprintln!("warning: report.html: no picture of {}: {e}", r.plan.id);
                return None;
            }
            Strip::File(format!("strips/{name}"))
        }
    };
    Some(TrialPictures {
        strip,
        frames: frames.into_iter().map(|k| k.name).collect(),
        events: t.events().to_vec(),
        contacts: t
            .contacts()
            .iter()
            .map(|c| (c.finger.clone(), c.link.clone(), c.force_n))
            .collect(),
        log: log_of(r),
    })
}

const STYLE: &str =
    "body{font-family:system-ui,sans-serif;margin:1.5em;color:#222;max-width:1500px}
table{border-collapse:collapse;font-size:13px;margin:.5em 0 1.5em}
th,td{border:1px solid #ccc;padding:2px 6px;text-align:left;vertical-align:top}
th{background:#f0f0f4}th button{font:inherit;border:0;background:none;cursor:pointer;padding:0}
tr.held td.outcome{color:#176b2c}tr.dropped td.outcome{color:#a15c00}
tr.missed td.outcome,tr.pushed_away td.outcome,tr.failed td.outcome,tr.arm_limit td.outcome{color:#b00020}
details{border:1px solid #ddd;margin:.3em 0;padding:.2em .6em}details[open]{background:#fafafa}
summary{cursor:pointer}code{background:#eef;padding:1px 4px}img{max-width:100%}
.muted{color:#666}";

const SCRIPT: &str = r#"(function(){
var table=document.getElementById('trials');if(!table)return;
var body=table.tBodies[0];
function key(row,col,num){var v=row.cells[col].getAttribute('data-v');if(v===null)v=row.cells[col].textContent;
 if(num){var x=parseFloat(v);return isNaN(x)?Infinity:x;}return v.toLowerCase();}
var dir={};
table.querySelectorAll('th button').forEach(function(b){b.addEventListener('click',function(){
 var col=+b.getAttribute('data-col'),num=b.getAttribute('data-num')==='1';dir[col]=dir[col]===1?-1:1;
 var rows=Array.prototype.slice.call(body.rows);
 rows.sort(function(a,c){var x=key(a,col,num),y=key(c,col,num);if(x===y)return (+a.getAttribute('data-i'))-(+c.getAttribute('data-i'));
  if(x===Infinity)return 1;if(y===Infinity)return -1;return (x<y?-1:1)*dir[col];});
 rows.forEach(function(r){body.appendChild(r);});table.setAttribute('data-sorted',col+':'+dir[col]);});});
var f=document.getElementById('filter');
if(f){f.disabled=false;f.addEventListener('input',function(){var q=f.value.toLowerCase().split(/\s+/).filter(Boolean);var n=0;
 Array.prototype.forEach.call(body.rows,function(r){var t=r.textContent.toLowerCase();var ok=q.every(function(w){return t.indexOf(w)>=0;});
  r.hidden=!ok;if(ok)n++;});document.getElementById('shown').textContent=n;});}
function openHash(){var id=location.hash.slice(1);if(!id)return;var d=document.getElementById(id);
 if(d&&d.tagName==='DETAILS'){d.open=true;d.scrollIntoView();}}
window.addEventListener('hashchange',openHash);openHash();
})();"#;

fn th(label: &str, col: usize, numeric: bool) -> String {
    format!(
        "<th><button type=\"button\" data-col=\"{col}\" data-num=\"{}\" title=\"sort\">{}</button></th>",
        u8::from(numeric),
        esc(label)
    )
}

fn num(v: Option<f64>, p: usize) -> (String, String) {
    match v {
        Some(x) if x.is_finite() => (format!("{x:.p$}"), format!("{x}")),
        _ => ("–".into(), String::new()),
    }
}

/// Writes the report page into `s` as it goes (a `String`, or a [`FileSink`]: at 8 400
/// trials the page is 15 MB, which the sweep need not hold).
#[allow(clippy::too_many_arguments)]
pub fn write_report_html<W: Write>(
    s: &mut W,
    spec: &SweepSpec,
    rows: &[SummaryRow],
    records: &[TrialRecord],
    report_md: &str,
    errors_svg: &str,
    figure_png: Option<&[u8]>,
    pictures: &[Option<TrialPictures>],
) {
    let title = format!("Sweep '{}' — graspmap report", spec.name);
    let _ = write!(
        s,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title><style>{STYLE}</style></head><body>\n",
        esc(&title)
    );
    let _ = writeln!(s, "<h1>{}</h1>", esc(&title));
    // The prose of report.md (description, provenance, counts): its paragraphs before the
    // first table or figure.
    for para in report_md.split("\n\n").skip(1) {
        let p = para.trim();
        if p.starts_with('|') || p.starts_with("![") || p.starts_with('#') {
            break;
        }
        let _ = writeln!(s, "<p>{}</p>", esc(p));
    }
    let _ = writeln!(
        s,
        "<p class=\"muted\">Files beside this page: report.md, trials.csv, summary.json, errors.svg{}, logs/ (one MCAP per trial).</p>",
        if figure_png.is_some() { ", fig2.png" } else { "" }
    );
    let _ = writeln!(s, "<h2 id=\"figures\">Figures</h2>");
    let _ = writeln!(
        s,
        "<figure><img id=\"errors\" alt=\"VF position and orientation errors per hand, grasp and condition\" src=\"{}\"><figcaption>VF errors (the seed's Fig. 3): n scored per bar, misses marked.</figcaption></figure>",
        data_uri("image/svg+xml", errors_svg.as_bytes())
    );
    match figure_png {
        Some(png) => {
            let _ = writeln!(s, "<figure><img id=\"fig2\" alt=\"Each hand executing each grasp at the end of closing, and the robot's contacts and VFs beside the human's\" src=\"{}\"><figcaption>Hands × grasps, perfect data (the seed's Fig. 2): end of closing (red: contact forces), and below it the contacts and VFs in the object frame (green robot, magenta human).</figcaption></figure>", data_uri("image/png", png));
        }
        None => {
            let _ = writeln!(s, "<p class=\"muted\">No hands × grasps figure: the sweep ran without logs or without perfect-data trials.</p>");
        }
    }
    // Summary tables, one per condition class, from the same rows as report.md.
    let _ = writeln!(s, "<h2 id=\"summary\">Summary</h2>");
    let mut classes: Vec<&str> = rows.iter().map(|r| r.condition.as_str()).collect();
    classes.sort();
    classes.dedup();
    let grid = rows.iter().any(|r| !r.params.is_empty());
    for c in classes {
        let _ = writeln!(s, "<h3>Condition <code>{}</code></h3>", esc(c));
        let _ = write!(s, "<table class=\"summary\"><thead><tr>");
        let mut heads = vec!["hand", "grasp"];
        if grid {
            heads.push("parameters");
        }
        heads.extend(super::report::ROW_HEADS);
        for h in heads {
            let _ = write!(s, "<th>{}</th>", esc(h));
        }
        let _ = writeln!(s, "</tr></thead><tbody>");
        for r in rows.iter().filter(|r| r.condition == c) {
            let md = super::report::report_row(r, grid);
            let cells: Vec<&str> = md.trim().trim_matches('|').split('|').collect();
            let _ = write!(s, "<tr>");
            for cell in cells {
                let _ = write!(s, "<td>{}</td>", esc(cell.trim()));
            }
            let _ = writeln!(s, "</tr>");
        }
        let _ = writeln!(s, "</tbody></table>");
    }
    // The physical-faithfulness audit (`graspmap audit`).
    let _ = writeln!(s, "<h2 id=\"faithfulness\">Physical faithfulness</h2>");
    let checks = super::audit::of_sweep(spec, records);
    let _ = writeln!(
        s,
        "<p>{} of {} criteria hold (<code>graspmap audit DIR</code> prints the same table; perfect data = condition <code>none</code>).</p>",
        checks.iter().filter(|c| c.holds()).count(),
        checks.len()
    );
    let _ = write!(s, "<table class=\"summary\"><thead><tr>");
    for h in [
        "criterion",
        "trials",
        "pass",
        "must pass",
        "holds",
        "violations (worst first)",
    ] {
        let _ = write!(s, "<th>{h}</th>");
    }
    let _ = writeln!(s, "</tr></thead><tbody>");
    for c in &checks {
        let _ = writeln!(
            s,
            "<tr><td>{}</td><td>{} ({})</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            esc(&c.criterion),
            c.n,
            esc(&c.applies_to),
            c.pass,
            c.required,
            if c.holds() { "yes" } else { "<b>no</b>" },
            if c.violations.is_empty() {
                "–".to_string()
            } else {
                esc(&c.violations.join("; "))
            }
        );
    }
    let _ = writeln!(s, "</tbody></table>");
    // Every trial.
    let _ = writeln!(s, "<h2 id=\"all-trials\">Trials</h2>");
    let _ = writeln!(
        s,
        "<p><label>Filter <input id=\"filter\" type=\"search\" disabled placeholder=\"e.g. karlsruhe pinch dropped\"></label> <span id=\"shown\">{}</span> of {} trials shown. Click a column title to sort, a trial id to open its details.</p>",
        records.len(),
        records.len()
    );
    let cols: [(&str, bool); 11] = [
        ("#", true),
        ("trial", false),
        ("hand", false),
        ("grasp", false),
        ("condition", false),
        ("outcome", false),
        ("position error (mm)", true),
        ("orientation error (deg)", true),
        ("VFs robot/human", false),
        ("replans", true),
        ("flags", false),
    ];
    let _ = write!(s, "<table id=\"trials\"><thead><tr>");
    for (i, (h, n)) in cols.iter().enumerate() {
        let _ = write!(s, "{}", th(h, i, *n));
    }
    let _ = writeln!(s, "</tr></thead><tbody>");
    for (i, r) in records.iter().enumerate() {
        let (pe, pe_v) = num(r.position_error_mm, 1);
        let (oe, oe_v) = num(r.orientation_error_deg, 1);
        let _ = writeln!(
            s,
            "<tr class=\"{}\" data-i=\"{i}\"><td>{i}</td><td><a href=\"#trial-{i}\">{}</a></td><td>{}</td><td>{} {}</td><td>{}</td><td class=\"outcome\">{}</td><td data-v=\"{pe_v}\">{pe}</td><td data-v=\"{oe_v}\">{oe}</td><td>{}/{}</td><td>{}</td><td>{}</td></tr>",
            r.outcome,
            esc(&r.plan.id),
            esc(&r.plan.hand),
            r.grasp,
            esc(crate::GraspType::ALL.iter().find(|g| g.id() == r.grasp).map(|g| g.label()).unwrap_or_default()),
            esc(&r.plan.condition),
            r.outcome,
            r.robot_vfs,
            r.human_vfs,
            r.replans,
            esc(&flags_cell(r))
        );
    }
    let _ = writeln!(s, "</tbody></table>");
    // Details.
    let _ = writeln!(s, "<h2 id=\"details\">Trial details</h2>");
    for (i, (r, pic)) in records.iter().zip(pictures).enumerate() {
        let stem = TrialRecord::file_stem(&r.plan.id);
        let replay = format!("graspmap replay logs/{stem}.mcap --verify");
        let _ = writeln!(
            s,
            "<details id=\"trial-{i}\"><summary><b>{}</b>: {} — replay: <code>{}</code></summary>",
            esc(&r.plan.id),
            r.outcome,
            esc(&replay)
        );
        match pic {
            Some(p) => {
                let _ = writeln!(
                    s,
                    "<img class=\"strip\" alt=\"key frames of {}: {} and the contact comparison\" src=\"{}\">",
                    esc(&r.plan.id),
                    esc(&p.frames.join(", ")),
                    match &p.strip {
                        Strip::Inline(png) => data_uri("image/png", png),
                        Strip::File(path) => esc(path),
                    }
                );
                let _ = writeln!(s, "<p class=\"muted\">Frames: {}, then the contacts and VFs in the object frame (green robot, magenta human). Log: <code>{}</code>; <code>graspmap render {} --frames all --comparison --out trial.png</code> draws it larger.</p>", esc(&p.frames.join(", ")), esc(&p.log), esc(&p.log));
                let _ = write!(s, "<p>Events: ");
                let ev: Vec<String> = p
                    .events
                    .iter()
                    .map(|(t, k)| format!("{t:.3} s {}", esc(k)))
                    .collect();
                let _ = writeln!(s, "{}</p>", ev.join(" → "));
                if p.contacts.is_empty() {
                    let _ = writeln!(s, "<p>No hand–object contact at the end of closing.</p>");
                } else {
                    let _ = write!(s, "<table class=\"contacts\"><caption>Hand–object contacts at the end of closing</caption><thead><tr><th>finger</th><th>link</th><th>normal force (N)</th></tr></thead><tbody>");
                    for (f, l, n) in &p.contacts {
                        let _ = write!(
                            s,
                            "<tr><td>{}</td><td>{}</td><td>{n:.2}</td></tr>",
                            esc(f),
                            esc(l)
                        );
                    }
                    let _ = writeln!(s, "</tbody></table>");
                }
            }
            None => {
                let _ = writeln!(
                    s,
                    "<p class=\"muted\">No log of this trial (sweep run with --no-logs?).</p>"
                );
            }
        }
        let _ = writeln!(
            s,
            "<p>Preshape <code>{}</code>, approach {}, first touch {}, replans {}{}; real fingers in contact: {}. Hold: {}. Peak wrist force {:.1} N, peak fixture force {:.1} N, max penetration {:.1} mm, object shift before closing {:.1} mm and during closing {:.1} mm.</p>",
            esc(&r.preshape),
            esc(&r.approach),
            esc(&r.first_touch),
            r.replans,
            if r.bound_hit { " (bound hit)" } else { "" },
            esc(&if r.fingers.is_empty() { "none".to_string() } else { r.fingers.join(", ") }),
            match (r.held, r.object_rise_m) {
                (Some(h), Some(z)) => format!("{} (object rose {:.1} mm)", if h { "held" } else { "not held" }, z * 1e3),
                _ => "not tested".into(),
            },
            r.peak_wrist_force_n,
            r.peak_fixture_force_n,
            r.max_penetration_m * 1e3,
            r.object_shift_before_close_m * 1e3,
            r.object_shift_close_m * 1e3
        );
        if let Some(e) = &r.error {
            let _ = writeln!(s, "<p>Error: {}</p>", esc(e));
        }
        let _ = writeln!(s, "</details>");
    }
    let _ = writeln!(s, "<script>{SCRIPT}</script>\n</body></html>");
}

/// A `fmt::Write` into a buffered file that keeps the first I/O error (the page's writer
/// ignores `fmt` results, as it does for a `String`); [`FileSink::finish`] reports it.
pub struct FileSink {
    file: std::io::BufWriter<std::fs::File>,
    path: std::path::PathBuf,
    error: Option<std::io::Error>,
}

impl FileSink {
    /// Creates (truncates) `path`.
    pub fn create(path: &std::path::Path) -> crate::error::Result<FileSink> {
        let f = std::fs::File::create(path).map_err(|e| crate::error::io_err(path, e))?;
        Ok(FileSink {
            file: std::io::BufWriter::new(f),
            path: path.to_path_buf(),
            error: None,
        })
    }

    /// Flushes; the first error of any write, naming the file.
    pub fn finish(mut self) -> crate::error::Result<()> {
        use std::io::Write as _;
        if self.error.is_none() {
            self.error = self.file.flush().err();
        }
        match self.error {
            Some(e) => Err(crate::error::io_err(&self.path, e)),
            None => Ok(()),
        }
    }
}

impl Write for FileSink {
    fn write_str(&mut self, text: &str) -> std::fmt::Result {
        use std::io::Write as _;
        if self.error.is_none() {
            self.error = self.file.write_all(text.as_bytes()).err();
        }
        Ok(())
    }
}

/// The trial table's flags, and `unresolved_at_half_dt` for a result the timestep check left
/// out of the means (so the filter finds them).
fn flags_cell(r: &TrialRecord) -> String {
    let mut f = r.flags.clone();
    if !r.counts() {
        f.push("unresolved_at_half_dt".into());
    }
    f.join(" ")
}

#[cfg(test)]
mod tests {
    use super::FileSink;
    use std::fmt::Write;

    #[test]
    fn a_file_sink_writes_what_it_is_given_and_reports_a_failed_write_by_file() {
        let dir = std::env::temp_dir().join(format!("graspmap_sink_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("page.html");
        let mut s = FileSink::create(&p).unwrap();
        let _ = write!(s, "<p>{}</p>", 42);
        s.finish().unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "<p>42</p>");
        std::fs::remove_dir_all(&dir).unwrap();
        // A full disk (Linux's /dev/full): the writes are accepted, the error comes at finish.
        if std::path::Path::new("/dev/full").exists() {
            let mut s = FileSink::create(std::path::Path::new("/dev/full")).unwrap();
            for _ in 0..2000 {
                let _ = write!(s, "{:100}", "");
            }
            let e = s.finish().unwrap_err().to_string();
            assert!(e.contains("/dev/full"), "{e}");
        }
    }
}
