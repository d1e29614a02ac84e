//! Sweeps (SPEC §5): specs → planned trials → rayon over trials → per-trial records and logs →
//! report (`trials.csv`, `summary.json`, `report.md`, `errors.svg`).

pub mod record;
pub mod report;
pub mod run;
pub mod spec;

pub use run::{merge, run_sweep, SweepConfig, SweepOutcome};
pub use spec::{Shard, SweepSpec};
