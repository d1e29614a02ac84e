//! graspmap: a physics-simulation benchmark harness for human-to-robot grasp mapping
//! (Romero, Kjellström & Kragic). See the README for what it measures and how to run it.
#![warn(missing_docs)]

pub mod app;
pub mod bench;
pub mod cli;
pub mod error;
pub mod execute;
pub mod grasp;
pub mod log;
pub mod math;
pub mod model;
pub mod quality;
pub mod render;
pub mod replay;
pub mod sim;
pub mod sweep;
pub mod trial;
pub mod vf;
pub mod vision;

pub use error::{Error, Result};

/// The commit of the code and models this binary was built from: the latest commit that changed
/// them, `+modified` when built with uncommitted changes to them (build.rs); `None` outside a
/// git checkout unless `GRASPMAP_GIT_COMMIT` was set for the build.
pub const GIT_COMMIT: Option<&str> = option_env!("GRASPMAP_GIT_COMMIT");

/// The paths (space-separated, relative to the checkout) whose latest commit is [`GIT_COMMIT`]:
/// what a run computes from.
pub const PROVENANCE_PATHS: &str = env!("GRASPMAP_PROVENANCE_PATHS");
pub use grasp::GraspType;
