//! Running a sweep: rayon over trials (one Rapier world each, models shared by `&`), results
//! written per trial and atomically (temp file + rename, record last), so an interrupted sweep
//! keeps every finished trial and `--resume` skips them. Sharding runs a deterministic slice;
//! `merge` joins shard folders into the same report a single run writes.

use super::outputs::write_report;
use super::spec::{Shard, SweepSpec};
use crate::error::{io_err, to_json, to_json_pretty, write_atomic, Error, Result};
use crate::execute::TrialSpec;
use crate::model::Models;
use crate::trial::{Params, SharedReference, TrialOutcome, TrialRecord};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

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
    /// Worker threads (0 = all cores; capped at the cores, [`worker_threads`]).
    pub threads: usize,
    /// Only this shard.
    pub shard: Option<Shard>,
    /// Keep finished trials of an earlier run with the same configuration.
    pub resume: bool,
    /// Write one MCAP log per trial under `logs/`.
    pub logs: bool,
    /// How to show progress on stderr.
    pub progress: Progress,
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

/// The configuration fingerprint of a sweep: its spec, the graspmap version and every input
/// file of `models`.
pub fn config_hash(models: &Models, spec: &SweepSpec) -> Result<String> {
    let spec_json = serde_json::to_vec(spec).map_err(|e| Error::encode("the sweep spec", e))?;
    Ok(models.fingerprint(&[
        ("spec", &spec_json),
        ("version", env!("CARGO_PKG_VERSION").as_bytes()),
    ]))
}

/// Loads the hands and scenes of a sweep.
pub fn load_models(cfg: &SweepConfig) -> Result<Models> {
    Models::load(
        &cfg.hands_dir,
        &cfg.scenes_dir,
        &cfg.spec.hands,
        &cfg.spec.scenes,
    )
}

/// The human references the trials need: one per scene and physics setting (the reference does
/// not depend on the controller), made in parallel.
fn references(
    models: &Models,
    jobs: &[(TrialSpec, Params)],
) -> Result<BTreeMap<(String, String), SharedReference>> {
    let mut keys: BTreeMap<(String, String), Params> = BTreeMap::new();
    for (t, p) in jobs {
        keys.insert(reference_key(t, p)?, *p);
    }
    let keys: Vec<((String, String), Params)> = keys.into_iter().collect();
    Ok(keys
        .par_iter()
        .map(|((scene, sim), p)| {
            let r: SharedReference = crate::trial::reference(models, scene, p)
                .map(Arc::new)
                .map_err(|e| e.to_string());
            ((scene.clone(), sim.clone()), r)
        })
        .collect())
}

/// A reference depends on the scene and the physics settings only.
fn reference_key(t: &TrialSpec, p: &Params) -> Result<(String, String)> {
    Ok((t.scene.clone(), to_json(&p.sim, "simulation parameters")?))
}

fn reference_of<'a>(
    refs: &'a BTreeMap<(String, String), SharedReference>,
    t: &TrialSpec,
    p: &Params,
) -> Result<&'a SharedReference> {
    refs.get(&reference_key(t, p)?)
        .ok_or_else(|| Error::Usage(format!("no human reference made for trial {}", t.id)))
}

/// Runs trials through the one trial door, in parallel on the current rayon pool, each with its
/// parameters; outcomes come back in input order.
pub fn run_trials(models: &Models, jobs: &[(TrialSpec, Params)]) -> Result<Vec<TrialOutcome>> {
    let refs = references(models, jobs)?;
    jobs.par_iter()
        .map(|(t, p)| crate::trial::run_against(models, t, p, reference_of(&refs, t, p)?))
        .collect()
}

/// Every robot hand of `models` on every scene under perfect data (SPEC §5's first experiment),
/// in (hand, scene) order.
pub fn perfect_data(models: &Models, params: &Params) -> Result<Vec<TrialOutcome>> {
    let jobs: Vec<(TrialSpec, Params)> = models
        .hands
        .keys()
        .flat_map(|h| {
            models.scenes.keys().map(move |s| {
                (
                    TrialSpec::single(h, s, crate::execute::ObjectError::NONE, 0, true),
                    *params,
                )
            })
        })
        .collect();
    run_trials(models, &jobs)
}

fn read_record(path: &Path) -> Option<TrialRecord> {
    serde_json::from_slice(&std::fs::read(path).ok()?).ok()
}

/// How a sweep shows progress on stderr.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Progress {
    /// Nothing (library use, tests).
    Off,
    /// An interactive bar (stderr is a terminal).
    Bar,
    /// A plain line at every tenth of the run (stderr is a file or pipe: nohup, Slurm).
    Lines,
}

/// Runs a sweep (or one shard of it) into `cfg.out`.
pub fn run_sweep(cfg: &SweepConfig) -> Result<SweepOutcome> {
    let models = load_models(cfg)?;
    crate::error::refuse_output_among_inputs(
        "--out",
        &cfg.out,
        models.input_files(),
        &[&cfg.hands_dir],
    )?;
    let hash = config_hash(&models, &cfg.spec)?;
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
    write_sweep_json(&cfg.out, &cfg.spec, Some(&hash), cfg.shard)?;

    let slice: Vec<TrialSpec> = cfg
        .spec
        .trials()
        .into_iter()
        .filter(|t| cfg.shard.map(|s| s.owns(t.index)).unwrap_or(true))
        .collect();
    let record_path =
        |t: &TrialSpec| trials_dir.join(format!("{}.json", TrialRecord::file_stem(&t.id)));
    let mut skipped = 0;
    let mut todo: Vec<(TrialSpec, Params)> = Vec::new();
    for t in &slice {
        let rp = record_path(t);
        if cfg.resume {
            if let Some(r) = read_record(&rp) {
                if r.config_hash == hash && r.plan == *t {
                    skipped += 1;
                    continue;
                }
            }
        } else if rp.exists() {
            std::fs::remove_file(&rp).map_err(|e| io_err(&rp, e))?;
        }
        let p = cfg.spec.params_for(t).map_err(Error::Usage)?;
        todo.push((t.clone(), p));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(worker_threads(cfg.threads))
        .build()
        .map_err(|e| Error::Usage(format!("thread pool: {e}")))?;
    let bar = if cfg.progress == Progress::Bar {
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
    bar.set_message("0");
    let failed_now = std::sync::atomic::AtomicUsize::new(0);
    let done_now = std::sync::atomic::AtomicUsize::new(0);
    let t_start = std::time::Instant::now();
    let meta = crate::log::LogMeta {
        sweep_spec: to_json(&cfg.spec, "the sweep spec")?,
        config_hash: hash,
        extra: Default::default(),
    };
    let check = cfg.spec.timestep_check;
    let results: Vec<Result<()>> = pool.install(|| {
        // The references of both settings when every trial is checked at half the timestep.
        let mut ref_jobs = todo.clone();
        if check {
            ref_jobs.extend(todo.iter().map(|(t, p)| (t.clone(), p.at_half_timestep())));
        }
        let refs = match references(&models, &ref_jobs) {
            Ok(r) => r,
            Err(e) => return vec![Err(e)],
        };
        todo.par_iter()
            .map(|(t, p)| {
                let logs = cfg.logs.then_some(logs_dir.as_path());
                let mut rec =
                    run_and_record(&models, t, p, reference_of(&refs, t, p)?, logs, &meta)?;
                if check && rec.status.is_ok() {
                    let ph = p.at_half_timestep();
                    let o =
                        crate::trial::run_against(&models, t, &ph, reference_of(&refs, t, &ph)?)?;
                    let half = TrialRecord::of(&o, &meta.config_hash);
                    rec.half_timestep = Some(super::criterion::half_timestep(&rec, &half));
                }
                if !rec.status.is_ok() {
                    let n = failed_now.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                    bar.set_message(n.to_string());
                }
                // The record is written last: its presence marks the trial complete.
                write_atomic(
                    &record_path(t),
                    to_json_pretty(&rec, "a trial record")?.as_bytes(),
                )?;
                bar.inc(1);
                let done = done_now.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                // Logs of piped, nohup and Slurm runs: a plain line at every tenth of the run.
                let total = todo.len();
                if cfg.progress == Progress::Lines
                    && (done == total || (done * 10 / total) != ((done - 1) * 10 / total))
                {
                    eprintln!(
                        "progress: {done}/{total} trials, {} failed, {:.1} s",
                        failed_now.load(std::sync::atomic::Ordering::Relaxed),
                        t_start.elapsed().as_secs_f64()
                    );
                }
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
        .filter_map(|t| read_record(&record_path(t)))
        .collect();
    let failed = records.iter().filter(|r| !r.status.is_ok()).count();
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

/// One trial through the door, its log (when `logs_dir` is given) and its record.
fn run_and_record(
    models: &Models,
    t: &TrialSpec,
    p: &Params,
    reference: &SharedReference,
    logs_dir: Option<&Path>,
    meta: &crate::log::LogMeta,
) -> Result<TrialRecord> {
    let o = crate::trial::run_against(models, t, p, reference)?;
    if let (Some(dir), Some(_), Some(_)) = (logs_dir, &o.trial, &o.reference) {
        let path = dir.join(format!("{}.mcap", TrialRecord::file_stem(&t.id)));
        write_atomic(&path, &crate::log::write(&o, models, meta)?)?;
    }
    Ok(TrialRecord::of(&o, &meta.config_hash))
}

/// `sweep.json`: the spec, the configuration hash, the graspmap version and the shard.
fn write_sweep_json(
    out: &Path,
    spec: &SweepSpec,
    hash: Option<&String>,
    shard: Option<Shard>,
) -> Result<()> {
    let v = serde_json::json!({ "spec": spec, "config_hash": hash, "graspmap": env!("CARGO_PKG_VERSION"), "shard": shard });
    write_atomic(
        &out.join("sweep.json"),
        to_json_pretty(&v, "sweep.json")?.as_bytes(),
    )
}

/// A sweep folder's `sweep.json`: its spec and configuration hash.
pub fn read_sweep_json(dir: &Path) -> Result<(SweepSpec, String)> {
    let sj = dir.join("sweep.json");
    let v: serde_json::Value = crate::error::read_json(&sj)?;
    let s: SweepSpec =
        serde_json::from_value(v["spec"].clone()).map_err(|e| Error::parse(&sj, e))?;
    Ok((s, v["config_hash"].as_str().unwrap_or_default().to_string()))
}

/// Joins shard folders into `out`: copies their trial records (and logs) and writes the report.
/// Fails if a trial of the spec is missing or two shards disagree on the configuration.
pub fn merge(shards: &[PathBuf], out: &Path) -> Result<usize> {
    for d in shards {
        crate::error::refuse_input_as_output(
            "--out",
            out,
            d,
            &format!("the shard folder {} (merge into a new folder)", d.display()),
        )?;
    }
    let mut spec: Option<SweepSpec> = None;
    let mut hash: Option<String> = None;
    let mut records: BTreeMap<usize, TrialRecord> = BTreeMap::new();
    for d in shards {
        let sj = d.join("sweep.json");
        let (s, h) = read_sweep_json(d)?;
        if spec.as_ref().is_some_and(|x| *x != s) || hash.as_ref().is_some_and(|x| *x != h) {
            return Err(Error::invalid(
                &sj,
                "spec/config_hash",
                "shards come from different sweeps or configurations",
            ));
        }
        spec = Some(s);
        hash = Some(h.clone());
        let mut files: Vec<PathBuf> = std::fs::read_dir(d.join("trials"))
            .map_err(|e| io_err(&d.join("trials"), e))?
            .filter_map(|e| e.ok())
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|e| e == "json"))
            .collect();
        files.sort();
        for f in files {
            let r: TrialRecord = crate::error::read_json(&f)?;
            if r.config_hash != h {
                return Err(Error::invalid(
                    &f,
                    "config_hash",
                    format!(
                        "record of configuration {} in a shard of configuration {h} (left from an older run? re-run that shard with --resume)",
                        r.config_hash
                    ),
                ));
            }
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
            to_json_pretty(r, "a trial record")?.as_bytes(),
        )?;
    }
    write_sweep_json(out, &spec, hash.as_ref(), None)?;
    write_report(out, &spec, &recs)?;
    Ok(recs.len())
}

/// The number of worker threads for a request: 0 = one per core; a request above the machine's
/// available parallelism is capped to it (physics trials are CPU-bound: more threads than cores
/// only add memory and switching), with a warning on stderr.
pub fn worker_threads(requested: usize) -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if requested > cores {
        eprintln!("warning: --threads {requested} capped to the {cores} available cores");
        cores
    } else {
        requested
    }
}
