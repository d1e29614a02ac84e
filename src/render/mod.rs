//! Pictures of trials (issue «See the grasps»): a CPU ray caster ([`raster`]), key frames and
//! contact comparisons of a logged trial ([`trial`]), a scene's human reference grasp
//! ([`mod@reference`]), and the hands × grasps figure
//! ([`figure`]). No GPU and no system libraries; the same log gives the same PNG bytes.

pub mod figure;
pub mod font;
pub mod raster;
pub mod reference;
pub mod trial;

pub use raster::{draw, Arrow, Camera, Picture, RgbImage, Solid};
pub use reference::ReferencePicture;
pub use trial::{strip, strip_with_comparison, KeyFrame, LoggedTrial};
