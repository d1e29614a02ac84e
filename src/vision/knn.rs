//! Nearest neighbours over descriptors (SPEC §6): exact brute force and an approximate index
//! (random-hyperplane LSH, as the paper used LSH), a distance-weighted class vote, and a
//! distance-weighted rotation average (quaternion eigenvector method), never raw Euler angles.

use std::collections::HashMap;

/// A neighbour: database index and Euclidean distance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Neighbour {
    /// Index into the database.
    pub index: usize,
    /// Euclidean distance to the query.
    pub distance: f32,
}

fn dist2(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

fn top_k(mut c: Vec<Neighbour>, k: usize) -> Vec<Neighbour> {
    c.sort_by(|a, b| {
        a.distance
            .total_cmp(&b.distance)
            .then(a.index.cmp(&b.index))
    });
    c.truncate(k);
    c
}

/// Exact k nearest neighbours of `q` among rows of `db` (`dim` floats each).
pub fn knn_exact(db: &[f32], dim: usize, q: &[f32], k: usize) -> Vec<Neighbour> {
    let c = db
        .chunks_exact(dim)
        .enumerate()
        .map(|(i, r)| Neighbour {
            index: i,
            distance: dist2(r, q).sqrt(),
        })
        .collect();
    top_k(c, k)
}

/// Random-hyperplane LSH: `tables` hash tables of `bits` sign bits each; a query ranks the union
/// of its buckets exactly.
#[derive(Clone, Debug)]
pub struct Lsh {
    dim: usize,
    /// Database mean: hyperplanes pass through it (descriptors are all ≥ 0, so planes through
    /// the origin would put almost everything in one bucket).
    mean: Vec<f32>,
    bits: usize,
    planes: Vec<f32>,
    tables: Vec<HashMap<u64, Vec<u32>>>,
}

fn gauss(seed: &mut u64) -> f32 {
    let mut u = || crate::math::splitmix_unit(seed);
    let (a, b) = (u().max(1e-12), u());
    ((-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()) as f32
}

impl Lsh {
    /// Builds the index (deterministic from `seed`).
    pub fn build(db: &[f32], dim: usize, tables: usize, bits: usize, seed: u64) -> Lsh {
        let bits = bits.clamp(1, 64);
        let mut s = seed;
        let planes: Vec<f32> = (0..tables * bits * dim).map(|_| gauss(&mut s)).collect();
        let n = (db.len() / dim.max(1)).max(1) as f32;
        let mut mean = vec![0.0f32; dim];
        for r in db.chunks_exact(dim) {
            for (m, v) in mean.iter_mut().zip(r) {
                *m += v / n;
            }
        }
        let mut l = Lsh {
            dim,
            mean,
            bits,
            planes,
            tables: vec![HashMap::new(); tables],
        };
        for (i, r) in db.chunks_exact(dim).enumerate() {
            for t in 0..tables {
                let h = l.hash(t, r);
                l.tables[t].entry(h).or_default().push(i as u32);
            }
        }
        l
    }

    fn hash(&self, t: usize, v: &[f32]) -> u64 {
        let mut h = 0u64;
        for b in 0..self.bits {
            let p = &self.planes[(t * self.bits + b) * self.dim..][..self.dim];
            if p.iter()
                .zip(v)
                .zip(&self.mean)
                .map(|((a, x), m)| a * (x - m))
                .sum::<f32>()
                >= 0.0
            {
                h |= 1 << b;
            }
        }
        h
    }

    /// Approximate k nearest neighbours (falls back to exact search if no bucket matches).
    pub fn query(&self, db: &[f32], q: &[f32], k: usize) -> Vec<Neighbour> {
        let mut cand: Vec<u32> = Vec::new();
        for t in 0..self.tables.len() {
            if let Some(b) = self.tables[t].get(&self.hash(t, q)) {
                cand.extend_from_slice(b);
            }
        }
        cand.sort_unstable();
        cand.dedup();
        if cand.len() < k {
            return knn_exact(db, self.dim, q, k);
        }
        let c = cand
            .iter()
            .map(|&i| Neighbour {
                index: i as usize,
                distance: dist2(&db[i as usize * self.dim..][..self.dim], q).sqrt(),
            })
            .collect();
        top_k(c, k)
    }
}

/// Distance weight of a neighbour: 1 / (d + ε), ε = 1e-6.
pub fn weight(d: f32) -> f32 {
    1.0 / (d + 1e-6)
}

/// Distance-weighted vote over (class, distance) pairs: the winning class and its share of the
/// total weight (the confidence). Ties go to the smaller class id.
pub fn vote(neighbours: &[(u8, f32)]) -> Option<(u8, f32)> {
    let mut w: std::collections::BTreeMap<u8, f32> = std::collections::BTreeMap::new();
    for &(c, d) in neighbours {
        *w.entry(c).or_insert(0.0) += weight(d);
    }
    let total: f32 = w.values().sum();
    w.into_iter()
        .fold(None, |best: Option<(u8, f32)>, (c, x)| match best {
            Some((_, bx)) if bx >= x => best,
            _ => Some((c, x)),
        })
        .map(|(c, x)| (c, x / total))
}

/// Weighted average of unit quaternions [x, y, z, w]: the principal eigenvector of
/// Σ wᵢ qᵢ qᵢᵀ (Markley et al. 2007), which is sign-invariant (q and −q are one rotation).
pub fn average_rotation(quats: &[[f32; 4]], weights: &[f32]) -> Option<[f32; 4]> {
    if quats.is_empty() || quats.len() != weights.len() {
        return None;
    }
    let mut m = [[0.0f64; 4]; 4];
    for (q, &w) in quats.iter().zip(weights) {
        let n = q.iter().map(|v| (*v as f64).powi(2)).sum::<f64>().sqrt();
        if n < 1e-12 || !w.is_finite() || w < 0.0 {
            return None;
        }
        for i in 0..4 {
            for j in 0..4 {
                m[i][j] += w as f64 * q[i] as f64 * q[j] as f64 / (n * n);
            }
        }
    }
    // Power iteration from the highest-weight quaternion (the eigenvalues of M are ≥ 0).
    let start = quats
        .iter()
        .zip(weights)
        .max_by(|a, b| a.1.total_cmp(b.1))?
        .0;
    let mut v: [f64; 4] = [
        start[0] as f64,
        start[1] as f64,
        start[2] as f64,
        start[3] as f64,
    ];
    for _ in 0..200 {
        let mut nv = [0.0f64; 4];
        for i in 0..4 {
            nv[i] = (0..4).map(|j| m[i][j] * v[j]).sum();
        }
        let n = nv.iter().map(|x| x * x).sum::<f64>().sqrt();
        if n < 1e-300 {
            return None;
        }
        v = nv.map(|x| x / n);
    }
    if v[3] < 0.0 {
        v = v.map(|x| -x);
    }
    Some(v.map(|x| x as f32))
}

/// Angle between two rotations given as unit quaternions, degrees.
pub fn rotation_angle_deg(a: [f32; 4], b: [f32; 4]) -> f32 {
    let d: f32 = a
        .iter()
        .zip(&b)
        .map(|(x, y)| x * y)
        .sum::<f32>()
        .abs()
        .min(1.0);
    (2.0 * d.acos()).to_degrees()
}
