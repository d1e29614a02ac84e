//! Gradient-orientation histograms (HOG-like) of a grayscale image (SPEC §6).
//!
//! Gradients by central differences; each pixel votes its gradient magnitude into the
//! orientation bins of its cell, linearly split between the two nearest bin centres. Bins are
//! *gradient* orientations (the edge normal), unsigned (0–180°) by default, bin i centred at
//! i·180°/bins; so a vertical step edge (horizontal gradient) lands in bin 0. The feature is the
//! concatenation of all cell histograms, L2-normalised as a whole (robust to contrast).

/// A grayscale image, row-major, values in [0, 1].
#[derive(Clone, Debug, PartialEq)]
pub struct GrayImage {
    /// Width, px.
    pub width: usize,
    /// Height, px.
    pub height: usize,
    /// `width * height` intensities.
    pub data: Vec<f32>,
}

impl GrayImage {
    /// A black image.
    pub fn new(width: usize, height: usize) -> Self {
        GrayImage {
            width,
            height,
            data: vec![0.0; width * height],
        }
    }
    /// Pixel (x, y), clamped at the border.
    pub fn at(&self, x: isize, y: isize) -> f32 {
        let x = x.clamp(0, self.width as isize - 1) as usize;
        let y = y.clamp(0, self.height as isize - 1) as usize;
        self.data[y * self.width + x]
    }
}

/// Descriptor parameters (configurable; defaults in parentheses).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HogParams {
    /// Cell side, px (8).
    pub cell: usize,
    /// Orientation bins (9).
    pub bins: usize,
    /// Signed orientations 0–360° instead of 0–180° (false).
    pub signed: bool,
}

impl Default for HogParams {
    fn default() -> Self {
        HogParams {
            cell: 8,
            bins: 9,
            signed: false,
        }
    }
}

impl HogParams {
    /// Feature length for an image size.
    pub fn len(&self, width: usize, height: usize) -> usize {
        (width / self.cell) * (height / self.cell) * self.bins
    }
}

/// The descriptor of `img`. Empty (all-zero) images give an all-zero vector.
pub fn hog(img: &GrayImage, p: &HogParams) -> Vec<f32> {
    let (cx, cy) = (img.width / p.cell.max(1), img.height / p.cell.max(1));
    let mut h = vec![0.0f32; cx * cy * p.bins];
    let range = if p.signed {
        std::f32::consts::TAU
    } else {
        std::f32::consts::PI
    };
    let bw = range / p.bins as f32;
    for y in 0..cy * p.cell {
        for x in 0..cx * p.cell {
            let (xi, yi) = (x as isize, y as isize);
            let gx = img.at(xi + 1, yi) - img.at(xi - 1, yi);
            let gy = img.at(xi, yi + 1) - img.at(xi, yi - 1);
            let m = (gx * gx + gy * gy).sqrt();
            if m < 1e-9 {
                continue;
            }
            let mut a = gy.atan2(gx);
            if a < 0.0 {
                a += std::f32::consts::TAU;
            }
            if !p.signed && a >= std::f32::consts::PI {
                a -= std::f32::consts::PI;
            }
            let pos = a / bw;
            let b0 = pos.floor() as usize % p.bins;
            let b1 = (b0 + 1) % p.bins;
            let f = pos - pos.floor();
            let cell = (y / p.cell) * cx + x / p.cell;
            h[cell * p.bins + b0] += m * (1.0 - f);
            h[cell * p.bins + b1] += m * f;
        }
    }
    let n = h.iter().map(|v| v * v).sum::<f32>().sqrt();
    if n > 1e-12 {
        for v in &mut h {
            *v /= n;
        }
    }
    h
}
