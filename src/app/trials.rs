//! Commands that run trials: `close`, `demo`, `run`, `sweep`, `merge`.

use super::models::{files_in, hand_dirs, validate_all};
use crate::cli::{CloseArgs, RunArgs, SweepArgs};
use crate::error::{to_json_pretty, Error, Result};
use crate::execute::{ObjectError, TrialSpec};
use crate::math::Pose;
use crate::model::hand::resolve_hand_dir;
use crate::model::models::HUMAN;
use crate::model::{HandModel, Models, ObjectModel};
use crate::sim::demo::{run_close, CloseResult, Placement};
use crate::sim::SimParams;
use crate::trial::{Params, Status, TrialOutcome, TrialRecord};
use std::path::{Path, PathBuf};

/// Loads the table for a close demo: explicit, else `table.urdf` beside the object.
fn table_for(object: &Path, table: Option<&PathBuf>) -> Result<Vec<(ObjectModel, Pose)>> {
    let p = match table {
        Some(p) => Some(p.clone()),
        None => {
            let t = object.parent().unwrap_or(Path::new(".")).join("table.urdf");
            t.is_file().then_some(t)
        }
    };
    Ok(match p {
        Some(p) => vec![(ObjectModel::load(&p)?, Pose::IDENTITY)],
        None => vec![],
    })
}

/// `close`: exit 1 if nothing touched or hand links touched each other.
pub(super) fn close(hands_dir: &Path, a: &CloseArgs) -> Result<i32> {
    let gap_mm = a.gap_mm;
    let hand = HandModel::load(&resolve_hand_dir(hands_dir, &a.hand)?)?;
    let obj = ObjectModel::load(&a.object)?;
    let fixtures = table_for(&a.object, a.table.as_ref())?;
    if !gap_mm.is_finite() || gap_mm.abs() > 1000.0 {
        return Err(Error::Usage(format!(
            "--gap-mm must be a finite number within ±1000 mm, got {gap_mm}"
        )));
    }
    let r = run_close(
        &hand,
        &a.preshape,
        &obj,
        &fixtures,
        a.placement.into(),
        gap_mm / 1e3,
        &SimParams::default(),
    )?;
    if a.json {
        println!("{}", to_json_pretty(&r, "the close result")?);
    } else {
        print!("{r}");
    }
    Ok(close_failed(&r) as i32)
}

fn close_failed(r: &CloseResult) -> bool {
    r.contacts.is_empty()
}

/// `demo`: validate everything, a close demo per hand, the perfect-data table.
pub(super) fn demo(hands_dir: &Path, objects_dir: &Path, scenes_dir: &Path) -> Result<i32> {
    let (n_files, mut failed) = validate_all(hands_dir, objects_dir, scenes_dir)?;
    let cyl = objects_dir.join("large_cylinder.urdf");
    for (h, p) in [
        ("barrett", "wrap"),
        ("karlsruhe", "power"),
        ("human", "large_diameter"),
    ] {
        let dir = hands_dir.join(h);
        if !dir.is_dir() || !cyl.is_file() {
            continue;
        }
        let hand = HandModel::load(&dir)?;
        let obj = ObjectModel::load(&cyl)?;
        let r = run_close(
            &hand,
            p,
            &obj,
            &table_for(&cyl, None)?,
            Placement::Side,
            0.002,
            &SimParams::default(),
        )?;
        print!("{r}");
        failed += close_failed(&r) as usize;
    }
    failed += perfect_data_table(hands_dir, scenes_dir)?;
    println!("demo: {n_files} files validated, {failed} failures");
    Ok((failed > 0) as i32)
}

/// Every robot hand × shipped scene under perfect data, with the VF errors against the human
/// reference, as a table. Returns the number of failures.
fn perfect_data_table(hands_dir: &Path, scenes_dir: &Path) -> Result<usize> {
    let hands: Vec<String> = hand_dirs(hands_dir)
        .iter()
        .filter(|d| !d.ends_with(HUMAN))
        .filter_map(|d| d.file_name().map(|f| f.to_string_lossy().into_owned()))
        .collect();
    let mut models = Models::with_human(hands_dir, &hands)?;
    for p in files_in(scenes_dir, "json") {
        models.add_scene(&p)?;
    }
    let outcomes = crate::sweep::perfect_data(&models, &Params::default())?;
    println!("\nperfect data: every hand x scene, VF errors against the human reference");
    println!(
        "{:<10} {:<15} {:<15} {:<5} {:<13} {:>3} {:<38} {:>5} {:>8} {:>8} {:>7}",
        "hand",
        "scene",
        "preshape",
        "appr",
        "first touch",
        "rp",
        "fingers in contact",
        "hold",
        "pos mm",
        "ori deg",
        "VF r/h"
    );
    let mut failed = 0;
    for o in &outcomes {
        failed += print_perfect_row(o) as usize;
    }
    Ok(failed)
}

/// One row of the perfect-data table; `true` when the trial counts as a failure.
fn print_perfect_row(o: &TrialOutcome) -> bool {
    let (Some(t), Some(e)) = (
        &o.trial,
        o.trial.as_ref().and_then(|t| t.execution.as_ref()),
    ) else {
        let why = match &o.status {
            Status::Failed { reason, .. } => reason.clone(),
            Status::Ok => "no robot trial".into(),
        };
        println!("{:<10} {:<15} error: {why}", o.spec.hand, o.spec.scene);
        return true;
    };
    let cmp = o.comparison.as_ref();
    let fmt = |v: Option<f64>| v.map(|x| format!("{x:.1}")).unwrap_or_else(|| "-".into());
    println!(
        "{:<10} {:<15} {:<15} {:<5} {:<13} {:>3} {:<38} {:>5} {:>8} {:>8} {:>7}",
        o.spec.hand,
        o.spec.scene,
        e.preshape,
        format!("{:?}", e.approach).to_lowercase(),
        e.first_touch
            .as_ref()
            .map(|f| f.link.as_str())
            .unwrap_or("-"),
        e.replans.len(),
        t.fingers_in_contact().join(","),
        t.hold
            .as_ref()
            .map(|h| if h.held { "yes" } else { "no" })
            .unwrap_or("-"),
        fmt(cmp.and_then(|c| c.position_error_mm)),
        fmt(cmp.and_then(|c| c.orientation_error_deg)),
        cmp.map(|c| format!("{}/{}", c.robot_vfs, c.human_vfs))
            .unwrap_or_default()
    );
    t.flags.blow_up || t.fingers_in_contact().len() < 2
}

/// `run`: one trial through the trial door (`--hand human`: the human reference itself).
pub(super) fn run_one(hands_dir: &Path, a: &RunArgs) -> Result<i32> {
    let err = ObjectError::parse(&a.object_error).map_err(Error::Usage)?;
    let (mut models, hand) = Models::with_hand(hands_dir, &a.hand)?;
    let scene = models.add_scene(&a.scene)?;
    if let Some(o) = &a.out {
        crate::error::refuse_output_among_inputs("--out", o, models.input_files(), &[hands_dir])?;
    }
    let spec = TrialSpec::single(&hand, &scene, err, a.seed, !a.no_hold);
    let params = super::params_from_flags(&a.params)?;
    if a.check_timestep && hand == HUMAN {
        return Err(Error::Usage(
            "--check-timestep compares a robot trial with its human reference; the human hand has none"
                .into(),
        ));
    }
    let o = crate::trial::run(&models, &spec, &params)?;
    let Some(trial) = &o.trial else {
        let why = match &o.status {
            Status::Failed { reason, .. } => reason.clone(),
            Status::Ok => "no trial".into(),
        };
        return Err(Error::Sim(format!("trial {}: {why}", spec.id)));
    };
    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir).map_err(|e| crate::error::io_err(dir, e))?;
        let write =
            |name: &str, v: String| crate::error::write_atomic(&dir.join(name), v.as_bytes());
        write("trial.json", to_json_pretty(trial, "trial.json")?)?;
        if let (Some(e), Ok(h)) = (&trial.execution, models.hand(&hand)) {
            let plan = crate::execute::plan::plan_of(h, e);
            write("plan.json", to_json_pretty(&plan, "plan.json")?)?;
        }
    }
    if a.json {
        println!("{}", to_json_pretty(trial, "the trial")?);
    } else {
        print!("{}", o.describe());
    }
    if a.check_timestep {
        let oh = crate::trial::run(&models, &spec, &params.at_half_timestep())?;
        let (rm, rh) = (TrialRecord::of(&o, ""), TrialRecord::of(&oh, ""));
        println!(
            "{}",
            timestep_verdict(&rm, &crate::sweep::criterion::half_timestep(&rm, &rh))
        );
    }
    Ok(trial.flags.blow_up as i32)
}

/// One line: what the trial came to at dt and at dt/2, and whether the result survives.
fn timestep_verdict(r: &TrialRecord, h: &crate::trial::HalfTimestep) -> String {
    format!(
        "timestep check: {} -> {}",
        crate::sweep::criterion::both_settings(r, h, 3),
        if h.survives {
            "survives (the result counts)"
        } else {
            "does not survive (unresolved: a table would leave it out)"
        }
    )
}

/// `sweep [SPEC]`: exit 1 if a trial failed.
pub(super) fn sweep(hands_dir: &Path, a: &SweepArgs) -> Result<i32> {
    let spec = match &a.spec {
        Some(p) => crate::sweep::SweepSpec::load(p)?,
        None => crate::sweep::SweepSpec::default_spec(),
    };
    let shard = a
        .shard
        .as_deref()
        .map(crate::sweep::Shard::parse)
        .transpose()
        .map_err(Error::Usage)?;
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results").join(&spec.name));
    let cfg = crate::sweep::SweepConfig {
        spec,
        hands_dir: hands_dir.to_path_buf(),
        scenes_dir: a.scenes_dir.to_path_buf(),
        out: out.clone(),
        threads: a.threads,
        shard,
        resume: a.resume,
        logs: !a.no_logs,
        progress: if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
            crate::sweep::run::Progress::Bar
        } else {
            crate::sweep::run::Progress::Lines
        },
    };
    let t0 = std::time::Instant::now();
    let o = crate::sweep::run_sweep(&cfg)?;
    if let (Some(sh), 0) = (shard, o.planned) {
        eprintln!(
            "note: shard {}/{} holds no trials: the sweep has {} trial(s), dealt round-robin to {} shards",
            sh.k,
            sh.n,
            cfg.spec.count_trials(),
            sh.n
        );
    }
    println!(
        "sweep '{}': {} trials in this run ({} run now, {} kept from before), {} failed, {:.1} s wall; results in {}",
        cfg.spec.name,
        o.planned,
        o.ran,
        o.skipped,
        o.failed,
        t0.elapsed().as_secs_f64(),
        out.display()
    );
    Ok((o.failed > 0) as i32)
}

/// `merge SHARD... --out DIR`.
pub(super) fn merge(shards: &[PathBuf], out: &Path) -> Result<i32> {
    let n = crate::sweep::merge(shards, out)?;
    println!(
        "merged {n} trials from {} shards into {}",
        shards.len(),
        out.display()
    );
    Ok(0)
}

/// Keeps only `only` of a spec's `names` (all of them when `only` is empty); a name the spec
/// does not have is a usage error that lists the ones it has.
fn restrict(
    names: &mut Vec<String>,
    only: &[String],
    flag: &str,
    noun: &str,
    spec: &str,
) -> Result<()> {
    if let Some(n) = only.iter().find(|n| !names.contains(n)) {
        return Err(Error::Usage(format!(
            "{flag} {n}: sweep '{spec}' has no such {noun} (its {noun}s: {})",
            names.join(", ")
        )));
    }
    if !only.is_empty() {
        names.retain(|n| only.contains(n));
    }
    Ok(())
}

/// `converge [SPEC]`: exit 1 unless every trial converged. `--out`, `--json` (outputs) and
/// `--compare` (an earlier study's JSON, read only).
pub(super) fn converge(
    hands_dir: &Path,
    spec: Option<&Path>,
    [out, json, compare]: [Option<&Path>; 3],
    scenes_dir: &Path,
    threads: usize,
    [only_hands, only_scenes]: [&[String]; 2],
    params: &[(String, String)],
) -> Result<i32> {
    if let (Some(o), Some(j)) = (out, json) {
        if crate::error::resolved_path(o) == crate::error::resolved_path(j) {
            return Err(Error::Usage(format!(
                "--json {} is also --out: give the table and the JSON different files",
                j.display()
            )));
        }
    }
    if let Some(p) = spec {
        if let Some(o) = out {
            crate::error::refuse_input_as_output("--out", o, p, "the sweep spec")?;
        }
        if let Some(j) = json {
            crate::error::refuse_input_as_output("--json", j, p, "the sweep spec")?;
        }
    }
    // The earlier study is read (and checked) before hours of physics, and never written.
    let earlier = match compare {
        Some(c) => {
            for (flag, o) in [("--out", out), ("--json", json)] {
                if let Some(o) = o {
                    crate::error::refuse_input_as_output(flag, o, c, "the --compare study")?;
                }
            }
            let v: serde_json::Value = crate::error::read_json(c)?;
            let e = crate::sweep::convergence::EarlierStudy::from_json(&v).map_err(|reason| {
                Error::Parse {
                    path: c.to_path_buf(),
                    reason,
                }
            })?;
            Some((c, e))
        }
        None => None,
    };
    let mut spec = match spec {
        Some(p) => crate::sweep::SweepSpec::load(p)?,
        None => crate::sweep::SweepSpec::default_spec(),
    };
    for (k, v) in params {
        spec.params
            .insert(k.clone(), crate::trial::params::value_of(v));
    }
    if !params.is_empty() {
        crate::trial::Params::default()
            .with(&spec.params)
            .map_err(|e| Error::Usage(format!("--param: {e}")))?;
    }
    restrict(&mut spec.hands, only_hands, "--hand", "hand", &spec.name)?;
    restrict(
        &mut spec.scenes,
        only_scenes,
        "--scene",
        "scene",
        &spec.name,
    )?;
    if spec.repeats > 1 && spec.repeat_jitter.is_none() {
        eprintln!(
            "warning: '{}' repeats every condition {} times without repeat_jitter: the runs are copies, so each ensemble counts one run {} times",
            spec.name, spec.repeats, spec.repeats
        );
    }
    let models = Models::load(hands_dir, scenes_dir, &spec.hands, &spec.scenes)?;
    if let Some(o) = out {
        crate::error::refuse_output_among_inputs("--out", o, models.input_files(), &[hands_dir])?;
    }
    if let Some(j) = json {
        crate::error::refuse_output_among_inputs("--json", j, models.input_files(), &[hands_dir])?;
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(crate::sweep::run::worker_threads(threads))
        .build()
        .map_err(|e| Error::Usage(format!("thread pool: {e}")))?;
    let t0 = std::time::Instant::now();
    let study = pool.install(|| crate::sweep::convergence::study(&models, &spec))?;
    let mut md = study.markdown();
    if !spec.params.is_empty() {
        // The study's "defaults" column is the spec's parameters: say which.
        let set: Vec<String> = spec
            .params
            .iter()
            .map(|(k, v)| format!("{k} = {v}"))
            .collect();
        md = format!("Parameters over the defaults: {}.\n\n{md}", set.join(", "));
    }
    let diff = earlier.as_ref().map(|(c, e)| {
        let d = e.diff(&study);
        md.push_str(&format!("\n{}", d.markdown(&c.display().to_string())));
        (c, d)
    });
    print!("{md}");
    if let Some(o) = out {
        crate::error::write_atomic(o, md.as_bytes())?;
        println!("wrote {}", o.display());
    }
    if let Some(j) = json {
        let mut doc = serde_json::json!({
            "sweep": spec.name,
            "params": spec.params,
            "study": study,
            "ensembles": study.ensembles(),
            "hand_scenes": study.hand_scenes(),
        });
        if let Some((c, d)) = &diff {
            doc["compare"] = serde_json::json!({ "earlier": c.display().to_string(), "diff": d });
        }
        let text = crate::error::to_json_pretty(&doc, &j.display().to_string())?;
        crate::error::write_atomic(j, text.as_bytes())?;
        println!("wrote {}", j.display());
    }
    let (c, n) = study.converged();
    let (k, kc) = study.knife_edges();
    let agree = |g: &[crate::sweep::convergence::Group]| {
        format!("{} of {}", g.iter().filter(|g| g.agrees).count(), g.len())
    };
    let ens = study.ensembles();
    let ens = if ens.is_empty() {
        String::new()
    } else {
        format!("; ensembles agree {}", agree(&ens))
    };
    let (rc, _) = study.robot_converged();
    let (hc, hn) = study.references_converged();
    println!(
        "converge '{}': {c} of {n} trials converged ({rc} against the defaults' human reference); {k} knife edges ({kc} of them converged){ens}; hand x scene rows agree {}; human references converge {hc} of {hn}, {:.1} s wall",
        spec.name,
        agree(&study.hand_scenes()),
        t0.elapsed().as_secs_f64()
    );
    Ok((c < n) as i32)
}

/// `graspmap audit DIR [--out FILE]`: the physical-faithfulness criteria over a finished
/// sweep's records; exit 1 when one does not hold.
pub(super) fn audit(dir: &Path, out: Option<&Path>) -> Result<i32> {
    let records = crate::sweep::compare::read_records(dir)?;
    if records.is_empty() {
        return Err(Error::Usage(format!(
            "{}: no trial records in trials/ (run a sweep into it first)",
            dir.display()
        )));
    }
    if let Some(o) = out {
        crate::error::refuse_output_among_inputs(
            "--out",
            o,
            [dir.join("sweep.json").as_path()],
            &[dir],
        )?;
    }
    // The arm's limits are the sweep's parameters (sweep.json), with each trial's grid values.
    let spec = if dir.join("sweep.json").exists() {
        Some(crate::sweep::run::read_sweep_json(dir)?.0)
    } else {
        None
    };
    let checks = match &spec {
        Some(s) => crate::sweep::audit::of_sweep(s, &records),
        None => crate::sweep::audit::audit(&records, &|_| crate::sim::SimParams::default()),
    };
    let md = crate::sweep::audit::markdown(&checks);
    print!("{md}");
    if let Some(o) = out {
        crate::error::write_atomic(o, md.as_bytes())?;
        println!("wrote {}", o.display());
    }
    Ok(checks.iter().any(|c| !c.holds()) as i32)
}
