//! The execute stage: mapping table → preshape → approach → palm-tactile loop → close → hold
//! (SPEC §3), and the human reference grasps. Output: a plain-data [`trial::Trial`].

pub mod plan;
pub mod references;
pub mod robot;
pub mod sensing;
pub mod spec;
pub mod trial;

pub use robot::{ControllerParams, RobotTask};
pub use spec::{ObjectError, TrialSpec};
pub use trial::{human_reference_world, run_human_reference, run_trial, run_trial_timed, Trial};
