//! Image files: loading a user's PNG/JPEG of a segmented hand (dark background, bright hand,
//! roughly centred and filling the frame; any size: it is converted to gray and resized to the
//! database's size) and writing renders as PNG contact sheets.

use super::hog::GrayImage;
use crate::error::{Error, Result};
use std::path::Path;

/// Loads an image file as gray [0, 1] at `size` × `size`.
pub fn load_gray(path: &Path, size: usize) -> Result<GrayImage> {
    let bytes = std::fs::read(path).map_err(|e| Error::Io {
        path: path.to_path_buf(),
        err: e,
    })?;
    decode_gray(&bytes, path, size)
}

/// Decodes image bytes as [`load_gray`] does; `path` names them in errors.
fn decode_gray(bytes: &[u8], path: &Path, size: usize) -> Result<GrayImage> {
    if bytes.is_empty() {
        return Err(Error::parse(path, "empty file, not an image"));
    }
    let img = image::load_from_memory(bytes)
        .map_err(|e| Error::parse(path, format!("not a PNG/JPEG image: {e}")))?;
    if img.width() == 0 || img.height() == 0 {
        return Err(Error::parse(path, "image has no pixels"));
    }
    let g = image::imageops::resize(
        &img.to_luma8(),
        size as u32,
        size as u32,
        image::imageops::FilterType::Triangle,
    );
    Ok(GrayImage {
        width: size,
        height: size,
        data: g.pixels().map(|p| p.0[0] as f32 / 255.0).collect(),
    })
}

/// Loads a user's hand image (as [`load_gray`]) and refuses what cannot be one: too small to
/// hold a hand (< 16 px a side), almost no or almost all foreground (the renders it is compared
/// with show a bright hand on black filling part of the frame), or no gradient energy.
pub fn load_hand_image(path: &Path, size: usize) -> Result<GrayImage> {
    let bytes = std::fs::read(path).map_err(|e| Error::Io {
        path: path.to_path_buf(),
        err: e,
    })?;
    if let Ok((w, h)) = image::ImageReader::new(std::io::Cursor::new(&bytes))
        .with_guessed_format()
        .map_err(|e| Error::parse(path, e))?
        .into_dimensions()
    {
        if w < 16 || h < 16 {
            return Err(Error::parse(
                path,
                format!("{w}x{h} px is too small for a hand image (at least 16x16)"),
            ));
        }
    }
    let g = decode_gray(&bytes, path, size)?;
    let n = g.data.len().max(1) as f32;
    let fg = g.data.iter().filter(|&&v| v > 0.2).count() as f32 / n;
    if !(0.02..=0.85).contains(&fg) {
        return Err(Error::parse(
            path,
            format!(
                "{:.0} % of the image is foreground: not a segmented hand (a bright hand on a dark background filling part of the frame, like `vision render`)",
                fg * 100.0
            ),
        ));
    }
    let mean = g.data.iter().sum::<f32>() / n;
    let var = g.data.iter().map(|v| (v - mean) * (v - mean)).sum::<f32>() / n;
    if var < 1e-3 {
        return Err(Error::parse(
            path,
            "the image has no contrast to take gradients from",
        ));
    }
    Ok(g)
}

/// Writes gray images as one PNG grid (`cols` per row).
pub fn write_sheet(path: &Path, images: &[GrayImage], cols: usize) -> Result<()> {
    let Some(first) = images.first() else {
        return Err(Error::Usage("no images to write".into()));
    };
    let (w, h) = (first.width, first.height);
    let cols = cols.max(1);
    let rows = images.len().div_ceil(cols);
    let mut sheet = image::GrayImage::new((cols * w) as u32, (rows * h) as u32);
    for (i, img) in images.iter().enumerate() {
        let (ox, oy) = ((i % cols) * w, (i / cols) * h);
        for y in 0..h {
            for x in 0..w {
                sheet.put_pixel(
                    (ox + x) as u32,
                    (oy + y) as u32,
                    image::Luma([(img.data[y * w + x].clamp(0.0, 1.0) * 255.0).round() as u8]),
                );
            }
        }
    }
    sheet.save(path).map_err(|e| Error::Io {
        path: path.to_path_buf(),
        err: std::io::Error::other(e.to_string()),
    })
}
