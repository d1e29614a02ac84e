//! Command-line syntax (clap derive). Parsing only; [`crate::app`] resolves and runs.

use clap::{Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

/// graspmap: human-to-robot grasp mapping benchmark (Romero, Kjellström & Kragic).
#[derive(Parser, Debug)]
#[command(name = "graspmap", version = env!("GRASPMAP_LONG_VERSION"), about)]
pub struct Cli {
    /// Folder holding one sub-folder per hand.
    #[arg(long, global = true, default_value = "hands")]
    pub hands_dir: PathBuf,
    /// A ROS package root for `package://NAME/...` mesh paths (repeatable; searched before
    /// `ROS_PACKAGE_PATH`): DIR/NAME/... or DIR itself when it is the package NAME.
    #[arg(long, global = true)]
    pub package_path: Vec<PathBuf>,
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// `hand` subcommands.
#[derive(Subcommand, Debug)]
pub enum HandCmd {
    /// Scaffold a hand folder from a URDF: palm link, finger chains, flexion vs abduction
    /// joints, a proposed palm frame and pad, `power` and `precision` preshapes and a mapping of
    /// the six grasps, every inferred value listed in review.json.
    Init {
        /// The hand's URDF (collision meshes and package:// paths allowed).
        urdf: PathBuf,
        /// The hand folder to create (must not exist or be empty).
        #[arg(long)]
        out: PathBuf,
    },
}

/// `vision` subcommands.
#[derive(Subcommand, Debug)]
pub enum VisionCmd {
    /// Render the human hand in every grasp's reference posture from random viewpoints and
    /// store (HOG feature, grasp, camera-to-hand orientation) per sample.
    BuildDb {
        /// Samples per grasp.
        #[arg(long, default_value_t = 200)]
        per_grasp: usize,
        /// Image side, px.
        #[arg(long, default_value_t = 48)]
        size: usize,
        /// HOG cell, px.
        #[arg(long, default_value_t = 8)]
        cell: usize,
        /// HOG orientation bins.
        #[arg(long, default_value_t = 9)]
        bins: usize,
        /// Seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Output file.
        #[arg(long, default_value = "results/vision/db.bin")]
        out: PathBuf,
        /// Scenes folder (the human reference postures come from its scenes).
        #[arg(long, default_value = "scenes")]
        scenes_dir: PathBuf,
    },
    /// Render samples of one grasp as a PNG contact sheet.
    Render {
        /// Grasp id or name.
        #[arg(long)]
        grasp: String,
        /// Number of samples.
        #[arg(long, default_value_t = 16)]
        n: usize,
        /// Image side, px.
        #[arg(long, default_value_t = 96)]
        size: usize,
        /// Seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Output folder (sheet.png and one PNG per sample).
        #[arg(long)]
        out: PathBuf,
        /// Scenes folder.
        #[arg(long, default_value = "scenes")]
        scenes_dir: PathBuf,
    },
    /// Classify held-out renders (other viewpoints, noise, blur, scale) and report accuracy,
    /// the confusion matrix and orientation errors (writes eval.json beside the database).
    Eval {
        /// Database file.
        #[arg(long, default_value = "results/vision/db.bin")]
        db: PathBuf,
        /// Held-out samples per grasp.
        #[arg(long, default_value_t = 50)]
        per_grasp: usize,
        /// Neighbours.
        #[arg(long, default_value_t = 5)]
        k: usize,
        /// Use the LSH index instead of exact search.
        #[arg(long)]
        ann: bool,
        /// Scenes folder.
        #[arg(long, default_value = "scenes")]
        scenes_dir: PathBuf,
    },
}

/// Subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Check hand folders, URDFs, object URDFs or scene files and print their structure.
    Validate {
        /// Files or hand folders (a hand's .urdf or any of its .json files validates the hand).
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Close a preshape with the hand held still beside/above an object; print the contacts.
    Close(CloseArgs),
    /// A quick tour: validate every shipped hand, object and scene, run a close demo per hand,
    /// then every robot hand x scene under perfect data with VF errors against the human
    /// reference.
    Demo {
        /// Objects folder.
        #[arg(long, default_value = "objects")]
        objects_dir: PathBuf,
        /// Scenes folder.
        #[arg(long, default_value = "scenes")]
        scenes_dir: PathBuf,
    },
    /// Run one mapped grasp trial (SPEC §3): preshape, side/top approach, palm-tactile replanning
    /// loop, close, hold test; with `--hand human`, the human reference grasp. Prints what
    /// happened and the VF errors against the human reference.
    Run(RunArgs),
    /// Run a sweep (default: the embedded SPEC §5 experiment) on all cores; writes
    /// trials/, logs/ (MCAP), trials.csv, summary.json, report.md and errors.svg into --out.
    Sweep(SweepArgs),
    /// Join shard output folders into one report (identical to a single-machine run).
    Merge {
        /// Shard output folders.
        #[arg(required = true)]
        shards: Vec<PathBuf>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
    },
    /// Print the trial in a log and a summary of every channel.
    Inspect {
        /// MCAP log(s).
        #[arg(required = true)]
        logs: Vec<PathBuf>,
    },
    /// Re-simulate a logged trial from the log alone; --verify compares every message bit for
    /// bit and reports the first divergence (exit 1 on a difference).
    Replay(ReplayArgs),
    /// Export a logged trial's joint traces, contacts or wrist force/torque as CSV or JSON
    /// (stdout).
    Export {
        /// MCAP log.
        log: PathBuf,
        /// Trial id (checked if given).
        #[arg(long)]
        trial: Option<String>,
        /// joints, contacts or wrist (the wrist sensor: force, torque, the guard's departure
        /// from its tare).
        #[arg(long, default_value = "joints")]
        what: String,
        /// csv or json.
        #[arg(long, default_value = "csv")]
        format: String,
    },
    /// Hand folders: `hand init URDF --out DIR` scaffolds one from a bare URDF.
    Hand {
        /// What to do.
        #[command(subcommand)]
        action: HandCmd,
    },
    /// Rank the hands of a finished sweep per grasp and condition (VF errors, scored/trials,
    /// misses, hold rate, unmatched human VFs): writes compare.md and compare.svg.
    Compare {
        /// Sweep output folder (with trials/).
        dir: PathBuf,
        /// Output folder (default: DIR).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Draw a logged trial as a PNG: one key frame (default: the end of closing, with the
    /// contact-force arrows) or a strip of several side by side.
    Render {
        /// MCAP log.
        log: PathBuf,
        /// Key frames, comma-separated: start, first_touch, replanN, closed, lifted, or `all`
        /// (a key frame the trial does not have is an error naming the ones it has).
        #[arg(long, default_value = "closed")]
        frames: String,
        /// Size of one frame, WIDTHxHEIGHT px.
        #[arg(long, default_value = "480x360")]
        size: String,
        /// Add the contact comparison in the object frame (robot green, human magenta) as the
        /// last picture.
        #[arg(long)]
        comparison: bool,
        /// Draw the robot (green) and human (magenta) VF arrows over the end-of-closing frame.
        #[arg(long)]
        vfs: bool,
        /// Camera direction AZIMUTH,ELEVATION in degrees (azimuth about +z from +x, elevation
        /// above the table); default: chosen to face the grasp.
        #[arg(long)]
        view: Option<String>,
        /// Output PNG.
        #[arg(long)]
        out: PathBuf,
    },
    /// Draw a scene's human reference grasp at the end of closing (made again as every sweep
    /// makes it: the references are not logged) and list its contacts.
    Reference {
        /// Scene JSON.
        scene: PathBuf,
        /// Camera direction AZIMUTH,ELEVATION in degrees (azimuth about +z from +x, elevation
        /// above the table); repeat for one picture per view, side by side. Default: facing the
        /// grasp.
        #[arg(long)]
        view: Vec<String>,
        /// Size of one picture, WIDTHxHEIGHT px.
        #[arg(long, default_value = "480x360")]
        size: String,
        /// Parameter override KEY=VALUE (repeatable), as for `run`.
        #[arg(long = "param")]
        params: Vec<String>,
        /// Output PNG.
        #[arg(long)]
        out: PathBuf,
    },
    /// Draw the seed's Fig. 2 for a sweep: per hand its perfect-data grasps at the end of
    /// closing, and under them the robot vs human contacts and VFs (from DIR/logs).
    Figure {
        /// Sweep output folder (with logs/).
        dir: PathBuf,
        /// Output PNG (default: DIR/fig2.png).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Vision stage (SPEC §6): synthetic database and held-out evaluation.
    Vision {
        /// What to do.
        #[command(subcommand)]
        action: VisionCmd,
    },
    /// Classify a PNG/JPEG of a segmented hand: grasp, confidence, orientation, neighbours.
    Classify {
        /// Image file (dark background, bright hand, roughly centred).
        image: PathBuf,
        /// Database file.
        #[arg(long, default_value = "results/vision/db.bin")]
        db: PathBuf,
        /// Neighbours.
        #[arg(long, default_value_t = 5)]
        k: usize,
        /// Use the LSH index.
        #[arg(long)]
        ann: bool,
    },
    /// Image -> grasp + orientation -> mapped robot trial -> VF score against the human reference.
    Pipeline {
        /// Image file.
        #[arg(long)]
        image: PathBuf,
        /// Scene (object, human palm position, camera).
        #[arg(long)]
        scene: PathBuf,
        /// Robot hand.
        #[arg(long)]
        hand: String,
        /// Database file.
        #[arg(long, default_value = "results/vision/db.bin")]
        db: PathBuf,
        /// Neighbours.
        #[arg(long, default_value_t = 5)]
        k: usize,
    },
    /// Virtual-finger decomposition of a contact-set JSON (SPEC §4), optionally compared with
    /// another (e.g. hand-tagged human contacts); both in the object frame.
    Vf {
        /// Contact set (docs/contact-set.md).
        contacts: PathBuf,
        /// Reference contact set to compare against (the human grasp).
        #[arg(long)]
        against: Option<PathBuf>,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Convergence study: every trial of a sweep (default: the embedded default sweep) at its
    /// parameters, dt/2, dt/4 and 2x solver iterations; prints which trials keep their outcome
    /// class (outcome, fingers in contact, VF counts) with VF errors within 3 mm / 5 deg, then
    /// whether each ensemble (the repeats of a condition, `repeat_jitter`) and each hand x scene
    /// keeps its held and scored counts and mean VF errors (docs/convergence.md).
    Converge {
        /// Sweep spec (default: the embedded sweeps/default.json).
        spec: Option<PathBuf>,
        /// Also write the table (Markdown) here.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Also write the study as JSON here: settings, every trial's row (class, VF errors per
        /// setting, probe, verdicts), the ensembles and the hand x scene groups.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Scenes folder.
        #[arg(long, default_value = "scenes")]
        scenes_dir: PathBuf,
        /// Worker threads: 0 = one per core; more than the cores is capped to them.
        #[arg(long, default_value_t = 0)]
        threads: usize,
        /// Study only this hand of the spec (repeatable), e.g. to score a placement in a copy of
        /// hands/ (--hands-dir) on its own trials.
        #[arg(long = "hand", value_name = "HAND")]
        only_hands: Vec<String>,
        /// Study only this scene of the spec (repeatable).
        #[arg(long = "scene", value_name = "SCENE")]
        only_scenes: Vec<String>,
        /// Study the spec with a parameter changed (sweeps/README.md; over the spec's own
        /// `params`), e.g. --param touch_on_hand=true; repeatable.
        #[arg(long = "param", value_name = "KEY=VALUE")]
        params: Vec<String>,
        /// An earlier study's JSON (`--json` of a previous run): also print which trials this
        /// study converges that it did not and the other way round, and whose class at the
        /// defaults changed (in the JSON too, as `compare`).
        #[arg(long, value_name = "EARLIER.json")]
        compare: Option<PathBuf>,
    },
    /// Physical-faithfulness audit of a finished sweep (DIR/trials/): perfect data held, no
    /// hand–fixture force above the arm's limit, no penetration > 2 mm, object moved < 10 mm
    /// before and while closing, human VFs matched, the arm within its limits, no object off the table at
    /// > 1 m/s, start poses clear; prints each criterion with its violations; exit 1 if one fails
    Audit {
        /// Sweep output folder (with trials/ and sweep.json).
        dir: PathBuf,
        /// Also write the table (Markdown) here.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Print speed figures (VF evaluation, closing trials). Build with --release.
    Bench {
        /// Objects folder.
        #[arg(long, default_value = "objects")]
        objects_dir: PathBuf,
        /// Measure with a parameter changed (sweeps/README.md), e.g.
        /// --param prediction_distance_m=0.004; repeatable.
        #[arg(long = "param", value_name = "KEY=VALUE")]
        params: Vec<String>,
    },
    /// List hands, their preshapes, and the scenes.
    List {
        /// Scenes folder.
        #[arg(long, default_value = "scenes")]
        scenes_dir: PathBuf,
    },
}

/// `--placement`: where the palm faces the object from (see `sim::demo::Placement`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PlacementArg {
    /// Palm normal horizontal (+x world), palm x axis pointing down (index finger on top).
    Side,
    /// Palm normal down, palm x axis along world x.
    Top,
}

impl From<PlacementArg> for crate::sim::demo::Placement {
    fn from(p: PlacementArg) -> Self {
        match p {
            PlacementArg::Side => crate::sim::demo::Placement::Side,
            PlacementArg::Top => crate::sim::demo::Placement::Top,
        }
    }
}

/// Arguments of `close`.
#[derive(clap::Args, Debug)]
pub struct CloseArgs {
    /// Hand name (folder under --hands-dir) or path to a hand folder.
    #[arg(long)]
    pub hand: String,
    /// Preshape name (see the hand's preshapes.json).
    #[arg(long)]
    pub preshape: String,
    /// Object URDF.
    #[arg(long)]
    pub object: PathBuf,
    /// Table URDF (default: table.urdf beside the object, if present).
    #[arg(long)]
    pub table: Option<PathBuf>,
    /// Palm placement relative to the object.
    #[arg(long, value_enum, default_value = "side")]
    pub placement: PlacementArg,
    /// Gap between the palm and the object's bounding box, mm.
    #[arg(long, default_value_t = 2.0, allow_negative_numbers = true)]
    pub gap_mm: f32,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `run`.
#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// Scene file.
    #[arg(long)]
    pub scene: PathBuf,
    /// Hand name (folder under --hands-dir) or path.
    #[arg(long)]
    pub hand: String,
    /// Object-pose error of the robot's belief: RHO@BETA, e.g. 5cm@60deg (default: none).
    #[arg(long, default_value = "0")]
    pub object_error: String,
    /// Trial seed (recorded in the result).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Skip the hold test.
    #[arg(long)]
    pub no_hold: bool,
    /// Override a simulation or controller parameter (sweeps/README.md), e.g. --param dt=0.002;
    /// repeatable.
    #[arg(long = "param", value_name = "KEY=VALUE")]
    pub params: Vec<String>,
    /// Folder to write trial.json and plan.json into.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the trial as JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// Run the trial again at half the timestep and say whether its result survives (same
    /// outcome, fingers in contact and VF counts, VF errors within 3 mm / 5°: SPEC §3, the
    /// sweep's `timestep_check`). Robot hands only.
    #[arg(long, conflicts_with = "json")]
    pub check_timestep: bool,
}

/// Arguments of `sweep`.
#[derive(clap::Args, Debug)]
pub struct SweepArgs {
    /// Sweep spec (sweeps/README.md); default: the embedded sweeps/default.json.
    pub spec: Option<PathBuf>,
    /// Worker threads: 0 = one per core; more than the cores is capped to them.
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Output folder (default: `results/<spec name>`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Run only shard K of N (1-based), e.g. --shard 2/8; join shards with `merge`.
    #[arg(long)]
    pub shard: Option<String>,
    /// Keep trials already complete in --out (same configuration) and run the rest.
    #[arg(long)]
    pub resume: bool,
    /// Do not write MCAP logs.
    #[arg(long)]
    pub no_logs: bool,
    /// Scenes folder.
    #[arg(long, default_value = "scenes")]
    pub scenes_dir: PathBuf,
}

/// Arguments of `replay`.
#[derive(clap::Args, Debug)]
pub struct ReplayArgs {
    /// MCAP log.
    pub log: PathBuf,
    /// Trial id to replay (a log holds one trial; checked if given).
    #[arg(long)]
    pub trial: Option<String>,
    /// Compare the re-simulation with the log.
    #[arg(long)]
    pub verify: bool,
    /// Write the re-simulated log here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// What-if: run the same trial with another hand (from --hands-dir).
    #[arg(long)]
    pub hand: Option<String>,
    /// What-if: another object-pose error, RHO@BETA.
    #[arg(long)]
    pub object_error: Option<String>,
    /// What-if: override a simulation or controller parameter, e.g. --param dt=0.002.
    #[arg(long = "param", value_name = "KEY=VALUE")]
    pub params: Vec<String>,
}
