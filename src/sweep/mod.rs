//! Sweeps (SPEC §5): specs → planned trials → rayon over trials → per-trial records and logs →
//! report (`trials.csv`, `summary.json`, `report.md`, `errors.svg`, `fig2.png`, `report.html`).

pub mod audit;
pub mod compare;
pub mod convergence;
pub mod criterion;
pub mod html;
pub mod outputs;
pub mod report;
pub mod run;
pub mod spec;

pub use run::{merge, perfect_data, run_sweep, run_trials, SweepConfig, SweepOutcome};
pub use spec::{Shard, SweepSpec};
