//! Runs a parsed command: resolve the arguments, call the library, print. Returns the process
//! exit code: 0 ok, 1 a check or trial failed, 2 bad input (reported by `main` from the error).
//! Domain logic lives in the library; each command here is dispatch and printing.

mod logs;
mod models;
mod trials;
mod vision;

use crate::cli::{Cli, Command};
use crate::error::Result;

pub use models::{validate_path, Validated};

/// Runs a command; `Err` means bad input (exit 2), `Ok(1)` a failed check.
pub fn run(cli: Cli) -> Result<i32> {
    let hands = &cli.hands_dir;
    match &cli.command {
        Command::Validate { files, json } => models::validate(files, *json),
        Command::Close {
            hand,
            preshape,
            object,
            table,
            placement,
            gap_mm,
            json,
        } => trials::close(
            hands,
            hand,
            preshape,
            object,
            table.as_deref(),
            (*placement).into(),
            *gap_mm,
            *json,
        ),
        Command::Demo {
            objects_dir,
            scenes_dir,
        } => trials::demo(hands, objects_dir, scenes_dir),
        Command::Run {
            scene,
            hand,
            object_error,
            seed,
            no_hold,
            out,
            json,
        } => trials::run_one(
            hands,
            &trials::RunArgs {
                scene,
                hand,
                object_error,
                seed: *seed,
                hold: !no_hold,
                out: out.as_deref(),
                json: *json,
            },
        ),
        Command::Sweep {
            spec,
            threads,
            out,
            shard,
            resume,
            no_logs,
            scenes_dir,
        } => trials::sweep(
            hands,
            spec.as_deref(),
            &trials::SweepArgs {
                threads: *threads,
                out: out.clone(),
                shard: shard.as_deref(),
                resume: *resume,
                logs: !no_logs,
                scenes_dir,
            },
        ),
        Command::Merge { shards, out } => trials::merge(shards, out),
        Command::Inspect { logs } => logs::inspect(logs),
        Command::Replay {
            log,
            trial,
            verify,
            out,
            hand,
            object_error,
            params,
        } => logs::replay(
            hands,
            log,
            trial.as_deref(),
            *verify,
            out.as_deref(),
            hand.as_deref(),
            object_error.as_deref(),
            params,
        ),
        Command::Export {
            log,
            trial,
            what,
            format,
        } => logs::export(log, trial.as_deref(), what, format),
        Command::Vision { action } => vision::vision(hands, action),
        Command::Classify { image, db, k, ann } => vision::classify(image, db, *k, *ann),
        Command::Pipeline {
            image,
            scene,
            hand,
            db,
            k,
        } => vision::pipeline(hands, image, scene, hand, db, *k),
        Command::Vf {
            contacts,
            against,
            json,
        } => models::vf(contacts, against.as_deref(), *json),
        Command::Bench { objects_dir } => {
            crate::bench::run(hands, objects_dir)?;
            Ok(0)
        }
        Command::List { scenes_dir } => models::list(hands, scenes_dir),
    }
}
