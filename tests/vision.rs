//! Vision building blocks: HOG of step edges, the weighted vote and rotation averaging against
//! hand-computed values, LSH recall against the exact search, and the database file format.
use graspmap::vision::db::Database;
use graspmap::vision::hog::{hog, GrayImage, HogParams};
use graspmap::vision::knn::*;
use std::path::Path;

fn step(vertical: bool) -> GrayImage {
    let mut img = GrayImage::new(32, 32);
    for y in 0..32 {
        for x in 0..32 {
            img.data[y * 32 + x] = if (if vertical { x } else { y }) >= 16 {
                1.0
            } else {
                0.0
            };
        }
    }
    img
}

fn bin_mass(h: &[f32], bins: usize) -> Vec<f32> {
    let mut m = vec![0.0; bins];
    for (i, v) in h.iter().enumerate() {
        m[i % bins] += v;
    }
    m
}

#[test]
fn hog_of_a_step_edge_lands_in_the_bin_of_its_gradient_orientation() {
    let p = HogParams::default();
    let v = bin_mass(&hog(&step(true), &p), p.bins);
    // Vertical edge: horizontal gradient, 0°: bin 0.
    let total: f32 = v.iter().sum();
    assert!(v[0] / total > 0.99, "{v:?}");
    // Horizontal edge: vertical gradient, 90° = bin 4.5 of 9: split between bins 4 and 5.
    let h = bin_mass(&hog(&step(false), &p), p.bins);
    let t: f32 = h.iter().sum();
    assert!(
        (h[4] + h[5]) / t > 0.99 && (h[4] - h[5]).abs() / t < 0.01,
        "{h:?}"
    );
    // Only the cells along the edge respond.
    let f = hog(&step(true), &p);
    let cells_with_mass = f
        .chunks(p.bins)
        .filter(|c| c.iter().sum::<f32>() > 1e-6)
        .count();
    assert_eq!(
        cells_with_mass, 8,
        "two columns of 4 cells straddle the edge at x = 16"
    );
    assert_eq!(f.len(), p.len(32, 32));
    assert!(
        hog(&GrayImage::new(32, 32), &p).iter().all(|v| *v == 0.0),
        "blank image: zero feature"
    );
}

#[test]
fn weighted_vote_matches_hand_computation() {
    // Weights 1/d: class 1 gets 1/0.5 + 1/2 = 2.5, class 2 gets 1/1 + 1/1 = 2.0 → class 1, 2.5/4.5.
    let (c, conf) = vote(&[(1, 0.5), (2, 1.0), (2, 1.0), (1, 2.0)]).unwrap();
    assert_eq!(c, 1);
    assert!((conf - 2.5 / 4.5).abs() < 1e-4, "{conf}");
    assert_eq!(vote(&[]), None);
}

#[test]
fn rotation_average_of_known_rotations() {
    let qz = |deg: f32| {
        let h = deg.to_radians() / 2.0;
        [0.0, 0.0, h.sin(), h.cos()]
    };
    // ±20° about z, equal weights → identity; q and −q are the same rotation.
    let neg = |q: [f32; 4]| q.map(|v| -v);
    let m = average_rotation(&[qz(20.0), neg(qz(-20.0))], &[1.0, 1.0]).unwrap();
    assert!(rotation_angle_deg(m, [0.0, 0.0, 0.0, 1.0]) < 0.01, "{m:?}");
    // 0° and 30° with weights 2:1 → about 10° (the chordal mean is within 0.2° of the arc mean).
    let m = average_rotation(&[qz(0.0), qz(30.0)], &[2.0, 1.0]).unwrap();
    assert!(
        (rotation_angle_deg(m, qz(0.0)) - 10.0).abs() < 0.3,
        "{}",
        rotation_angle_deg(m, qz(0.0))
    );
    // Raw Euler averaging of 170° and −170° would give 0°; the proper mean is 180°.
    let m = average_rotation(&[qz(170.0), qz(-170.0)], &[1.0, 1.0]).unwrap();
    assert!(rotation_angle_deg(m, qz(180.0)) < 0.01);
    assert!(
        average_rotation(&[], &[]).is_none() && average_rotation(&[[0.0; 4]], &[1.0]).is_none()
    );
}

#[test]
fn lsh_returns_the_exact_neighbours_for_most_queries() {
    // 6 clusters × 300 points in 36-D, queries near cluster members.
    let dim = 36;
    let mut s = 7u64;
    let mut r = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s % 10_000) as f32 / 10_000.0 - 0.5
    };
    let centres: Vec<Vec<f32>> = (0..6)
        .map(|_| (0..dim).map(|_| r() * 4.0).collect())
        .collect();
    let mut db = Vec::new();
    for i in 0..1800 {
        for c in &centres[i % 6] {
            db.push(c + r() * 0.6);
        }
    }
    let lsh = Lsh::build(&db, dim, 12, 10, 1);
    let (mut hit, mut total) = (0, 0);
    for q in 0..100 {
        let query: Vec<f32> = (0..dim)
            .map(|k| db[(q * 17) * dim + k] + r() * 0.05)
            .collect();
        let exact: Vec<usize> = knn_exact(&db, dim, &query, 5)
            .iter()
            .map(|n| n.index)
            .collect();
        let approx: Vec<usize> = lsh.query(&db, &query, 5).iter().map(|n| n.index).collect();
        hit += exact.iter().filter(|i| approx.contains(i)).count();
        total += exact.len();
    }
    let recall = hit as f32 / total as f32;
    assert!(recall >= 0.9, "recall@5 {recall}");
}

#[test]
fn database_round_trips_and_rejects_bad_files() {
    let hog = HogParams::default();
    let dim = hog.len(16, 16);
    let db = Database {
        width: 16,
        height: 16,
        hog,
        dim,
        classes: vec![1, 9],
        orientations: vec![[0.0, 0.0, 0.0, 1.0], [0.0, 1.0, 0.0, 0.0]],
        features: (0..2 * dim).map(|i| i as f32).collect(),
    };
    let b = db.to_bytes();
    assert_eq!(Database::from_bytes(&b, Path::new("db.bin")).unwrap(), db);
    let mut v2 = b.clone();
    v2[8] = 2;
    assert!(Database::from_bytes(&v2, Path::new("db.bin"))
        .unwrap_err()
        .to_string()
        .contains("unsupported database version 2"));
    assert!(Database::from_bytes(&b[..b.len() - 3], Path::new("db.bin"))
        .unwrap_err()
        .to_string()
        .contains("truncated"));
    assert!(Database::from_bytes(b"PNG....", Path::new("x.png"))
        .unwrap_err()
        .to_string()
        .contains("x.png"));
}

fn human_and_postures() -> (
    graspmap::model::HandModel,
    Vec<(graspmap::GraspType, Vec<f32>)>,
) {
    let mut models =
        graspmap::model::Models::with_human(&super::util::repo().join("hands"), &[]).unwrap();
    for e in std::fs::read_dir(super::util::repo().join("scenes")).unwrap() {
        models.add_scene(&e.unwrap().path()).unwrap();
    }
    let p = graspmap::vision::dataset::postures(&models).unwrap();
    (models.human, p)
}

#[test]
fn held_out_renders_are_classified_well_above_chance() {
    use graspmap::vision::dataset::{build, evaluate};
    let (human, postures) = human_and_postures();
    let hogp = HogParams::default();
    // 6 x 200 database; 6 x 20 held-out renders with other viewpoints, noise, blur and scale.
    let db = build(&human, &postures, 200, 48, &hogp, 1);
    assert_eq!(db.classes.len(), 1200);
    let e = evaluate(&db, None, &human, &postures, 20, 5, 99);
    // Measured 40.8 % on exactly this set (`vision build-db --per-grasp 200` + `vision eval
    // --per-grasp 20`; chance 16.7 %); the bound is set below it, not tuned on it.
    assert!(e.accuracy > 0.35, "accuracy {}", e.accuracy);
    assert_eq!(e.confusion.iter().flatten().sum::<usize>(), 120);
    // The approximate index finds most exact neighbours on real descriptors.
    let lsh = Lsh::build(&db.features, db.dim, 16, 8, 7);
    let (mut hit, mut total) = (0, 0);
    for i in (0..1200).step_by(37) {
        let q = &db.features[i * db.dim..(i + 1) * db.dim];
        let ex: Vec<usize> = knn_exact(&db.features, db.dim, q, 5)
            .iter()
            .map(|n| n.index)
            .collect();
        let ap: Vec<usize> = lsh
            .query(&db.features, q, 5)
            .iter()
            .map(|n| n.index)
            .collect();
        hit += ex.iter().filter(|x| ap.contains(x)).count();
        total += ex.len();
    }
    assert!(
        hit as f32 / total as f32 >= 0.6,
        "recall {}",
        hit as f32 / total as f32
    );
}

#[test]
fn renders_are_deterministic_and_show_the_hand() {
    use graspmap::vision::dataset::{sample, Variation};
    let (human, postures) = human_and_postures();
    let var = Variation {
        posture_rad: 0.05,
        scale: (1.0, 1.0),
        noise: 0.0,
        blur: false,
    };
    let (a, qa) = sample(&human, &postures[0].1, 48, &var, 5);
    let (b, qb) = sample(&human, &postures[0].1, 48, &var, 5);
    assert_eq!(a, b);
    assert_eq!(qa, qb);
    let covered = a.data.iter().filter(|v| **v > 0.0).count();
    assert!(
        covered > 48 * 48 / 20 && covered < 48 * 48,
        "hand covers {covered} px"
    );
}
