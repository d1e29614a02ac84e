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

/// Where a relative data folder (`hands`, `scenes`, `objects`) is found: as given when it
/// exists there (relative to the working directory), else under `$GRASPMAP_HOME`, else in the
/// repository the binary was built from, so `graspmap` works from any directory after
/// `cargo install --path .`. A folder found nowhere is returned as given (its error names it).
pub fn data_dir(p: &std::path::Path) -> std::path::PathBuf {
    if p.is_absolute() || p.exists() {
        return p.to_path_buf();
    }
    let homes = [
        std::env::var_os("GRASPMAP_HOME").map(std::path::PathBuf::from),
        Some(std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))),
    ];
    homes
        .into_iter()
        .flatten()
        .map(|h| h.join(p))
        .find(|c| c.is_dir())
        .unwrap_or_else(|| p.to_path_buf())
}

/// Resolves every data-folder argument of a command line through [`data_dir`].
fn resolve_data_dirs(cli: &mut Cli) {
    use crate::cli::VisionCmd;
    let r = |p: &mut std::path::PathBuf| *p = data_dir(p);
    r(&mut cli.hands_dir);
    match &mut cli.command {
        Command::Demo {
            objects_dir,
            scenes_dir,
        } => {
            r(objects_dir);
            r(scenes_dir);
        }
        Command::Sweep(a) => r(&mut a.scenes_dir),
        Command::Converge { scenes_dir, .. } | Command::List { scenes_dir } => r(scenes_dir),
        Command::Bench { objects_dir, .. } => r(objects_dir),
        Command::Vision { action } => match action {
            VisionCmd::BuildDb { scenes_dir, .. }
            | VisionCmd::Render { scenes_dir, .. }
            | VisionCmd::Eval { scenes_dir, .. } => r(scenes_dir),
        },
        _ => {}
    }
}

/// `--param KEY=VALUE` flags (run, replay) as (key, value) pairs, in command-line order.
fn param_flags(flags: &[String]) -> Result<Vec<(String, String)>> {
    flags
        .iter()
        .map(|p| {
            p.split_once('=')
                .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
                .ok_or_else(|| {
                    crate::error::Error::Usage(format!("--param '{p}': expected KEY=VALUE"))
                })
        })
        .collect()
}

/// The default parameters with `--param KEY=VALUE` flags applied (run, reference, bench).
fn params_from_flags(flags: &[String]) -> Result<crate::trial::Params> {
    crate::trial::Params::default()
        .with_flags(&param_flags(flags)?)
        .map_err(crate::error::Error::Usage)
}

/// Runs a command; `Err` means bad input (exit 2), `Ok(1)` a failed check.
pub fn run(mut cli: Cli) -> Result<i32> {
    resolve_data_dirs(&mut cli);
    let hands = &cli.hands_dir;
    match &cli.command {
        Command::Validate { files, json } => models::validate(hands, files, *json),
        Command::Close(a) => trials::close(hands, a),
        Command::Demo {
            objects_dir,
            scenes_dir,
        } => trials::demo(hands, objects_dir, scenes_dir),
        Command::Run(a) => trials::run_one(hands, a),
        Command::Sweep(a) => trials::sweep(hands, a),
        Command::Merge { shards, out } => trials::merge(shards, out),
        Command::Inspect { logs } => logs::inspect(logs),
        Command::Replay(a) => logs::replay(hands, a),
        Command::Export {
            log,
            trial,
            what,
            format,
        } => logs::export(log, trial.as_deref(), what, format),
        Command::Hand {
            action: crate::cli::HandCmd::Init { urdf, out },
        } => models::hand_init(urdf, out),
        Command::Audit { dir, out } => trials::audit(dir, out.as_deref()),
        Command::Compare { dir, out } => {
            let out = out.clone().unwrap_or_else(|| dir.clone());
            let n = crate::sweep::compare::write_compare(dir, &out)?;
            println!(
                "compared {n} trials: wrote {} and {}",
                out.join("compare.md").display(),
                out.join("compare.svg").display()
            );
            Ok(0)
        }
        Command::Render {
            log,
            frames,
            size,
            comparison,
            vfs,
            view,
            out,
        } => logs::render(log, frames, size, (*comparison, *vfs), view.as_deref(), out),
        Command::Reference {
            scene,
            view,
            size,
            params,
            out,
        } => logs::reference(hands, scene, view, size, params, out),
        Command::Figure { dir, out } => logs::figure(dir, out.as_deref()),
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
        Command::Converge {
            spec,
            out,
            json,
            scenes_dir,
            threads,
            only_hands,
            only_scenes,
            params,
            compare,
        } => trials::converge(
            hands,
            spec.as_deref(),
            [out.as_deref(), json.as_deref(), compare.as_deref()],
            scenes_dir,
            *threads,
            [only_hands, only_scenes],
            &param_flags(params)?,
        ),
        Command::Bench {
            objects_dir,
            params,
        } => {
            let p = params_from_flags(params)?;
            crate::bench::run(hands, objects_dir, &p)?;
            Ok(0)
        }
        Command::List { scenes_dir } => models::list(hands, scenes_dir),
    }
}
