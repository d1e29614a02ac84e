//! Synthetic grasp-image database and its evaluation: the human hand in each grasp's reference
//! posture (closed on its object by the human reference trial), rendered from random camera
//! orientations with posture and scale variation; held-out renders add noise and blur.

use super::db::Database;
use super::hog::{hog, GrayImage, HogParams};
use super::knn::{average_rotation, knn_exact, rotation_angle_deg, vote, weight, Lsh, Neighbour};
use super::render::{render, View};
use crate::error::{Error, Result};
use crate::math::Quat;
use crate::model::{HandModel, Models};
use crate::GraspType;

/// SplitMix64 in [0, 1).
fn unit(s: &mut u64) -> f32 {
    (crate::math::splitmix64(s) >> 11) as f32 / (1u64 << 53) as f32
}

/// A uniformly random rotation (Shoemake).
pub fn random_rotation(s: &mut u64) -> Quat {
    let (u1, u2, u3) = (
        unit(s),
        unit(s) * std::f32::consts::TAU,
        unit(s) * std::f32::consts::TAU,
    );
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    Quat::from_xyzw(a * u2.sin(), a * u2.cos(), b * u3.sin(), b * u3.cos()).normalize()
}

/// The human reference posture (final joints) of each grasp: the human reference trial of the
/// first scene (by name) of that grasp in `models`, with the default parameters.
pub fn postures(models: &Models) -> Result<Vec<(GraspType, Vec<f32>)>> {
    let params = crate::trial::Params::default();
    let mut out = Vec::new();
    for g in GraspType::ALL {
        let sc = models
            .scenes
            .values()
            .find(|s| s.grasp == g)
            .ok_or_else(|| Error::Usage(format!("no scene for grasp {g}")))?;
        let r = crate::trial::reference(models, &sc.name, &params)?;
        out.push((g, r.trial.final_joints));
    }
    Ok(out)
}

/// Rendering variation of one sample.
#[derive(Clone, Copy, Debug)]
pub struct Variation {
    /// Joint noise amplitude, rad (uniform ±).
    pub posture_rad: f32,
    /// Scale range (uniform in [lo, hi]).
    pub scale: (f32, f32),
    /// Gaussian pixel noise σ (0 = none).
    pub noise: f32,
    /// Apply a 3×3 box blur.
    pub blur: bool,
}

/// One rendered sample: image, class, camera → hand rotation.
pub fn sample(
    human: &HandModel,
    posture: &[f32],
    size: usize,
    var: &Variation,
    seed: u64,
) -> (GrayImage, Quat) {
    let mut s = seed;
    let rot = random_rotation(&mut s);
    let mut q = posture.to_vec();
    for (i, j) in human.tree.joints.iter().enumerate() {
        if let (true, Some(l)) = (j.is_movable(), j.limit) {
            q[i] = (q[i] + (unit(&mut s) * 2.0 - 1.0) * var.posture_rad).clamp(l.lower, l.upper);
        }
    }
    let scale = var.scale.0 + (var.scale.1 - var.scale.0) * unit(&mut s);
    let mut img = render(
        human,
        &q,
        &View {
            camera_t_hand: rot,
            size,
            half_extent_m: 0.12,
            scale,
        },
    );
    if var.blur {
        let src = img.clone();
        for y in 0..size {
            for x in 0..size {
                let mut acc = 0.0;
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        acc += src.at(x as isize + dx, y as isize + dy);
                    }
                }
                img.data[y * size + x] = acc / 9.0;
            }
        }
    }
    if var.noise > 0.0 {
        for p in &mut img.data {
            let (a, b) = (unit(&mut s).max(1e-9), unit(&mut s));
            let g = (-2.0 * a.ln()).sqrt() * (std::f32::consts::TAU * b).cos();
            *p = (*p + var.noise * g).clamp(0.0, 1.0);
        }
    }
    (img, rot)
}

/// Builds a database of `per_grasp` samples per grasp.
pub fn build(
    human: &HandModel,
    postures: &[(GraspType, Vec<f32>)],
    per_grasp: usize,
    size: usize,
    hogp: &HogParams,
    seed: u64,
) -> Database {
    let var = Variation {
        posture_rad: 0.05,
        scale: (0.9, 1.1),
        noise: 0.0,
        blur: false,
    };
    let mut db = Database {
        width: size,
        height: size,
        hog: *hogp,
        dim: hogp.len(size, size),
        classes: vec![],
        orientations: vec![],
        features: vec![],
    };
    let items: Vec<(usize, usize)> = (0..postures.len())
        .flat_map(|g| (0..per_grasp).map(move |i| (g, i)))
        .collect();
    use rayon::prelude::*;
    let rendered: Vec<(u8, [f32; 4], Vec<f32>)> = items
        .par_iter()
        .map(|&(g, i)| {
            let sd = crate::math::fnv1a(&[
                &seed.to_le_bytes(),
                &[postures[g].0.id()],
                &(i as u64).to_le_bytes(),
            ]);
            let (img, rot) = sample(human, &postures[g].1, size, &var, sd);
            (
                postures[g].0.id(),
                [rot.x, rot.y, rot.z, rot.w],
                hog(&img, hogp),
            )
        })
        .collect();
    for (c, o, f) in rendered {
        db.classes.push(c);
        db.orientations.push(o);
        db.features.extend(f);
    }
    db
}

/// A classification: grasp, confidence (vote share), camera → hand orientation, neighbours.
#[derive(Clone, Debug)]
pub struct Classification {
    /// Winning grasp id.
    pub grasp: u8,
    /// Its share of the neighbour weight.
    pub confidence: f32,
    /// Distance-weighted rotation average over the winning class's neighbours.
    pub orientation: [f32; 4],
    /// The k neighbours.
    pub neighbours: Vec<Neighbour>,
}

/// Classifies a feature with k neighbours (exact, or through `lsh` when given).
pub fn classify(
    db: &Database,
    lsh: Option<&Lsh>,
    feature: &[f32],
    k: usize,
) -> Option<Classification> {
    let nb = match lsh {
        Some(l) => l.query(&db.features, feature, k),
        None => knn_exact(&db.features, db.dim, feature, k),
    };
    let (grasp, confidence) = vote(
        &nb.iter()
            .map(|n| (db.classes[n.index], n.distance))
            .collect::<Vec<_>>(),
    )?;
    let mine: Vec<&Neighbour> = nb.iter().filter(|n| db.classes[n.index] == grasp).collect();
    let orientation = average_rotation(
        &mine
            .iter()
            .map(|n| db.orientations[n.index])
            .collect::<Vec<_>>(),
        &mine.iter().map(|n| weight(n.distance)).collect::<Vec<_>>(),
    )?;
    Some(Classification {
        grasp,
        confidence,
        orientation,
        neighbours: nb,
    })
}

/// Held-out evaluation figures.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Evaluation {
    /// Samples evaluated.
    pub samples: usize,
    /// Fraction classified correctly.
    pub accuracy: f32,
    /// `confusion[true][predicted]`, grasps in `GraspType::ALL` order.
    pub confusion: Vec<Vec<usize>>,
    /// Median orientation error of correctly classified samples, deg.
    pub median_orientation_error_deg: f32,
    /// 90th percentile, deg.
    pub p90_orientation_error_deg: f32,
    /// How it was measured: search (`exact` or `lsh`), k, held-out renders per grasp, and the
    /// database (sample count, image size, HOG cell and bins, FNV-1a of its bytes).
    pub setup: EvalSetup,
}

/// The settings an [`Evaluation`] was measured with (recorded in eval.json).
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct EvalSetup {
    /// `exact` or `lsh`.
    pub search: String,
    /// Neighbours voted.
    pub k: usize,
    /// Held-out renders per grasp.
    pub per_grasp: usize,
    /// Database samples.
    pub database_samples: usize,
    /// Database image side, px.
    pub database_image_px: usize,
    /// HOG cell, px.
    pub hog_cell_px: usize,
    /// HOG orientation bins.
    pub hog_bins: usize,
    /// FNV-1a of the database file's bytes (which database, without its path).
    pub database_fnv1a: String,
}

/// Evaluates `db` on `per_grasp` held-out renders per grasp (other viewpoints, noise σ 0.03,
/// blur on every other sample, scale 0.8–1.2 standing in for hand size and distance).
pub fn evaluate(
    db: &Database,
    lsh: Option<&Lsh>,
    human: &HandModel,
    postures: &[(GraspType, Vec<f32>)],
    per_grasp: usize,
    k: usize,
    seed: u64,
) -> Evaluation {
    let ids: Vec<u8> = GraspType::ALL.iter().map(|g| g.id()).collect();
    let mut confusion = vec![vec![0usize; ids.len()]; ids.len()];
    let mut errs = Vec::new();
    let mut correct = 0;
    let items: Vec<(usize, usize)> = (0..postures.len())
        .flat_map(|g| (0..per_grasp).map(move |i| (g, i)))
        .collect();
    use rayon::prelude::*;
    let results: Vec<(usize, Option<Classification>, Quat)> = items
        .par_iter()
        .map(|&(g, i)| {
            let var = Variation {
                posture_rad: 0.05,
                scale: (0.8, 1.2),
                noise: 0.03,
                blur: i % 2 == 1,
            };
            let sd = crate::math::fnv1a(&[
                b"heldout",
                &seed.to_le_bytes(),
                &[postures[g].0.id()],
                &(i as u64).to_le_bytes(),
            ]);
            let (img, rot) = sample(human, &postures[g].1, db.width, &var, sd);
            (g, classify(db, lsh, &hog(&img, &db.hog), k), rot)
        })
        .collect();
    for (g, c, rot) in results {
        let t = ids
            .iter()
            .position(|x| *x == postures[g].0.id())
            .unwrap_or(0);
        if let Some(c) = c {
            let p = ids.iter().position(|x| *x == c.grasp).unwrap_or(0);
            confusion[t][p] += 1;
            if p == t {
                correct += 1;
                errs.push(rotation_angle_deg(
                    c.orientation,
                    [rot.x, rot.y, rot.z, rot.w],
                ));
            }
        }
    }
    errs.sort_by(|a, b| a.total_cmp(b));
    let pct = |q: f32| {
        if errs.is_empty() {
            f32::NAN
        } else {
            errs[((errs.len() - 1) as f32 * q).round() as usize]
        }
    };
    let samples = items.len();
    Evaluation {
        samples,
        accuracy: correct as f32 / samples.max(1) as f32,
        confusion,
        median_orientation_error_deg: pct(0.5),
        p90_orientation_error_deg: pct(0.9),
        setup: EvalSetup {
            search: if lsh.is_some() { "lsh" } else { "exact" }.into(),
            k,
            per_grasp,
            database_samples: db.classes.len(),
            database_image_px: db.width,
            hog_cell_px: db.hog.cell,
            hog_bins: db.hog.bins,
            database_fnv1a: String::new(),
        },
    }
}

/// The confusion matrix as an SVG heat map (rows: true grasp, columns: predicted).
pub fn confusion_svg(e: &Evaluation) -> String {
    let labels: Vec<String> = GraspType::ALL
        .iter()
        .map(|g| g.label().to_string())
        .collect();
    let n = labels.len();
    let (cell, left, top) = (70, 130, 60);
    let mut s = format!("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" font-family=\"sans-serif\" font-size=\"11\">\n", left + n * cell + 20, top + n * cell + 40);
    s += &format!("<text x=\"{}\" y=\"20\" font-size=\"14\">Accuracy {:.1} %, {} held-out renders (rows: true, columns: predicted)</text>\n", 10, e.accuracy * 100.0, e.samples);
    for (r, row) in e.confusion.iter().enumerate() {
        let total = row.iter().sum::<usize>().max(1) as f32;
        s += &format!(
            "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{}</text>\n",
            left - 6,
            top + r * cell + cell / 2 + 4,
            labels[r]
        );
        for (c, v) in row.iter().enumerate() {
            let f = *v as f32 / total;
            let shade = (255.0 * (1.0 - f)).round() as u8;
            s += &format!("<rect x=\"{}\" y=\"{}\" width=\"{cell}\" height=\"{cell}\" fill=\"rgb({shade},{shade},255)\" stroke=\"#888\"/>\n", left + c * cell, top + r * cell);
            s += &format!(
                "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{v}</text>\n",
                left + c * cell + cell / 2,
                top + r * cell + cell / 2 + 4
            );
        }
    }
    for (c, l) in labels.iter().enumerate() {
        s += &format!(
            "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" font-size=\"9\">{l}</text>\n",
            left + c * cell + cell / 2,
            top + n * cell + 16
        );
    }
    s + "</svg>\n"
}
