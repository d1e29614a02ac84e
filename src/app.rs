//! Runs a parsed command. Returns the process exit code: 0 ok, 1 a check or trial failed,
//! 2 bad input (reported by `main` from the error).

use crate::cli::{Cli, Command};
use crate::error::{Error, Result};
use crate::math::Pose;
use crate::model::hand::resolve_hand_dir;
use crate::model::report::HandReport;
use crate::model::{HandModel, ObjectModel, Scene};
use crate::sim::demo::{run_close, Placement};
use crate::sim::SimParams;
use std::path::{Path, PathBuf};

/// What a validated file turned out to be.
#[derive(Debug)]
pub enum Validated {
    /// A hand folder.
    Hand(Box<HandModel>),
    /// An object URDF.
    Object(Box<ObjectModel>),
    /// A scene file.
    Scene(Box<Scene>),
}

/// Validates one path: a hand folder (or a file inside one), an object URDF or a scene JSON.
pub fn validate_path(path: &Path) -> Result<Validated> {
    if path.is_dir() {
        return Ok(Validated::Hand(Box::new(HandModel::load(path)?)));
    }
    if !path.exists() {
        return Err(Error::Io {
            path: path.to_path_buf(),
            err: std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
        });
    }
    let dir = path.parent().unwrap_or(Path::new("."));
    if dir.join("hand.json").is_file() {
        return Ok(Validated::Hand(Box::new(HandModel::load(dir)?)));
    }
    match path.extension().and_then(|e| e.to_str()) {
        Some("urdf") => Ok(Validated::Object(Box::new(ObjectModel::load(path)?))),
        Some("json") => Ok(Validated::Scene(Box::new(Scene::load(path)?))),
        _ => Err(Error::Usage(format!("{}: don't know how to validate this file (expected a hand folder, .urdf or scene .json)", path.display()))),
    }
}

fn describe(v: &Validated) -> String {
    match v {
        Validated::Hand(h) => HandReport::new(h).to_string(),
        Validated::Object(o) => {
            let (lo, hi) = o.bounds();
            let s = (hi - lo) * 1e3;
            format!(
                "object '{}' ({}): {} shapes, mass {:.3} kg, bounds {:.1} x {:.1} x {:.1} mm, friction {}\n  {}\n",
                o.name,
                o.path.display(),
                o.shapes.len(),
                o.mass,
                s.x,
                s.y,
                s.z,
                o.props.friction,
                o.props.description
            )
        }
        Validated::Scene(s) => {
            let n = s.human_palm_normal_world();
            let horizontal = n.z.abs() < std::f32::consts::FRAC_1_SQRT_2;
            format!(
                "scene '{}' ({}): grasp {}; object '{}' at [{:.3}, {:.3}, {:.3}] m; {} fixtures; human palm normal [{:.2}, {:.2}, {:.2}] -> {} approach\n",
                s.name,
                s.path.display(),
                s.grasp,
                s.object.name,
                s.world_t_object.translation.x,
                s.world_t_object.translation.y,
                s.world_t_object.translation.z,
                s.fixtures.len(),
                n.x,
                n.y,
                n.z,
                if horizontal { "side" } else { "top" }
            )
        }
    }
}

fn json_of(v: &Validated) -> serde_json::Value {
    match v {
        Validated::Hand(h) => serde_json::to_value(HandReport::new(h)).unwrap_or_default(),
        Validated::Object(o) => {
            serde_json::json!({ "object": o.name, "mass_kg": o.mass, "shapes": o.shapes.len(), "props": o.props })
        }
        Validated::Scene(s) => {
            serde_json::json!({ "scene": s.name, "grasp": s.grasp.id(), "object": s.object.name })
        }
    }
}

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

fn files_in(dir: &Path, ext: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok())
                .map(|e| e.path())
                .filter(|p| p.extension().and_then(|e| e.to_str()) == Some(ext))
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

fn hand_dirs(hands_dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(hands_dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok())
                .map(|e| e.path())
                .filter(|p| p.join("hand.json").is_file())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// Every robot hand × shipped scene under perfect data, with the human reference and the VF
/// errors, as a table (the main job until the sweep exists). Returns the number of failures.
fn perfect_data_table(hands_dir: &Path, scenes_dir: &Path) -> Result<usize> {
    use rayon::prelude::*;
    let human = HandModel::load(&hands_dir.join("human"))?;
    let scenes: Vec<Scene> = files_in(scenes_dir, "json")
        .iter()
        .map(|p| Scene::load(p))
        .collect::<Result<_>>()?;
    let hands: Vec<HandModel> = hand_dirs(hands_dir)
        .iter()
        .filter(|d| !d.ends_with("human"))
        .map(|d| HandModel::load(d))
        .collect::<Result<_>>()?;
    let sim = SimParams::default();
    let cp = crate::execute::ControllerParams::default();
    let refs: Vec<Result<crate::execute::Trial>> = scenes
        .par_iter()
        .map(|s| crate::execute::run_human_reference(&human, s, &sim))
        .collect();
    let jobs: Vec<(usize, usize)> = (0..hands.len())
        .flat_map(|h| (0..scenes.len()).map(move |s| (h, s)))
        .collect();
    let trials: Vec<Result<crate::execute::Trial>> = jobs
        .par_iter()
        .map(|&(h, s)| {
            let spec = crate::execute::TrialSpec {
                hand: hands[h].name.clone(),
                scene: scenes[s].name.clone(),
                object_error: Default::default(),
                seed: 0,
                hold_test: true,
            };
            crate::execute::run_trial(
                &hands[h],
                &scenes[s],
                &spec,
                crate::execute::trial::human_grasp_centre(Some(&human), scenes[s].grasp),
                &sim,
                &cp,
            )
        })
        .collect();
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
    for (&(h, s), t) in jobs.iter().zip(&trials) {
        let (t, r) = match (t, &refs[s]) {
            (Ok(t), Ok(r)) => (t, r),
            (Err(e), _) | (_, Err(e)) => {
                println!("{:<10} {:<15} error: {e}", hands[h].name, scenes[s].name);
                failed += 1;
                continue;
            }
        };
        let e = t
            .execution
            .as_ref()
            .expect("robot trials have an execution");
        let cmp = match (
            crate::vf::decompose(&t.contact_set),
            crate::vf::decompose(&r.contact_set),
        ) {
            (Ok(a), Ok(b)) => Some(crate::vf::compare(&a, &b)),
            _ => None,
        };
        let fmt = |v: Option<f64>| v.map(|x| format!("{x:.1}")).unwrap_or_else(|| "-".into());
        println!(
            "{:<10} {:<15} {:<15} {:<5} {:<13} {:>3} {:<38} {:>5} {:>8} {:>8} {:>7}",
            hands[h].name,
            scenes[s].name,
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
            fmt(cmp.as_ref().and_then(|c| c.position_error_mm)),
            fmt(cmp.as_ref().and_then(|c| c.orientation_error_deg)),
            cmp.as_ref()
                .map(|c| format!("{}/{}", c.robot_vfs, c.human_vfs))
                .unwrap_or_default()
        );
        if t.flags.blow_up || t.flags.self_contact || t.fingers_in_contact().len() < 2 {
            failed += 1;
        }
    }
    Ok(failed)
}

fn run_human_reference_for(human: &HandModel, sc: &Scene) -> Result<crate::execute::Trial> {
    crate::execute::run_human_reference(human, sc, &SimParams::default())
}

fn print_classification(
    d: &crate::vision::db::Database,
    c: &crate::vision::dataset::Classification,
) {
    let g = crate::GraspType::try_from(c.grasp)
        .map(|g| g.to_string())
        .unwrap_or_default();
    let q = crate::math::Quat::from_xyzw(
        c.orientation[0],
        c.orientation[1],
        c.orientation[2],
        c.orientation[3],
    );
    let rpy = crate::math::rpy_of(q);
    println!("grasp {g} (confidence {:.0} %), camera-to-hand orientation q = [{:.3}, {:.3}, {:.3}, {:.3}] (rpy [{:.1}, {:.1}, {:.1}] deg)", c.confidence * 100.0, c.orientation[0], c.orientation[1], c.orientation[2], c.orientation[3], rpy[0].to_degrees(), rpy[1].to_degrees(), rpy[2].to_degrees());
    for n in &c.neighbours {
        println!(
            "  neighbour {:>6}: grasp {:>2}, distance {:.4}",
            n.index, d.classes[n.index], n.distance
        );
    }
}

fn check_trial_id(log: &crate::replay::TrialLog, want: Option<&str>) -> Result<()> {
    let Some(want) = want else { return Ok(()) };
    let plan: serde_json::Value =
        serde_json::from_str(&log.metadata["trial_plan"]).unwrap_or_default();
    let id = plan["id"].as_str().unwrap_or_default();
    if id == want || plan["index"].to_string() == want {
        Ok(())
    } else {
        Err(Error::Usage(format!(
            "{}: holds trial '{id}', not '{want}'",
            log.path.display()
        )))
    }
}

/// Runs a command; `Err` means bad input (exit 2), `Ok(1)` a failed check.
pub fn run(cli: Cli) -> Result<i32> {
    match &cli.command {
        Command::Validate { files, json } => {
            let mut failed = 0;
            for f in files {
                match validate_path(f) {
                    Ok(v) if *json => println!("{}", json_of(&v)),
                    Ok(v) => print!("{}", describe(&v)),
                    Err(e) => {
                        eprintln!("error: {e}");
                        failed += 1;
                    }
                }
            }
            Ok(if failed > 0 { 2 } else { 0 })
        }
        Command::Close {
            hand,
            preshape,
            object,
            table,
            placement,
            gap_mm,
            json,
        } => {
            let hand = HandModel::load(&resolve_hand_dir(&cli.hands_dir, hand)?)?;
            let obj = ObjectModel::load(object)?;
            let fixtures = table_for(object, table.as_ref())?;
            if !gap_mm.is_finite() {
                return Err(Error::Usage(format!(
                    "--gap-mm must be a finite number, got {gap_mm}"
                )));
            }
            let r = run_close(
                &hand,
                preshape,
                &obj,
                &fixtures,
                *placement,
                gap_mm / 1e3,
                &SimParams::default(),
            )?;
            if *json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&r).map_err(|e| Error::Sim(e.to_string()))?
                );
            } else {
                print!("{r}");
            }
            Ok(if r.contacts.is_empty() || r.max_self_contacts > 0 {
                1
            } else {
                0
            })
        }
        Command::Demo {
            objects_dir,
            scenes_dir,
        } => {
            let mut failed = 0;
            let mut paths: Vec<PathBuf> = hand_dirs(&cli.hands_dir);
            paths.extend(files_in(objects_dir, "urdf"));
            paths.extend(files_in(scenes_dir, "json"));
            if paths.is_empty() {
                return Err(Error::Usage(format!(
                    "nothing to validate in {}, {}, {}",
                    cli.hands_dir.display(),
                    objects_dir.display(),
                    scenes_dir.display()
                )));
            }
            for p in &paths {
                match validate_path(p) {
                    Ok(v) => print!("{}", describe(&v)),
                    Err(e) => {
                        eprintln!("error: {e}");
                        failed += 1;
                    }
                }
            }
            let cyl = objects_dir.join("large_cylinder.urdf");
            let demos = [
                ("barrett", "wrap"),
                ("karlsruhe", "power"),
                ("human", "large_diameter"),
            ];
            for (h, p) in demos {
                let dir = cli.hands_dir.join(h);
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
                if r.contacts.is_empty() || r.max_self_contacts > 0 {
                    failed += 1;
                }
            }
            failed += perfect_data_table(&cli.hands_dir, scenes_dir)?;
            println!("demo: {} files validated, {} failures", paths.len(), failed);
            Ok(if failed > 0 { 1 } else { 0 })
        }
        Command::Run {
            scene,
            hand,
            object_error,
            seed,
            no_hold,
            out,
            json,
        } => {
            let err = crate::execute::ObjectError::parse(object_error).map_err(Error::Usage)?;
            let sc = Scene::load(scene)?;
            let hand = HandModel::load(&resolve_hand_dir(&cli.hands_dir, hand)?)?;
            let human_dir = cli.hands_dir.join("human");
            let human = if human_dir.join("hand.json").is_file() {
                Some(HandModel::load(&human_dir)?)
            } else {
                None
            };
            let sim = SimParams::default();
            let cp = crate::execute::ControllerParams::default();
            let is_human = hand.name == "human";
            let trial = if is_human {
                crate::execute::run_human_reference(&hand, &sc, &sim)?
            } else {
                let spec = crate::execute::TrialSpec {
                    hand: hand.name.clone(),
                    scene: sc.name.clone(),
                    object_error: err,
                    seed: *seed,
                    hold_test: !no_hold,
                };
                crate::execute::run_trial(
                    &hand,
                    &sc,
                    &spec,
                    crate::execute::trial::human_grasp_centre(human.as_ref(), sc.grasp),
                    &sim,
                    &cp,
                )?
            };
            let reference = match (&human, is_human) {
                (Some(h), false) => Some(crate::execute::run_human_reference(h, &sc, &sim)?),
                _ => None,
            };
            if let Some(dir) = out {
                std::fs::create_dir_all(dir).map_err(|e| Error::Io {
                    path: dir.clone(),
                    err: e,
                })?;
                let write = |name: &str, v: String| {
                    let p = dir.join(name);
                    std::fs::write(&p, v).map_err(|e| Error::Io { path: p, err: e })
                };
                write(
                    "trial.json",
                    serde_json::to_string_pretty(&trial).map_err(|e| Error::Sim(e.to_string()))?,
                )?;
                if let Some(e) = &trial.execution {
                    write(
                        "plan.json",
                        serde_json::to_string_pretty(&crate::execute::plan::plan_of(&hand, e))
                            .map_err(|e| Error::Sim(e.to_string()))?,
                    )?;
                }
            }
            if *json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&trial).map_err(|e| Error::Sim(e.to_string()))?
                );
            } else {
                print!(
                    "{}",
                    crate::execute::trial::describe(&trial, reference.as_ref())
                );
            }
            Ok(if trial.flags.blow_up || trial.flags.self_contact {
                1
            } else {
                0
            })
        }
        Command::Sweep {
            spec,
            threads,
            out,
            shard,
            resume,
            no_logs,
            scenes_dir,
        } => {
            let spec = match spec {
                Some(p) => crate::sweep::SweepSpec::load(p)?,
                None => crate::sweep::SweepSpec::default_spec(),
            };
            let shard = shard
                .as_deref()
                .map(crate::sweep::Shard::parse)
                .transpose()
                .map_err(Error::Usage)?;
            let out = out
                .clone()
                .unwrap_or_else(|| PathBuf::from("results").join(&spec.name));
            let cfg = crate::sweep::SweepConfig {
                spec,
                hands_dir: cli.hands_dir.clone(),
                scenes_dir: scenes_dir.clone(),
                out: out.clone(),
                threads: *threads,
                shard,
                resume: *resume,
                logs: !no_logs,
                progress: std::io::IsTerminal::is_terminal(&std::io::stderr()),
            };
            let t0 = std::time::Instant::now();
            let o = crate::sweep::run_sweep(&cfg)?;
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
            Ok(if o.failed > 0 { 1 } else { 0 })
        }
        Command::Merge { shards, out } => {
            let n = crate::sweep::merge(shards, out)?;
            println!(
                "merged {n} trials from {} shards into {}",
                shards.len(),
                out.display()
            );
            Ok(0)
        }
        Command::Inspect { logs } => {
            for l in logs {
                print!("{}", crate::replay::inspect(&crate::replay::read_log(l)?));
            }
            Ok(0)
        }
        Command::Replay {
            log,
            trial,
            verify,
            out,
            hand,
            object_error,
            params,
        } => {
            let logged = crate::replay::read_log(log)?;
            check_trial_id(&logged, trial.as_deref())?;
            let mut changes = crate::replay::Changes {
                hand: hand.clone(),
                hands_dir: Some(cli.hands_dir.clone()),
                ..Default::default()
            };
            if let Some(e) = object_error {
                changes.object_error =
                    Some(crate::execute::ObjectError::parse(e).map_err(Error::Usage)?);
            }
            for p in params {
                let (k, v) = p
                    .split_once('=')
                    .ok_or_else(|| Error::Usage(format!("--param '{p}': expected KEY=VALUE")))?;
                changes
                    .params
                    .push((k.trim().to_string(), v.trim().to_string()));
            }
            let r = crate::replay::replay(&logged, &changes)?;
            for n in &r.version_notes {
                println!("note: {n} (a difference may come from the version change)");
            }
            if let Some(o) = out {
                crate::sweep::run::write_atomic(o, &r.bytes)?;
                println!("wrote {}", o.display());
            }
            if *verify {
                match crate::replay::compare_logs(&logged, &r.log) {
                    None => {
                        println!(
                            "verify: {} messages on {} channels bit-identical",
                            logged.messages.len(),
                            crate::log::CHANNELS.len()
                        );
                        Ok(0)
                    }
                    Some(d) => {
                        println!("verify: FAILED at t = {:.4} s, channel {} message {}, field {}: logged {} vs replayed {}", d.t, d.topic, d.sequence, d.field, d.logged, d.replayed);
                        Ok(1)
                    }
                }
            } else {
                print!("{}", crate::replay::inspect(&r.log));
                Ok(0)
            }
        }
        Command::Export {
            log,
            trial,
            what,
            format,
        } => {
            let logged = crate::replay::read_log(log)?;
            check_trial_id(&logged, trial.as_deref())?;
            print!("{}", crate::replay::export(&logged, what, format)?);
            Ok(0)
        }
        Command::Vision { action } => {
            let human = HandModel::load(&cli.hands_dir.join("human"))?;
            let load_scenes = |d: &Path| -> Result<Vec<Scene>> {
                files_in(d, "json").iter().map(|p| Scene::load(p)).collect()
            };
            match action {
                crate::cli::VisionCmd::BuildDb {
                    per_grasp,
                    size,
                    cell,
                    bins,
                    seed,
                    out,
                    scenes_dir,
                } => {
                    if *size < *cell || *cell == 0 || *bins == 0 || *per_grasp == 0 {
                        return Err(Error::Usage(
                            "need per-grasp >= 1, cell >= 1, bins >= 1 and size >= cell".into(),
                        ));
                    }
                    let postures =
                        crate::vision::dataset::postures(&human, &load_scenes(scenes_dir)?)?;
                    let hogp = crate::vision::hog::HogParams {
                        cell: *cell,
                        bins: *bins,
                        signed: false,
                    };
                    let t0 = std::time::Instant::now();
                    let db = crate::vision::dataset::build(
                        &human, &postures, *per_grasp, *size, &hogp, *seed,
                    );
                    let dt = t0.elapsed().as_secs_f64();
                    if let Some(p) = out.parent() {
                        std::fs::create_dir_all(p).map_err(|e| Error::Io {
                            path: p.to_path_buf(),
                            err: e,
                        })?;
                    }
                    crate::sweep::run::write_atomic(out, &db.to_bytes())?;
                    println!("vision db: {} samples ({} per grasp, {}x{} px, {} features) in {:.1} s = {:.0} images/s -> {}", db.classes.len(), per_grasp, size, size, db.dim, dt, db.classes.len() as f64 / dt, out.display());
                    Ok(0)
                }
                crate::cli::VisionCmd::Render {
                    grasp,
                    n,
                    size,
                    seed,
                    out,
                    scenes_dir,
                } => {
                    let g = crate::GraspType::parse(grasp).ok_or_else(|| {
                        Error::Usage(format!(
                            "unknown grasp '{grasp}' (known: 1, 2, 4, 9, 10, 12 or their names)"
                        ))
                    })?;
                    let postures =
                        crate::vision::dataset::postures(&human, &load_scenes(scenes_dir)?)?;
                    let posture = &postures
                        .iter()
                        .find(|(x, _)| *x == g)
                        .expect("every grasp has a posture")
                        .1;
                    let var = crate::vision::dataset::Variation {
                        posture_rad: 0.05,
                        scale: (0.9, 1.1),
                        noise: 0.0,
                        blur: false,
                    };
                    std::fs::create_dir_all(out).map_err(|e| Error::Io {
                        path: out.clone(),
                        err: e,
                    })?;
                    let imgs: Vec<_> = (0..*n)
                        .map(|i| {
                            crate::vision::dataset::sample(
                                &human,
                                posture,
                                *size,
                                &var,
                                seed.wrapping_add(i as u64),
                            )
                            .0
                        })
                        .collect();
                    for (i, img) in imgs.iter().enumerate() {
                        crate::vision::io::write_sheet(
                            &out.join(format!("grasp{}_{i:03}.png", g.id())),
                            std::slice::from_ref(img),
                            1,
                        )?;
                    }
                    crate::vision::io::write_sheet(&out.join("sheet.png"), &imgs, 4)?;
                    println!(
                        "wrote {} renders of grasp {g} and sheet.png to {}",
                        imgs.len(),
                        out.display()
                    );
                    Ok(0)
                }
                crate::cli::VisionCmd::Eval {
                    db,
                    per_grasp,
                    k,
                    ann,
                    scenes_dir,
                } => {
                    let d = crate::vision::db::Database::load(db)?;
                    let postures =
                        crate::vision::dataset::postures(&human, &load_scenes(scenes_dir)?)?;
                    let lsh =
                        ann.then(|| crate::vision::knn::Lsh::build(&d.features, d.dim, 16, 8, 7));
                    let e = crate::vision::dataset::evaluate(
                        &d,
                        lsh.as_ref(),
                        &human,
                        &postures,
                        *per_grasp,
                        *k,
                        99,
                    );
                    println!("vision eval: {} held-out renders, accuracy {:.1} % (chance 16.7 %), orientation error median {:.1} deg, p90 {:.1} deg ({} search, k = {k})", e.samples, e.accuracy * 100.0, e.median_orientation_error_deg, e.p90_orientation_error_deg, if *ann { "LSH" } else { "exact" });
                    println!("confusion (rows true, columns predicted; grasps 1 2 4 9 10 12):");
                    for r in &e.confusion {
                        println!(
                            "  {}",
                            r.iter().map(|v| format!("{v:>4}")).collect::<String>()
                        );
                    }
                    let out = db.with_file_name("eval.json");
                    crate::sweep::run::write_atomic(
                        &out,
                        serde_json::to_string_pretty(&e)
                            .map_err(|er| Error::Sim(er.to_string()))?
                            .as_bytes(),
                    )?;
                    crate::sweep::run::write_atomic(
                        &db.with_file_name("confusion.svg"),
                        crate::vision::dataset::confusion_svg(&e).as_bytes(),
                    )?;
                    println!("wrote {} and confusion.svg", out.display());
                    Ok(0)
                }
            }
        }
        Command::Classify { image, db, k, ann } => {
            let d = crate::vision::db::Database::load(db)?;
            let img = crate::vision::io::load_gray(image, d.width)?;
            let lsh = ann.then(|| crate::vision::knn::Lsh::build(&d.features, d.dim, 16, 8, 7));
            let c = crate::vision::dataset::classify(
                &d,
                lsh.as_ref(),
                &crate::vision::hog::hog(&img, &d.hog),
                *k,
            )
            .ok_or_else(|| Error::Usage("classification failed (empty database?)".into()))?;
            print_classification(&d, &c);
            Ok(0)
        }
        Command::Pipeline {
            image,
            scene,
            hand,
            db,
            k,
        } => {
            let d = crate::vision::db::Database::load(db)?;
            let img = crate::vision::io::load_gray(image, d.width)?;
            let c = crate::vision::dataset::classify(
                &d,
                None,
                &crate::vision::hog::hog(&img, &d.hog),
                *k,
            )
            .ok_or_else(|| Error::Usage("classification failed (empty database?)".into()))?;
            print_classification(&d, &c);
            let mut sc = Scene::load(scene)?;
            let hand = HandModel::load(&resolve_hand_dir(&cli.hands_dir, hand)?)?;
            let human = HandModel::load(&cli.hands_dir.join("human"))?;
            let truth = run_human_reference_for(&human, &sc)?;
            // The recognised grasp and orientation replace the scene's: camera pose from the scene.
            let cam = &sc.camera;
            let v = |a: [f64; 3]| crate::math::Vec3::new(a[0] as f32, a[1] as f32, a[2] as f32);
            let world_t_camera =
                Pose::look_at_rh(v(cam.position), v(cam.look_at), v(cam.up)).inverse();
            // look_at_rh looks along −z; our renders look along +z: flip about x.
            let cam_rot =
                world_t_camera.rotation * crate::math::Quat::from_rotation_x(std::f32::consts::PI);
            let o = c.orientation;
            let camera_t_hand = crate::math::Quat::from_xyzw(o[0], o[1], o[2], o[3]);
            let world_rot = cam_rot * camera_t_hand;
            sc.grasp = crate::GraspType::try_from(c.grasp).map_err(Error::Usage)?;
            sc.object_t_palm = Pose::from_parts(
                sc.object_t_palm.translation,
                sc.world_t_object.rotation.inverse() * world_rot,
            );
            let spec = crate::execute::TrialSpec {
                hand: hand.name.clone(),
                scene: sc.name.clone(),
                object_error: Default::default(),
                seed: 0,
                hold_test: true,
            };
            let t = crate::execute::run_trial(
                &hand,
                &sc,
                &spec,
                crate::execute::trial::human_grasp_centre(Some(&human), sc.grasp),
                &SimParams::default(),
                &crate::execute::ControllerParams::default(),
            )?;
            println!(
                "robot {} executed the recognised grasp {}:",
                hand.name, sc.grasp
            );
            print!("{}", crate::execute::trial::describe(&t, Some(&truth)));
            Ok(0)
        }
        Command::Vf {
            contacts,
            against,
            json,
        } => {
            let load = |p: &Path| -> Result<crate::vf::VfDecomposition> {
                let set: crate::vf::ContactSet = crate::error::read_json(p)?;
                if set.version != 1 {
                    return Err(Error::invalid(
                        p,
                        "version",
                        format!(
                            "unsupported version {} (this graspmap reads version 1)",
                            set.version
                        ),
                    ));
                }
                crate::vf::decompose(&set).map_err(|e| Error::invalid(p, "fingers", e.to_string()))
            };
            let robot = load(contacts)?;
            let cmp = match against {
                Some(h) => {
                    let human = load(h)?;
                    let c = crate::vf::compare(&robot, &human);
                    Some((human, c))
                }
                None => None,
            };
            if *json {
                let v = match &cmp {
                    Some((h, c)) => {
                        serde_json::json!({ "decomposition": robot, "against": h, "comparison": c })
                    }
                    None => serde_json::json!({ "decomposition": robot }),
                };
                println!(
                    "{}",
                    serde_json::to_string_pretty(&v).map_err(|e| Error::Sim(e.to_string()))?
                );
            } else {
                print!("{}: {robot}", contacts.display());
                if let Some((h, c)) = &cmp {
                    print!(
                        "{}: {h}{c}",
                        against
                            .as_ref()
                            .map(|p| p.display().to_string())
                            .unwrap_or_default()
                    );
                }
            }
            Ok(0)
        }
        Command::Bench { objects_dir } => {
            crate::bench::run(&cli.hands_dir, objects_dir)?;
            Ok(0)
        }
        Command::List { scenes_dir } => {
            for d in hand_dirs(&cli.hands_dir) {
                match HandModel::load(&d) {
                    Ok(h) => println!(
                        "hand {:<10} preshapes: {}",
                        h.name,
                        h.preshapes.keys().cloned().collect::<Vec<_>>().join(", ")
                    ),
                    Err(e) => println!("hand {} (error: {e})", d.display()),
                }
            }
            for s in files_in(scenes_dir, "json") {
                match Scene::load(&s) {
                    Ok(sc) => println!("scene {:<15} grasp {}", sc.name, sc.grasp),
                    Err(e) => println!("scene {} (error: {e})", s.display()),
                }
            }
            Ok(0)
        }
    }
}
