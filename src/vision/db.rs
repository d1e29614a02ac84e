//! The grasp-image database file: a compact little-endian binary with a header.
//!
//! ```text
//! magic    8 bytes  "GMVISDB\0"
//! version  u32      1
//! dim      u32      feature length
//! count    u32      number of samples
//! width    u32      image width the features were computed at, px
//! height   u32      image height, px
//! cell     u32      HOG cell, px
//! bins     u32      HOG bins
//! signed   u32      0 or 1
//! count × { class u8, orientation 4 × f32 (camera → hand quaternion x, y, z, w), dim × f32 }
//! ```

use super::hog::HogParams;
use crate::error::{Error, Result};
use std::path::Path;

const MAGIC: &[u8; 8] = b"GMVISDB\0";

/// A database of (feature, grasp class, hand-vs-camera orientation) samples.
#[derive(Clone, Debug, PartialEq)]
pub struct Database {
    /// Image size the features were computed at.
    pub width: usize,
    /// Image height.
    pub height: usize,
    /// Descriptor parameters.
    pub hog: HogParams,
    /// Feature length.
    pub dim: usize,
    /// Grasp id per sample.
    pub classes: Vec<u8>,
    /// Camera → hand orientation per sample, quaternion [x, y, z, w].
    pub orientations: Vec<[f32; 4]>,
    /// Features, `dim` per sample, concatenated.
    pub features: Vec<f32>,
}

impl Database {
    /// Serialises to bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut b = Vec::with_capacity(40 + self.classes.len() * (17 + 4 * self.dim));
        b.extend_from_slice(MAGIC);
        for v in [
            1u32,
            self.dim as u32,
            self.classes.len() as u32,
            self.width as u32,
            self.height as u32,
            self.hog.cell as u32,
            self.hog.bins as u32,
            self.hog.signed as u32,
        ] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        for i in 0..self.classes.len() {
            b.push(self.classes[i]);
            for v in self.orientations[i] {
                b.extend_from_slice(&v.to_le_bytes());
            }
            for v in &self.features[i * self.dim..(i + 1) * self.dim] {
                b.extend_from_slice(&v.to_le_bytes());
            }
        }
        b
    }

    /// Parses bytes; `path` names the file in errors.
    pub fn from_bytes(b: &[u8], path: &Path) -> Result<Database> {
        let bad = |r: &str| Error::parse(path, format!("not a graspmap vision database: {r}"));
        if b.len() < 40 || &b[..8] != MAGIC {
            return Err(bad("bad magic (expected GMVISDB)"));
        }
        let u = |i: usize| {
            u32::from_le_bytes([b[8 + 4 * i], b[9 + 4 * i], b[10 + 4 * i], b[11 + 4 * i]]) as usize
        };
        if u(0) != 1 {
            return Err(Error::parse(
                path,
                format!(
                    "unsupported database version {} (this graspmap reads version 1)",
                    u(0)
                ),
            ));
        }
        let (dim, count, width, height, cell, bins, signed) =
            (u(1), u(2), u(3), u(4), u(5), u(6), u(7));
        // Header values are checked before anything is derived from them: a zero cell would
        // divide by zero, a huge width or count would ask for terabytes.
        if !(1..=4096).contains(&width) || !(1..=4096).contains(&height) {
            return Err(bad(&format!(
                "image size {width}x{height} outside 1..=4096 px"
            )));
        }
        if cell == 0 || cell > width.min(height) || !(1..=64).contains(&bins) {
            return Err(bad(&format!(
                "HOG cell {cell} px / {bins} bins: need 1 <= cell <= image side and 1..=64 bins"
            )));
        }
        let rec = dim
            .checked_mul(4)
            .and_then(|x| x.checked_add(17))
            .ok_or_else(|| bad("feature length overflows"))?;
        if count.checked_mul(rec).and_then(|x| x.checked_add(40)) != Some(b.len()) {
            return Err(bad(&format!(
                "size {} does not match {count} samples of {dim} features (truncated?)",
                b.len()
            )));
        }
        let hog = HogParams {
            cell,
            bins,
            signed: signed != 0,
        };
        if dim != hog.len(width, height) || dim == 0 {
            return Err(bad(
                "feature length does not match the image size and HOG parameters",
            ));
        }
        let f = |o: usize| f32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]);
        let mut db = Database {
            width,
            height,
            hog,
            dim,
            classes: Vec::with_capacity(count),
            orientations: Vec::with_capacity(count),
            features: Vec::with_capacity(count * dim),
        };
        for i in 0..count {
            let o = 40 + i * rec;
            db.classes.push(b[o]);
            db.orientations
                .push([f(o + 1), f(o + 5), f(o + 9), f(o + 13)]);
            for k in 0..dim {
                db.features.push(f(o + 17 + 4 * k));
            }
        }
        Ok(db)
    }

    /// Reads a database file.
    pub fn load(path: &Path) -> Result<Database> {
        let b = Database::read_bytes(path)?;
        Database::from_bytes(&b, path)
    }

    /// A database file's bytes; a missing file says how to build one.
    pub fn read_bytes(path: &Path) -> Result<Vec<u8>> {
        std::fs::read(path).map_err(|e| {
            if e.kind() == std::io::ErrorKind::NotFound {
                Error::Usage(format!(
                    "{}: no such vision database; build it first: graspmap vision build-db --out {} (about a minute for --per-grasp 2000)",
                    path.display(),
                    path.display()
                ))
            } else {
                Error::Io {
                    path: path.to_path_buf(),
                    err: e,
                }
            }
        })
    }
}
