//! Immutable models read from files: hands, objects, scenes. Compiled once, shared by `&`
//! across trials (`Send + Sync`); nothing here is mutated by a trial.

pub mod hand;
pub mod init;
pub mod mesh;
pub mod models;
pub mod object;
pub mod report;
pub mod scene;
pub mod urdf;

pub use hand::{FingerId, HandModel};
pub use models::Models;
pub use object::ObjectModel;
pub use scene::Scene;
pub use urdf::{JointId, KinematicTree, LinkId};
