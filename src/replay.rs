//! Replay, verify, inspect and export logged trials. A log carries everything needed: the
//! input files as attachments (extracted into a private temporary folder with their repository
//! layout), the sweep spec, the trial plan and the parameters in its metadata. Replaying runs
//! the same code path as the sweep and rebuilds the log; `--verify` compares every message.

use crate::error::{to_json, Error, Result};
use crate::execute::TrialSpec;
use crate::log::{LogMeta, CHANNELS};
use crate::model::Models;
use crate::sweep::SweepSpec;
use crate::trial::Params;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::log::read::extract;
pub use crate::log::read::{logged_models, parse_log, read_log, LoggedMessage, TrialLog};

/// What to change in a replay (what-if studies); empty = replay as logged.
#[derive(Clone, Debug, Default)]
pub struct Changes {
    /// Another hand (loaded from `hands_dir`, not from the log).
    pub hand: Option<String>,
    /// Hands folder for `hand`.
    pub hands_dir: Option<PathBuf>,
    /// Another object-pose error.
    pub object_error: Option<crate::execute::ObjectError>,
    /// `key=value` overrides of simulation (`SimParams`) or controller (`ControllerParams`) fields.
    pub params: Vec<(String, String)>,
}

impl Changes {
    fn is_empty(&self) -> bool {
        self.hand.is_none() && self.object_error.is_none() && self.params.is_empty()
    }
    fn describe(&self) -> String {
        let mut v = Vec::new();
        if let Some(h) = &self.hand {
            v.push(format!("hand={h}"));
        }
        if let Some(e) = &self.object_error {
            v.push(format!(
                "object_error={}mm@{}deg",
                e.rho_m * 1e3,
                e.beta_rad.to_degrees()
            ));
        }
        for (k, x) in &self.params {
            v.push(format!("{k}={x}"));
        }
        v.join(", ")
    }
}

/// Result of a replay.
pub struct Replayed {
    /// The new log's bytes.
    pub bytes: Vec<u8>,
    /// The new log, parsed.
    pub log: TrialLog,
    /// Version notes (logged vs running graspmap/rapier), empty when equal.
    pub version_notes: Vec<String>,
}

/// The trial, sweep spec and parameters recorded in a log's metadata.
fn logged_inputs(log: &TrialLog) -> Result<(SweepSpec, TrialSpec, Params)> {
    let p = &log.path;
    let md = &log.metadata;
    let meta = |k: &str, e: serde_json::Error| Error::parse(p, format!("metadata {k}: {e}"));
    let spec: SweepSpec =
        serde_json::from_str(&md["sweep_spec"]).map_err(|e| meta("sweep_spec", e))?;
    let mut plan_json: Value =
        serde_json::from_str(&md["trial_plan"]).map_err(|e| meta("trial_plan", e))?;
    // Logs written before the trial spec carried `hold_test` took it from the sweep spec.
    if let Some(o) = plan_json.as_object_mut() {
        o.entry("hold_test").or_insert(Value::Bool(spec.hold_test));
    }
    let plan: TrialSpec = serde_json::from_value(plan_json).map_err(|e| meta("trial_plan", e))?;
    let params = Params {
        sim: serde_json::from_str(&md["sim_params"]).map_err(|e| meta("sim_params", e))?,
        controller: serde_json::from_str(&md["controller_params"])
            .map_err(|e| meta("controller_params", e))?,
    };
    Ok((spec, plan, params))
}

/// The models a log was run with, loaded from its attachments (a what-if hand from the user's
/// folder instead), the name of the hand to run, and the extraction folder (removed when
/// dropped; models keep their files' paths, and a log written from them attaches those files).
fn load_models(
    log: &TrialLog,
    plan: &TrialSpec,
    changes: &Changes,
) -> Result<(Models, String, crate::log::read::TempDir)> {
    let dir = extract(log)?;
    let logged_hands = dir.path().join("hands");
    // A what-if hand is read from the user's folder in place; the human hand, the scene and the
    // objects always come from the log.
    let hand_dir = match (&changes.hand, &changes.hands_dir) {
        (Some(h), Some(hd)) => crate::model::hand::resolve_hand_dir(hd, h)?,
        (Some(h), None) => crate::model::hand::resolve_hand_dir(&logged_hands, h)
            .map_err(|e| crate::log::read::in_log(log, &dir, e))?,
        (None, _) => logged_hands.join(Path::new(&plan.hand).file_name().unwrap_or_default()),
    };
    let hand = changes.hand.clone().unwrap_or_else(|| plan.hand.clone());
    let models = crate::log::read::load_extracted(log, &dir, &hand, hand_dir, &plan.scene)?;
    Ok((models, hand, dir))
}

/// Re-simulates a logged trial from the log alone (plus `changes`), through the same trial door
/// as the sweep. Nothing outside a private temporary folder is written.
pub fn replay(log: &TrialLog, changes: &Changes) -> Result<Replayed> {
    let p = &log.path;
    let md = &log.metadata;
    let (spec, mut plan, mut params) = logged_inputs(log)?;
    params = params.with_flags(&changes.params).map_err(Error::Usage)?;
    if let Some(e) = changes.object_error {
        plan.object_error = e;
    }
    // The extracted files stay until the new log is written: it attaches them again.
    let (models, hand_name, dir) = load_models(log, &plan, changes)?;
    plan.hand = hand_name;
    // An unchanged replay keeps the logged configuration; a what-if is a configuration of its
    // own, hashed over the one-trial spec it ran.
    let (spec_out, hash) = if changes.is_empty() {
        let hash = md.get("config_hash").cloned().unwrap_or_default();
        (spec, hash)
    } else {
        let mut s = spec;
        s.hands = vec![plan.hand.clone()];
        s.scenes = vec![plan.scene.clone()];
        let hash = crate::sweep::run::config_hash(&models, &s)?;
        (s, hash)
    };
    let outcome = crate::trial::run(&models, &plan, &params)?;
    if outcome.trial.is_none() || outcome.reference.is_none() {
        let why = match &outcome.status {
            crate::trial::Status::Failed { reason, .. } => reason.clone(),
            crate::trial::Status::Ok => "no trial".into(),
        };
        return Err(Error::Sim(format!(
            "replay of {} ({}) failed: {why}",
            plan.id,
            p.display()
        )));
    }
    let mut extra = BTreeMap::new();
    if !changes.is_empty() {
        extra.insert("replay_of".to_string(), p.display().to_string());
        extra.insert("replay_changes".to_string(), changes.describe());
    } else {
        // An unchanged replay of a what-if log keeps its provenance (and verifies).
        for k in ["replay_of", "replay_changes"] {
            if let Some(v) = md.get(k) {
                extra.insert(k.to_string(), v.clone());
            }
        }
    }
    let meta = LogMeta {
        sweep_spec: to_json(&spec_out, "the sweep spec")?,
        config_hash: hash,
        extra,
    };
    let bytes = crate::log::write(&outcome, &models, &meta)?;
    drop(dir);
    let new_log = parse_log(&bytes, p)?;
    let mut version_notes = Vec::new();
    for (k, now) in [
        ("graspmap_version", env!("CARGO_PKG_VERSION")),
        ("rapier_version", crate::log::RAPIER_VERSION),
        ("git_commit", crate::GIT_COMMIT.unwrap_or("unknown")),
    ] {
        if let Some(then) = md.get(k) {
            if then != now {
                version_notes.push(format!("{k}: logged {then}, running {now}"));
            }
        }
    }
    Ok(Replayed {
        bytes,
        log: new_log,
        version_notes,
    })
}

/// The first difference between a logged and a re-simulated log.
#[derive(Clone, Debug, PartialEq)]
pub struct Divergence {
    /// Channel.
    pub topic: String,
    /// Message sequence number.
    pub sequence: u32,
    /// Time, s.
    pub t: f64,
    /// JSON path of the first differing field.
    pub field: String,
    /// Logged value.
    pub logged: String,
    /// Re-simulated value.
    pub replayed: String,
}

fn first_diff(a: &Value, b: &Value, path: &str) -> Option<(String, String, String)> {
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
            keys.sort();
            keys.dedup();
            keys.into_iter().find_map(|k| match (x.get(k), y.get(k)) {
                (Some(u), Some(v)) => first_diff(u, v, &format!("{path}.{k}")),
                (u, v) => Some((format!("{path}.{k}"), format!("{u:?}"), format!("{v:?}"))),
            })
        }
        (Value::Array(x), Value::Array(y)) => {
            if x.len() != y.len() {
                return Some((
                    format!("{path}.len"),
                    x.len().to_string(),
                    y.len().to_string(),
                ));
            }
            x.iter()
                .zip(y)
                .enumerate()
                .find_map(|(i, (u, v))| first_diff(u, v, &format!("{path}[{i}]")))
        }
        _ if a == b => None,
        _ => Some((path.to_string(), a.to_string(), b.to_string())),
    }
}

/// Compares every message of two logs, channel by channel in order; `None` when bit-identical.
pub fn compare_logs(logged: &TrialLog, replayed: &TrialLog) -> Option<Divergence> {
    let by_topic = |l: &TrialLog| {
        let mut m: BTreeMap<String, Vec<LoggedMessage>> = BTreeMap::new();
        for x in &l.messages {
            m.entry(x.topic.clone()).or_default().push(x.clone());
        }
        // Each channel's sequence in log time (stable: ties keep file order), so a log whose
        // chunks another writer reordered compares equal.
        for v in m.values_mut() {
            v.sort_by_key(|x| x.log_time);
        }
        m
    };
    let (a, b) = (by_topic(logged), by_topic(replayed));
    let mut earliest: Option<Divergence> = None;
    for (topic, _) in CHANNELS {
        let (xs, ys) = (
            a.get(topic).cloned().unwrap_or_default(),
            b.get(topic).cloned().unwrap_or_default(),
        );
        for i in 0..xs.len().max(ys.len()) {
            let d = match (xs.get(i), ys.get(i)) {
                (Some(x), Some(y)) if x.data == y.data && x.log_time == y.log_time => continue,
                (Some(x), Some(y)) => {
                    let (u, v): (Value, Value) = (
                        serde_json::from_slice(&x.data).unwrap_or(Value::Null),
                        serde_json::from_slice(&y.data).unwrap_or(Value::Null),
                    );
                    let (field, l, r) = first_diff(&u, &v, "").unwrap_or_else(|| {
                        (
                            "log_time".into(),
                            x.log_time.to_string(),
                            y.log_time.to_string(),
                        )
                    });
                    Divergence {
                        topic: topic.to_string(),
                        sequence: x.sequence,
                        t: x.log_time as f64 * 1e-9,
                        field,
                        logged: l,
                        replayed: r,
                    }
                }
                (Some(x), None) => Divergence {
                    topic: topic.to_string(),
                    sequence: x.sequence,
                    t: x.log_time as f64 * 1e-9,
                    field: "(message)".into(),
                    logged: "present".into(),
                    replayed: "missing".into(),
                },
                (None, Some(y)) => Divergence {
                    topic: topic.to_string(),
                    sequence: y.sequence,
                    t: y.log_time as f64 * 1e-9,
                    field: "(message)".into(),
                    logged: "missing".into(),
                    replayed: "present".into(),
                },
                (None, None) => continue,
            };
            if earliest.as_ref().is_none_or(|e| d.t < e.t) {
                earliest = Some(d);
            }
            break;
        }
    }
    earliest.or_else(|| compare_metadata_and_attachments(logged, replayed))
}

/// Whether two logs' records of the physics or controller parameters (metadata `sim_params`,
/// `controller_params`) name the same values. A parameter a later graspmap added is absent from
/// an older log and means its default there, so the records are compared as parameter sets with
/// the defaults filled in, not as text.
fn same_parameters(key: &str, a: Option<&String>, b: Option<&String>) -> bool {
    fn eq<T: serde::de::DeserializeOwned + PartialEq>(a: &str, b: &str) -> bool {
        match (serde_json::from_str::<T>(a), serde_json::from_str::<T>(b)) {
            (Ok(x), Ok(y)) => x == y,
            _ => false,
        }
    }
    match (key, a, b) {
        ("sim_params", Some(a), Some(b)) => eq::<crate::sim::SimParams>(a, b),
        ("controller_params", Some(a), Some(b)) => eq::<crate::execute::ControllerParams>(a, b),
        _ => false,
    }
}

/// The metadata (but the versions and commit that wrote it, reported apart) and the attachments
/// (name and bytes) of two logs; the first difference, if any.
fn compare_metadata_and_attachments(a: &TrialLog, b: &TrialLog) -> Option<Divergence> {
    const WRITER: [&str; 3] = ["graspmap_version", "rapier_version", "git_commit"];
    let short = |s: &str| -> String {
        if s.chars().count() > 80 {
            format!("{}…", s.chars().take(80).collect::<String>())
        } else {
            s.to_string()
        }
    };
    let diverge = |topic: &str, field: &str, l: String, r: String| Divergence {
        topic: topic.into(),
        sequence: 0,
        t: 0.0,
        field: field.into(),
        logged: l,
        replayed: r,
    };
    let mut keys: Vec<&String> = a.metadata.keys().chain(b.metadata.keys()).collect();
    keys.sort();
    keys.dedup();
    for k in keys.into_iter().filter(|k| !WRITER.contains(&k.as_str())) {
        let (x, y) = (a.metadata.get(k), b.metadata.get(k));
        if x != y && !same_parameters(k, x, y) {
            let show = |v: Option<&String>| v.map_or("(absent)".into(), |v| short(v));
            return Some(diverge("(metadata)", k, show(x), show(y)));
        }
    }
    let names = |l: &TrialLog| {
        l.attachments
            .iter()
            .map(|(n, _)| n.clone())
            .collect::<Vec<_>>()
    };
    if names(a) != names(b) {
        return Some(diverge(
            "(attachments)",
            "names",
            names(a).join(", "),
            names(b).join(", "),
        ));
    }
    a.attachments
        .iter()
        .zip(&b.attachments)
        .find(|(x, y)| x.1 != y.1)
        .map(|(x, y)| {
            diverge(
                "(attachments)",
                &x.0,
                format!("{} bytes", x.1.len()),
                format!("{} bytes, different content", y.1.len()),
            )
        })
}

/// `inspect`: the trial and a summary of every channel.
pub fn inspect(log: &TrialLog) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let md = &log.metadata;
    let _ = writeln!(
        s,
        "{}: graspmap {} / rapier {}, config {}",
        log.path.display(),
        md.get("graspmap_version")
            .map(String::as_str)
            .unwrap_or("?"),
        md.get("rapier_version").map(String::as_str).unwrap_or("?"),
        md.get("config_hash").map(String::as_str).unwrap_or("?")
    );
    if let Some(c) = md.get("replay_changes") {
        let _ = writeln!(
            s,
            "  replay of {} with {c}",
            md.get("replay_of").map(String::as_str).unwrap_or("?")
        );
    }
    if let Some(t) = log.messages.iter().find(|m| m.topic == "/trial") {
        let v: Value = serde_json::from_slice(&t.data).unwrap_or(Value::Null);
        let r = &v["record"];
        let _ = writeln!(
            s,
            "  {:<45} {:<8} {:<15} {:>8} {:>8} {:>7} {:>4} {:>5}",
            "trial", "status", "preshape", "pos mm", "ori deg", "VF r/h", "rp", "hold"
        );
        let f = |x: &Value| x.as_f64().map(|v| format!("{v:.1}")).unwrap_or("-".into());
        let _ = writeln!(
            s,
            "  {:<45} {:<8} {:<15} {:>8} {:>8} {:>7} {:>4} {:>5}",
            r["plan"]["id"].as_str().unwrap_or("?"),
            r["status"].as_str().unwrap_or("?"),
            r["preshape"].as_str().unwrap_or(""),
            f(&r["position_error_mm"]),
            f(&r["orientation_error_deg"]),
            format!("{}/{}", r["robot_vfs"], r["human_vfs"]),
            r["replans"],
            r["held"]
                .as_bool()
                .map(|h| if h { "yes" } else { "no" })
                .unwrap_or("-")
        );
    }
    let _ = writeln!(
        s,
        "  {:<15} {:>8} {:>10} {:>10}  schema",
        "channel", "messages", "first s", "last s"
    );
    for (topic, schema) in CHANNELS {
        let ms: Vec<&LoggedMessage> = log.messages.iter().filter(|m| m.topic == topic).collect();
        let a = ms.iter().map(|m| m.log_time).min().unwrap_or(0) as f64 * 1e-9;
        let b = ms.iter().map(|m| m.log_time).max().unwrap_or(0) as f64 * 1e-9;
        let _ = writeln!(
            s,
            "  {topic:<15} {:>8} {a:>10.3} {b:>10.3}  {schema}",
            ms.len()
        );
    }
    let _ = writeln!(
        s,
        "  attachments: {}",
        log.attachments
            .iter()
            .map(|(n, _)| n.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    );
    s
}

/// `export`: joint traces or contacts as CSV or JSON.
pub fn export(log: &TrialLog, what: &str, format: &str) -> Result<String> {
    let msgs: Vec<Value> = log
        .messages
        .iter()
        .filter(|m| {
            m.topic
                == match what {
                    "contacts" => "/contacts",
                    "wrist" => "/wrist",
                    _ => "/joint_states",
                }
        })
        .filter_map(|m| serde_json::from_slice(&m.data).ok())
        .collect();
    if !matches!(what, "joints" | "contacts" | "wrist") || !matches!(format, "csv" | "json") {
        return Err(Error::Usage(format!(
            "export: --what joints|contacts|wrist and --format csv|json (got {what}, {format})"
        )));
    }
    if format == "json" {
        return Ok(crate::error::to_json_pretty(&msgs, "the exported messages")? + "\n");
    }
    let mut s = String::new();
    if what == "joints" {
        if let Some(first) = msgs.first() {
            let names: Vec<String> = first["name"]
                .as_array()
                .map(|a| {
                    a.iter()
                        .filter_map(|x| x.as_str().map(String::from))
                        .collect()
                })
                .unwrap_or_default();
            s.push_str(&format!("t,{}\n", names.join(",")));
        }
        for m in &msgs {
            let q: Vec<String> = m["position"]
                .as_array()
                .map(|a| a.iter().map(|x| x.to_string()).collect())
                .unwrap_or_default();
            s.push_str(&format!("{},{}\n", m["t"], q.join(",")));
        }
    } else if what == "wrist" {
        s.push_str("t,fx_n,fy_n,fz_n,tx_nm,ty_nm,tz_nm,departure_n\n");
        for m in &msgs {
            let a = |k: &str, i: usize| m[k][i].to_string();
            s.push_str(&format!(
                "{},{},{},{},{},{},{},{}\n",
                m["t"],
                a("force", 0),
                a("force", 1),
                a("force", 2),
                a("torque", 0),
                a("torque", 1),
                a("torque", 2),
                m["departure_n"]
                    .as_f64()
                    .map(|v| v.to_string())
                    .unwrap_or_default()
            ));
        }
    } else {
        s.push_str("t,link,finger,x,y,z,nx,ny,nz,force_n\n");
        for m in &msgs {
            for c in m["contacts"].as_array().cloned().unwrap_or_default() {
                let a = |k: &str, i: usize| c[k][i].to_string();
                s.push_str(&format!(
                    "{},{},{},{},{},{},{},{},{},{}\n",
                    m["t"],
                    c["link"].as_str().unwrap_or(""),
                    c["finger"].as_str().unwrap_or(""),
                    a("point", 0),
                    a("point", 1),
                    a("point", 2),
                    a("normal", 0),
                    a("normal", 1),
                    a("normal", 2),
                    c["force_n"]
                ));
            }
        }
    }
    Ok(s)
}
