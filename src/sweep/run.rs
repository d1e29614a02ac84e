//! Running a sweep: rayon over trials (one Rapier world each, models shared by `&`), results
//! written per trial and atomically (temp file + rename, record last), so an interrupted sweep
//! keeps every finished trial and `--resume` skips them. Sharding runs a deterministic slice;
//! `merge` joins shard folders into the same report a single run writes.

use super::record::TrialRecord;
use super::report::write_report;
use super::spec::{fnv1a, PlannedTrial, Shard, SweepSpec};
use crate::error::{Error, Result};
use crate::execute::{run_human_reference, run_trial, ControllerParams, Trial, TrialSpec};
use crate::model::{HandModel, Scene};
use crate::sim::SimParams;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Everything a sweep run needs, resolved.
#[derive(Clone, Debug)]
pub struct SweepConfig {
    /// The spec.
    pub spec: SweepSpec,
    /// Hands folder.
    pub hands_dir: PathBuf,
    /// Scenes folder.
    pub scenes_dir: PathBuf,
    /// Output folder.
    pub out: PathBuf,
    /// Worker threads (0 = all cores).
    pub threads: usize,
    /// Only this shard.
    pub shard: Option<Shard>,
    /// Keep finished trials of an earlier run with the same configuration.
    pub resume: bool,
    /// Write one MCAP log per trial under `logs/`.
    pub logs: bool,
    /// Draw a progress bar on stderr.
    pub progress: bool,
}

/// What a sweep did.
#[derive(Clone, Debug)]
pub struct SweepOutcome {
    /// Trials in this run's slice.
    pub planned: usize,
    /// Trials run now.
    pub ran: usize,
    /// Trials kept from an earlier run (`--resume`).
    pub skipped: usize,
    /// Trials that failed (in the whole slice).
    pub failed: usize,
}

/// Models loaded once and shared by every trial.
pub struct SweepModels {
    /// Robot hands by name.
    pub hands: BTreeMap<String, HandModel>,
    /// The human hand (references).
    pub human: HandModel,
    /// Scenes by stem.
    pub scenes: BTreeMap<String, Scene>,
    /// Configuration fingerprint (hex).
    pub config_hash: String,
}

fn io_err(path: &Path, err: std::io::Error) -> Error {
    Error::Io {
        path: path.to_path_buf(),
        err,
    }
}

/// Writes `bytes` to `path` atomically: a temp file in the same folder, then a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = path.with_extension(format!(
        "{}.tmp",
        path.extension().and_then(|e| e.to_str()).unwrap_or("")
    ));
    std::fs::write(&tmp, bytes).map_err(|e| io_err(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| io_err(path, e))
}

fn add_dir_files(dir: &Path, parts: &mut Vec<(String, Vec<u8>)>) {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok())
                .map(|e| e.path())
                .filter(|p| p.is_file())
                .collect()
        })
        .unwrap_or_default();
    files.sort();
    for f in files {
        if let Ok(b) = std::fs::read(&f) {
            parts.push((f.display().to_string(), b));
        }
    }
}

/// Loads hands, the human hand and scenes; computes the configuration fingerprint.
pub fn load_models(cfg: &SweepConfig) -> Result<SweepModels> {
    let mut hands = BTreeMap::new();
    let mut parts: Vec<(String, Vec<u8>)> = vec![
        (
            "spec".into(),
            serde_json::to_vec(&cfg.spec).unwrap_or_default(),
        ),
        (
            "version".into(),
            env!("CARGO_PKG_VERSION").as_bytes().to_vec(),
        ),
    ];
    for h in &cfg.spec.hands {
        let dir = crate::model::hand::resolve_hand_dir(&cfg.hands_dir, h)?;
        add_dir_files(&dir, &mut parts);
        hands.insert(h.clone(), HandModel::load(&dir)?);
    }
    let human_dir = cfg.hands_dir.join("human");
    add_dir_files(&human_dir, &mut parts);
    let human = HandModel::load(&human_dir)?;
    let mut scenes = BTreeMap::new();
    for s in &cfg.spec.scenes {
        let p = cfg.scenes_dir.join(format!("{s}.json"));
        if !p.is_file() {
            return Err(Error::Usage(format!(
                "unknown scene '{s}': {} not found",
                p.display()
            )));
        }
        let sc = Scene::load(&p)?;
        if let Ok(b) = std::fs::read(&p) {
            parts.push((p.display().to_string(), b));
        }
        for o in std::iter::once(&sc.object).chain(sc.fixtures.iter().map(|(f, _)| f)) {
            for q in [o.path.clone(), o.path.with_extension("json")] {
                if let Ok(b) = std::fs::read(&q) {
                    parts.push((q.display().to_string(), b));
                }
            }
        }
        scenes.insert(s.clone(), sc);
    }
    // Paths differ between machines; hash file names (not folders) and contents.
    let flat: Vec<Vec<u8>> = parts
        .iter()
        .flat_map(|(n, b)| {
            [
                Path::new(n)
                    .file_name()
                    .map(|f| f.to_string_lossy().as_bytes().to_vec())
                    .unwrap_or_default(),
                b.clone(),
            ]
        })
        .collect();
    let refs: Vec<&[u8]> = flat.iter().map(|v| v.as_slice()).collect();
    Ok(SweepModels {
        hands,
        human,
        scenes,
        config_hash: format!("{:016x}", fnv1a(&refs)),
    })
}

/// Runs one planned trial against its human reference; never panics, never aborts the sweep.
pub fn run_planned(
    m: &SweepModels,
    p: &PlannedTrial,
    reference: &std::result::Result<Trial, String>,
    hold: bool,
    sim: &SimParams,
    cp: &ControllerParams,
) -> (TrialRecord, Option<Trial>) {
    let hand = &m.hands[&p.hand];
    let scene = &m.scenes[&p.scene];
    let spec = TrialSpec {
        hand: p.hand.clone(),
        scene: p.scene.clone(),
        object_error: p.object_error,
        seed: p.seed,
        hold_test: hold,
    };
    let hc = crate::execute::trial::human_grasp_centre(Some(&m.human), scene.grasp);
    let r = match reference {
        Ok(r) => r,
        Err(e) => {
            return (
                TrialRecord::failed(
                    p,
                    &m.config_hash,
                    scene.grasp.id(),
                    format!("human reference failed: {e}"),
                ),
                None,
            )
        }
    };
    match run_trial(hand, scene, &spec, hc, sim, cp) {
        Ok(t) => match (
            crate::vf::decompose(&t.contact_set),
            crate::vf::decompose(&r.contact_set),
        ) {
            (Ok(a), Ok(b)) => {
                let cmp = crate::vf::compare(&a, &b);
                (TrialRecord::ok(p, &m.config_hash, &t, &a, &cmp), Some(t))
            }
            (Err(e), _) | (_, Err(e)) => (
                TrialRecord::failed(
                    p,
                    &m.config_hash,
                    scene.grasp.id(),
                    format!("VF evaluation: {e}"),
                ),
                Some(t),
            ),
        },
        Err(e) => (
            TrialRecord::failed(p, &m.config_hash, scene.grasp.id(), e.to_string()),
            None,
        ),
    }
}

fn read_record(path: &Path) -> Option<TrialRecord> {
    serde_json::from_slice(&std::fs::read(path).ok()?).ok()
}

/// Runs a sweep (or one shard of it) into `cfg.out`.
pub fn run_sweep(cfg: &SweepConfig) -> Result<SweepOutcome> {
    let models = load_models(cfg)?;
    let trials_dir = cfg.out.join("trials");
    let logs_dir = cfg.out.join("logs");
    for d in [&cfg.out, &trials_dir] {
        std::fs::create_dir_all(d).map_err(|e| io_err(d, e))?;
    }
    if cfg.logs {
        std::fs::create_dir_all(&logs_dir).map_err(|e| io_err(&logs_dir, e))?;
    }
    // Probe writability before spending minutes of simulation.
    write_atomic(&cfg.out.join(".write-test"), b"ok")?;
    let _ = std::fs::remove_file(cfg.out.join(".write-test"));
    let sweep_json = serde_json::json!({ "spec": cfg.spec, "config_hash": models.config_hash, "graspmap": env!("CARGO_PKG_VERSION"), "shard": cfg.shard });
    write_atomic(
        &cfg.out.join("sweep.json"),
        serde_json::to_string_pretty(&sweep_json)
            .unwrap_or_default()
            .as_bytes(),
    )?;

    let all = cfg.spec.trials();
    let slice: Vec<PlannedTrial> = all
        .into_iter()
        .filter(|t| cfg.shard.map(|s| s.owns(t.index)).unwrap_or(true))
        .collect();
    let record_path =
        |p: &PlannedTrial| trials_dir.join(format!("{}.json", TrialRecord::file_stem(&p.id)));
    let mut skipped = 0;
    let mut todo = Vec::new();
    for p in &slice {
        let rp = record_path(p);
        if cfg.resume {
            if let Some(r) = read_record(&rp) {
                if r.config_hash == models.config_hash && r.plan == *p {
                    skipped += 1;
                    continue;
                }
            }
        } else if rp.exists() {
            std::fs::remove_file(&rp).map_err(|e| io_err(&rp, e))?;
        }
        todo.push(p.clone());
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(cfg.threads)
        .build()
        .map_err(|e| Error::Usage(format!("thread pool: {e}")))?;
    let sim = SimParams::default();
    let cp = ControllerParams::default();
    let bar = if cfg.progress {
        indicatif::ProgressBar::new(todo.len() as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} trials, {msg} failed, ETA {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let failed_now = std::sync::atomic::AtomicUsize::new(0);
    let scenes_needed: Vec<String> = todo
        .iter()
        .map(|p| p.scene.clone())
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    let results: Vec<Result<()>> = pool.install(|| {
        let refs: BTreeMap<String, std::result::Result<Trial, String>> = scenes_needed
            .par_iter()
            .map(|s| {
                (
                    s.clone(),
                    run_human_reference(&models.human, &models.scenes[s], &sim)
                        .map_err(|e| e.to_string()),
                )
            })
            .collect();
        todo.par_iter()
            .map(|p| {
                let (rec, trial) =
                    run_planned(&models, p, &refs[&p.scene], cfg.spec.hold_test, &sim, &cp);
                if cfg.logs {
                    if let (Some(t), Ok(r)) = (&trial, &refs[&p.scene]) {
                        let path = logs_dir.join(format!("{}.mcap", TrialRecord::file_stem(&p.id)));
                        let bytes = crate::log::write_trial_log(
                            &models,
                            cfg,
                            p,
                            &rec,
                            t,
                            r,
                            &crate::log::LogParams {
                                sim,
                                controller: cp,
                                extra: Default::default(),
                            },
                        )?;
                        write_atomic(&path, &bytes)?;
                    }
                }
                if rec.status != "ok" {
                    let n = failed_now.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                    bar.set_message(n.to_string());
                }
                // The record is written last: its presence marks the trial complete.
                write_atomic(
                    &record_path(p),
                    serde_json::to_string_pretty(&rec)
                        .map_err(|e| Error::Sim(e.to_string()))?
                        .as_bytes(),
                )?;
                bar.inc(1);
                Ok(())
            })
            .collect()
    });
    bar.finish_and_clear();
    for r in results {
        r?;
    }
    let records: Vec<TrialRecord> = slice
        .iter()
        .filter_map(|p| read_record(&record_path(p)))
        .collect();
    let failed = records.iter().filter(|r| r.status != "ok").count();
    if cfg.shard.is_none() {
        write_report(&cfg.out, &cfg.spec, &records)?;
    }
    Ok(SweepOutcome {
        planned: slice.len(),
        ran: todo.len(),
        skipped,
        failed,
    })
}

/// Joins shard folders into `out`: copies their trial records (and logs) and writes the report.
/// Fails if a trial of the spec is missing or two shards disagree on the configuration.
pub fn merge(shards: &[PathBuf], out: &Path) -> Result<usize> {
    let mut spec: Option<SweepSpec> = None;
    let mut hash: Option<String> = None;
    let mut records: BTreeMap<usize, TrialRecord> = BTreeMap::new();
    for d in shards {
        let sj = d.join("sweep.json");
        let v: serde_json::Value = crate::error::read_json(&sj)?;
        let s: SweepSpec =
            serde_json::from_value(v["spec"].clone()).map_err(|e| Error::parse(&sj, e))?;
        let h = v["config_hash"].as_str().unwrap_or_default().to_string();
        if spec.as_ref().is_some_and(|x| *x != s) || hash.as_ref().is_some_and(|x| *x != h) {
            return Err(Error::invalid(
                &sj,
                "spec/config_hash",
                "shards come from different sweeps or configurations",
            ));
        }
        spec = Some(s);
        hash = Some(h);
        let mut files: Vec<PathBuf> = std::fs::read_dir(d.join("trials"))
            .map_err(|e| io_err(&d.join("trials"), e))?
            .filter_map(|e| e.ok())
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|e| e == "json"))
            .collect();
        files.sort();
        for f in files {
            let r: TrialRecord = crate::error::read_json(&f)?;
            records.insert(r.plan.index, r);
        }
    }
    let spec = spec.ok_or_else(|| Error::Usage("merge needs at least one shard folder".into()))?;
    let all = spec.trials();
    if let Some(missing) = all.iter().find(|p| !records.contains_key(&p.index)) {
        return Err(Error::Usage(format!(
            "merge: trial '{}' is in no shard (run the missing shard or --resume it)",
            missing.id
        )));
    }
    let trials_dir = out.join("trials");
    std::fs::create_dir_all(&trials_dir).map_err(|e| io_err(&trials_dir, e))?;
    for d in shards {
        let logs = d.join("logs");
        if logs.is_dir() {
            let dst = out.join("logs");
            std::fs::create_dir_all(&dst).map_err(|e| io_err(&dst, e))?;
            for e in std::fs::read_dir(&logs)
                .map_err(|e| io_err(&logs, e))?
                .filter_map(|e| e.ok())
            {
                let to = dst.join(e.file_name());
                if e.path() != to {
                    std::fs::copy(e.path(), &to).map_err(|er| io_err(&to, er))?;
                }
            }
        }
    }
    let recs: Vec<TrialRecord> = all.iter().map(|p| records[&p.index].clone()).collect();
    for r in &recs {
        write_atomic(
            &trials_dir.join(format!("{}.json", TrialRecord::file_stem(&r.plan.id))),
            serde_json::to_string_pretty(r)
                .map_err(|e| Error::Sim(e.to_string()))?
                .as_bytes(),
        )?;
    }
    let sweep_json = serde_json::json!({ "spec": spec, "config_hash": hash, "graspmap": env!("CARGO_PKG_VERSION"), "shard": null });
    write_atomic(
        &out.join("sweep.json"),
        serde_json::to_string_pretty(&sweep_json)
            .unwrap_or_default()
            .as_bytes(),
    )?;
    write_report(out, &spec, &recs)?;
    Ok(recs.len())
}
