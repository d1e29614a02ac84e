//! Vision stage building blocks (SPEC §6): gradient-orientation histograms, the database file,
//! exact and LSH nearest neighbours, the distance-weighted vote and rotation averaging. The
//! renderer, evaluation and the `vision`/`classify`/`pipeline` commands are not built yet.

pub mod dataset;
pub mod db;
pub mod hog;
pub mod io;
pub mod knn;
pub mod render;
