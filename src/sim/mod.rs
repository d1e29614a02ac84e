//! The physics stage: one Rapier world per trial, built from immutable models.

pub mod clock;
pub mod close;
pub mod contacts;
pub mod demo;
pub mod monitor;
pub mod params;
pub mod world;

pub use clock::{Phase, PhaseClock};
pub use params::SimParams;
pub use world::{Mount, SimWorld};
