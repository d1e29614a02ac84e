//! The vision stage (SPEC §6): a ray-cast renderer of the human hand, gradient-orientation
//! histograms, the synthetic database and its file format, exact and LSH nearest neighbours,
//! the distance-weighted vote with rotation averaging, held-out evaluation, and the step that
//! turns a recognised grasp into the same trial input a scene file gives ([`pipeline`]).

pub mod dataset;
pub mod db;
pub mod hog;
pub mod io;
pub mod knn;
pub mod pipeline;
pub mod render;
