//! Quasi-static quality of a final grasp, the two scores GraspIt! and Simox report: the
//! Ferrari–Canny ε (radius of the largest origin-centred ball inside the grasp wrench space) and
//! the GWS volume. Pure functions on plain data (the VF contact set), no Rapier types.
//!
//! Conventions (Ferrari & Canny 1992, "L1" grasp wrench space, as GraspIt!'s `QualEpsilon`):
//! - every contact is a hard point contact with Coulomb friction μ, its cone linearised by
//!   `edges` unit-normal-force edges f_j = n + μ (cos θ_j t₁ + sin θ_j t₂), θ_j = 2πj/edges;
//! - a wrench is w = (f, (p − c) × f / ρ) with c the object's centre of mass and ρ its largest
//!   distance from c (so torques are in force units and the score does not depend on the unit
//!   of length);
//! - the GWS is the convex hull of all contacts' edge wrenches (each contact applies at most
//!   unit normal force, their sum at most 1); ε is the distance from the origin to the nearest
//!   hull facet when the origin is inside (force closure), else 0; the volume is the hull's
//!   6-D volume (0 when the wrenches span fewer than 6 dimensions: two point contacts cannot
//!   resist a torque about the line joining them).
//!
//! The hull is a small quickhull with simplicial facets ([`Hull`]), deterministic (facets are
//! created and visited in a fixed order), checked against hand-computed polytopes in its tests.

use crate::vf::ContactSet;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// The multiply-rotate hash of rustc (`FxHasher`): ridge keys are small integer arrays, and
/// SipHash's DoS resistance is not needed for them.
#[derive(Default)]
struct FxHasher(u64);

impl Hasher for FxHasher {
    fn write(&mut self, bytes: &[u8]) {
        let mut chunks = bytes.chunks_exact(8);
        for c in &mut chunks {
            self.write_u64(u64::from_le_bytes(c.try_into().expect("8 bytes")));
        }
        for &b in chunks.remainder() {
            self.write_u64(b as u64);
        }
    }
    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
    fn write_usize(&mut self, x: usize) {
        self.write_u64(x as u64);
    }
    fn finish(&self) -> u64 {
        self.0
    }
}

/// Quality of one grasp (`None` fields when the set has no contact).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GraspQuality {
    /// Ferrari–Canny ε (force units per unit normal force; 0 without force closure).
    pub epsilon: f64,
    /// 6-D volume of the grasp wrench space.
    pub volume: f64,
    /// Whether the origin lies strictly inside the GWS (force closure).
    pub force_closure: bool,
    /// Contacts used.
    pub contacts: usize,
}

/// The settings of the score (recorded beside it so tables say what they average).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QualitySettings {
    /// Coulomb friction coefficient of the contacts.
    pub mu: f64,
    /// Edges of each linearised friction cone (≥ 3).
    pub edges: usize,
}

impl Default for QualitySettings {
    fn default() -> Self {
        QualitySettings { mu: 0.8, edges: 8 }
    }
}

/// The edge wrenches of every contact of `set` (object frame), torques about `com` scaled by
/// 1/`rho`.
pub fn wrench_points(
    set: &ContactSet,
    com: [f64; 3],
    rho: f64,
    q: QualitySettings,
) -> Vec<[f64; 6]> {
    let rho = if rho > 0.0 && rho.is_finite() {
        rho
    } else {
        1.0
    };
    let edges = if q.mu > 0.0 { q.edges.max(3) } else { 1 };
    let mut out = Vec::new();
    for f in &set.fingers {
        for c in &f.contacts {
            let Some(n) = unit(c.normal) else { continue };
            let (t1, t2) = tangents(n);
            let r = sub(c.position, com);
            for j in 0..edges {
                let th = std::f64::consts::TAU * j as f64 / edges as f64;
                let (s, co) = th.sin_cos();
                let force = [
                    n[0] + q.mu * (co * t1[0] + s * t2[0]),
                    n[1] + q.mu * (co * t1[1] + s * t2[1]),
                    n[2] + q.mu * (co * t1[2] + s * t2[2]),
                ];
                let tq = cross(r, force);
                out.push([
                    force[0],
                    force[1],
                    force[2],
                    tq[0] / rho,
                    tq[1] / rho,
                    tq[2] / rho,
                ]);
            }
        }
    }
    out
}

/// ε and GWS volume of a contact set.
pub fn grasp_quality(
    set: &ContactSet,
    com: [f64; 3],
    rho: f64,
    q: QualitySettings,
) -> GraspQuality {
    let contacts = set.fingers.iter().map(|f| f.contacts.len()).sum();
    let w = wrench_points(set, com, rho, q);
    match Hull::<6>::new(&w) {
        Some(h) => {
            let d = h.min_offset();
            GraspQuality {
                epsilon: d.max(0.0),
                volume: h.volume(),
                force_closure: d > 0.0,
                contacts,
            }
        }
        None => GraspQuality {
            epsilon: 0.0,
            volume: 0.0,
            force_closure: false,
            contacts,
        },
    }
}

/// One simplicial facet: its D vertices and the outward unit normal n with offset b
/// (n·x = b on the facet, n·x < b inside).
#[derive(Clone, Debug)]
struct Facet<const D: usize> {
    verts: [usize; D],
    normal: [f64; D],
    offset: f64,
    outside: Vec<usize>,
    alive: bool,
}

/// Convex hull of a point set in D dimensions (quickhull, simplicial facets).
#[derive(Clone, Debug)]
pub struct Hull<const D: usize> {
    points: Vec<[f64; D]>,
    facets: Vec<Facet<D>>,
    interior: [f64; D],
    /// Ridge (the facet's vertices with one replaced by [`NONE`], sorted) → its two
    /// facets; only while building (looked up, never iterated: the order stays fixed).
    ridges: HashMap<[u32; D], [u32; 2], BuildHasherDefault<FxHasher>>,
    /// Rounding broke the surface while building (checked, then rebuilt with more joggle).
    broken: bool,
}

impl<const D: usize> Hull<D> {
    /// The hull of `points`, or `None` when they span fewer than D dimensions (within a
    /// relative tolerance of 1e-9) or contain a non-finite number.
    pub fn new(points: &[[f64; D]]) -> Option<Hull<D>> {
        // Indices are stored as u32 (ridge keys stay small); a grasp has a few hundred points.
        if points.len() <= D
            || points.len() >= NONE as usize / 2
            || points.iter().flatten().any(|x| !x.is_finite())
        {
            return None;
        }
        let scale = points
            .iter()
            .flatten()
            .fold(0.0f64, |m, x| m.max(x.abs()))
            .max(f64::MIN_POSITIVE);
        let simplex = initial_simplex(points, 1e-9 * scale)?;
        // As qhull's `QJ`: joggle the input into general position, check the hull, and joggle
        // harder when rounding broke it (degenerate sets: coplanar cone edges, repeated
        // contacts). The scores move by about the joggle, 1e-7 to 1e-3 of the wrench scale.
        for joggle_size in [1e-7, 1e-5, 1e-3] {
            if let Some(h) = Self::build(points, &simplex, scale, joggle_size) {
                return Some(h);
            }
        }
        None
    }

    /// One quickhull run on the joggled points; `None` if the result fails its checks.
    fn build(
        points: &[[f64; D]],
        simplex: &[usize],
        scale: f64,
        joggle_size: f64,
    ) -> Option<Hull<D>> {
        let tol = 1e-9 * scale;
        let mut interior = [0.0; D];
        for &i in simplex {
            for k in 0..D {
                interior[k] += points[i][k] / (D + 1) as f64;
            }
        }
        let mut h = Hull {
            points: joggle(points, scale * joggle_size),
            facets: Vec::new(),
            interior,
            ridges: HashMap::default(),
            broken: false,
        };
        for omit in 0..=D {
            let mut v = [0usize; D];
            let mut k = 0;
            for (j, &p) in simplex.iter().enumerate() {
                if j != omit {
                    v[k] = p;
                    k += 1;
                }
            }
            h.push_facet(v)?;
        }
        let first: Vec<usize> = (0..h.facets.len()).collect();
        let rest: Vec<usize> = (0..points.len()).filter(|i| !simplex.contains(i)).collect();
        h.assign(&rest, &first, tol);
        // Quickhull: take the farthest outside point of the first facet that has one; the
        // facets it sees are found by walking across ridges from that facet (a connected
        // region, as in exact arithmetic), their boundary is the horizon it is coned onto.
        let mut cursor = 0;
        let mut seen = Vec::new();
        while cursor < h.facets.len() {
            if !h.facets[cursor].alive || h.facets[cursor].outside.is_empty() {
                cursor += 1;
                continue;
            }
            let f = &h.facets[cursor];
            let apex = *f
                .outside
                .iter()
                .max_by(|&&a, &&b| {
                    f.dist(&h.points[a])
                        .total_cmp(&f.dist(&h.points[b]))
                        .then(b.cmp(&a))
                })
                .expect("non-empty");
            let p = h.points[apex];
            seen.resize(h.facets.len(), false);
            let mut visible = vec![cursor];
            seen[cursor] = true;
            let mut horizon = Vec::new();
            let mut i = 0;
            while i < visible.len() {
                let fi = visible[i];
                i += 1;
                for key in ridge_keys(&h.facets[fi].verts) {
                    let Some(&pair) = h.ridges.get(&key) else {
                        continue;
                    };
                    let other = if pair[0] == fi as u32 {
                        pair[1]
                    } else {
                        pair[0]
                    };
                    if other == NONE || seen[other as usize] {
                        continue;
                    }
                    // Strictly above, not above a tolerance: the joggle puts the points in
                    // general position, and a tolerance here can cut the region the apex sees
                    // in two (leaving a fold in the hull).
                    let other = other as usize;
                    if h.facets[other].dist(&p) > 0.0 {
                        seen[other] = true;
                        visible.push(other);
                    } else {
                        horizon.push(key);
                    }
                }
            }
            let mut orphans = Vec::new();
            for &fi in &visible {
                seen[fi] = false;
                h.kill_facet(fi, &mut orphans);
            }
            let start = h.facets.len();
            for r in horizon {
                let mut v = r.map(|x| x as usize);
                v[D - 1] = apex; // the sentinel sorts last
                                 // A sliver within tolerance is left out: the hull stays closed by its neighbours'
                                 // ridges only approximately, which the final pass tolerates.
                if h.push_facet(v).is_none() {
                    h.broken = true; // a flat facet: rounding, joggle harder
                }
            }
            orphans.retain(|&i| i != apex);
            orphans.sort_unstable();
            orphans.dedup();
            let new: Vec<usize> = (start..h.facets.len()).collect();
            h.assign(&orphans, &new, tol);
        }
        // Checks: a closed simplicial surface (every ridge between exactly two facets) with
        // every point inside every facet.
        if h.broken || h.ridges.values().any(|p| p.contains(&NONE)) {
            return None;
        }
        h.facets.retain(|f| f.alive);
        h.facets.shrink_to_fit();
        h.ridges.clear();
        // Points within `tol` of a facet were taken as on it: allow that, and a little more.
        let check = 100.0 * tol;
        for f in &h.facets {
            if h.points.iter().any(|p| f.dist(p) > check) {
                return None;
            }
        }
        Some(h)
    }

    fn kill_facet(&mut self, fi: usize, orphans: &mut Vec<usize>) {
        let f = &mut self.facets[fi];
        f.alive = false;
        orphans.append(&mut f.outside);
        for key in ridge_keys(&f.verts) {
            if let Some(pair) = self.ridges.get_mut(&key) {
                for x in pair.iter_mut() {
                    if *x == fi as u32 {
                        *x = NONE;
                    }
                }
                if pair == &[NONE; 2] {
                    self.ridges.remove(&key);
                }
            }
        }
    }

    fn push_facet(&mut self, verts: [usize; D]) -> Option<()> {
        let (normal, offset) = hyperplane(&verts.map(|i| self.points[i]), &self.interior)?;
        let idx = self.facets.len() as u32;
        for key in ridge_keys(&verts) {
            let pair = self.ridges.entry(key).or_insert([NONE; 2]);
            if pair[0] == NONE {
                pair[0] = idx;
            } else {
                if pair[1] != NONE {
                    self.broken = true; // a third facet on one ridge
                }
                pair[1] = idx;
            }
        }
        self.facets.push(Facet {
            verts,
            normal,
            offset,
            outside: Vec::new(),
            alive: true,
        });
        Some(())
    }

    /// Gives each point to the first facet (of `facets`, in order) it lies outside of.
    fn assign(&mut self, pts: &[usize], facets: &[usize], tol: f64) {
        for &i in pts {
            let p = self.points[i];
            if let Some(&f) = facets.iter().find(|&&f| self.facets[f].dist(&p) > tol) {
                self.facets[f].outside.push(i);
            }
        }
    }

    /// Number of facets.
    pub fn facet_count(&self) -> usize {
        self.facets.len()
    }

    /// The smallest facet offset: the distance from the origin to the boundary when the origin
    /// is inside (positive), negative or zero when it is not.
    pub fn min_offset(&self) -> f64 {
        self.facets
            .iter()
            .map(|f| f.offset)
            .fold(f64::INFINITY, f64::min)
    }

    /// D-volume: the sum of the simplices (interior point, facet).
    pub fn volume(&self) -> f64 {
        let fact: f64 = (1..=D).map(|k| k as f64).product();
        self.facets
            .iter()
            .map(|f| {
                let m: [[f64; D]; D] = std::array::from_fn(|r| {
                    std::array::from_fn(|k| self.points[f.verts[r]][k] - self.interior[k])
                });
                det(m).abs()
            })
            .sum::<f64>()
            / fact
    }
}

impl<const D: usize> Facet<D> {
    fn dist(&self, p: &[f64; D]) -> f64 {
        dot(&self.normal, p) - self.offset
    }
}

/// The unit normal through D points, oriented away from `inside`, with its offset; `None` if
/// the points are (nearly) affinely dependent.
fn hyperplane<const D: usize>(v: &[[f64; D]; D], inside: &[f64; D]) -> Option<([f64; D], f64)> {
    let rows: Vec<[f64; D]> = (1..D)
        .map(|i| std::array::from_fn(|k| v[i][k] - v[0][k]))
        .collect();
    let basis = orthonormal(&rows)?;
    // The unit axis with the largest residual off the facet's span gives the normal.
    let mut best: Option<[f64; D]> = None;
    let mut best_len = 0.0;
    for axis in 0..D {
        let mut e = [0.0; D];
        e[axis] = 1.0;
        let r = residual(&e, &basis);
        let l = dot(&r, &r);
        if l > best_len {
            best_len = l;
            best = Some(r);
        }
    }
    let mut n = best?;
    let l = best_len.sqrt();
    for x in &mut n {
        *x /= l;
    }
    let mut b = dot(&n, &v[0]);
    if dot(&n, inside) > b {
        n = n.map(|x| -x);
        b = -b;
    }
    Some((n, b))
}

/// Modified Gram–Schmidt; `None` if a vector is (nearly) dependent on the previous ones.
fn orthonormal<const D: usize>(rows: &[[f64; D]]) -> Option<Vec<[f64; D]>> {
    let mut out: Vec<[f64; D]> = Vec::with_capacity(rows.len());
    for r in rows {
        let len0 = dot(r, r).sqrt();
        let mut u = residual(r, &out);
        let l = dot(&u, &u).sqrt();
        // (NaN-safe: a non-finite length is dependent too.)
        if l.is_nan() || l <= 1e-10 * len0.max(f64::MIN_POSITIVE) || l == 0.0 {
            return None;
        }
        for x in &mut u {
            *x /= l;
        }
        out.push(u);
    }
    Some(out)
}

fn residual<const D: usize>(v: &[f64; D], basis: &[[f64; D]]) -> [f64; D] {
    let mut u = *v;
    for b in basis {
        let d = dot(&u, b);
        for k in 0..D {
            u[k] -= d * b[k];
        }
    }
    u
}

/// The D ridges of a simplicial facet, each as its vertices with the omitted one replaced by
/// [`NONE`], sorted (so the sentinel is last).
fn ridge_keys<const D: usize>(verts: &[usize; D]) -> [[u32; D]; D] {
    std::array::from_fn(|omit| {
        let mut r = verts.map(|v| v as u32);
        r[omit] = NONE;
        r.sort_unstable();
        r
    })
}

/// "No facet" / the omitted vertex in a ridge key.
const NONE: u32 = u32::MAX;

/// The points moved by a deterministic pseudo-random offset of at most `size` per coordinate.
fn joggle<const D: usize>(points: &[[f64; D]], size: f64) -> Vec<[f64; D]> {
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    points
        .iter()
        .map(|p| {
            std::array::from_fn(|k| {
                state = state
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                let u = (state >> 11) as f64 / (1u64 << 53) as f64;
                p[k] + size * (2.0 * u - 1.0)
            })
        })
        .collect()
}

/// D+1 affinely independent points, each the farthest from the affine hull of the previous.
fn initial_simplex<const D: usize>(pts: &[[f64; D]], tol: f64) -> Option<Vec<usize>> {
    let first = (0..pts.len()).min_by(|&a, &b| pts[a][0].total_cmp(&pts[b][0]).then(a.cmp(&b)))?;
    let mut chosen = vec![first];
    let mut basis: Vec<[f64; D]> = Vec::new();
    while chosen.len() <= D {
        let o = pts[first];
        let mut best = None;
        let mut best_d = tol;
        for (i, p) in pts.iter().enumerate() {
            let d: [f64; D] = std::array::from_fn(|k| p[k] - o[k]);
            let r = residual(&d, &basis);
            let l = dot(&r, &r).sqrt();
            if l > best_d {
                best_d = l;
                best = Some((i, r, l));
            }
        }
        let (i, r, l) = best?;
        chosen.push(i);
        basis.push(r.map(|x| x / l));
    }
    Some(chosen)
}

/// Determinant by Gaussian elimination with partial pivoting.
fn det<const D: usize>(mut m: [[f64; D]; D]) -> f64 {
    let mut d = 1.0;
    for c in 0..D {
        let p = (c..D)
            .max_by(|&a, &b| m[a][c].abs().total_cmp(&m[b][c].abs()))
            .unwrap_or(c);
        if m[p][c] == 0.0 {
            return 0.0;
        }
        if p != c {
            m.swap(p, c);
            d = -d;
        }
        d *= m[c][c];
        let pivot = m[c];
        for row in m.iter_mut().skip(c + 1) {
            let f = row[c] / pivot[c];
            for (x, p) in row.iter_mut().zip(pivot.iter()).skip(c) {
                *x -= f * p;
            }
        }
    }
    d
}

fn dot<const D: usize>(a: &[f64; D], b: &[f64; D]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn unit(v: [f64; 3]) -> Option<[f64; 3]> {
    let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    (l > 0.0 && l.is_finite()).then(|| [v[0] / l, v[1] / l, v[2] / l])
}

/// Two unit tangents completing `n` to a right-handed frame (fixed rule: deterministic).
fn tangents(n: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let a = if n[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let t1 = unit(cross(n, a)).expect("n not parallel to a");
    (t1, cross(n, t1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vf::{Contact, FingerContacts};

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * b.abs().max(1.0)
    }

    #[test]
    fn unit_square_and_cube_by_hand() {
        let sq = [
            [0.0, 0.0],
            [1.0, 0.0],
            [1.0, 1.0],
            [0.0, 1.0],
            [0.5, 0.5],
            [0.2, 0.7],
        ];
        let h = Hull::<2>::new(&sq).unwrap();
        assert!(close(h.volume(), 1.0, 1e-5));
        assert_eq!(h.facet_count(), 4);
        // Origin on the boundary: offset 0.
        assert!(h.min_offset().abs() < 1e-5);
        let mut cube = Vec::new();
        for i in 0..8 {
            cube.push([
                (i & 1) as f64 * 2.0 - 1.0,
                ((i >> 1) & 1) as f64 * 2.0 - 1.0,
                ((i >> 2) & 1) as f64 * 2.0 - 1.0,
            ]);
        }
        cube.push([0.1, -0.2, 0.3]);
        let h = Hull::<3>::new(&cube).unwrap();
        assert!(close(h.volume(), 8.0, 1e-5));
        assert!(close(h.min_offset(), 1.0, 1e-5));
        assert_eq!(h.facet_count(), 12, "6 faces, 2 triangles each");
    }

    #[test]
    fn six_dimensional_cross_polytope_and_hypercube_by_hand() {
        // Cross-polytope conv{±e_i}: volume 2^6/6!, inradius 1/√6, 2^6 facets.
        let mut pts = Vec::new();
        for i in 0..6 {
            for s in [1.0, -1.0] {
                let mut p = [0.0; 6];
                p[i] = s;
                pts.push(p);
            }
        }
        let h = Hull::<6>::new(&pts).unwrap();
        assert!(close(h.volume(), 64.0 / 720.0, 1e-5), "{}", h.volume());
        assert!(close(h.min_offset(), 1.0 / 6f64.sqrt(), 1e-5));
        assert_eq!(h.facet_count(), 64);
        // Hypercube [-1, 1]^6 plus interior points: volume 64, inradius 1.
        let mut cube: Vec<[f64; 6]> = (0..64)
            .map(|i| std::array::from_fn(|k| if (i >> k) & 1 == 1 { 1.0 } else { -1.0 }))
            .collect();
        cube.push([0.3, -0.1, 0.2, 0.0, 0.5, -0.4]);
        // (32 points on every facet: the most degenerate input there is, which takes the
        // 1e-5 joggle; the volume moves by a few 1e-5.)
        let h = Hull::<6>::new(&cube).unwrap();
        assert!(close(h.volume(), 64.0, 1e-4), "{}", h.volume());
        assert!(close(h.min_offset(), 1.0, 1e-4));
        // Shifted so the origin is outside: no force closure.
        let shifted: Vec<[f64; 6]> = pts
            .iter()
            .map(|p| {
                let mut q = *p;
                q[0] += 2.0;
                q
            })
            .collect();
        assert!(Hull::<6>::new(&shifted).unwrap().min_offset() < 0.0);
        // A 5-dimensional set has no 6-D hull.
        let flat: Vec<[f64; 6]> = cube
            .iter()
            .map(|p| {
                let mut q = *p;
                q[5] = 0.0;
                q
            })
            .collect();
        assert!(Hull::<6>::new(&flat).is_none());
    }

    #[test]
    fn hull_is_independent_of_point_order() {
        let pts: Vec<[f64; 6]> = (0..80)
            .map(|i| {
                std::array::from_fn(|k| {
                    ((i * 37 + k * 11) % 17) as f64 / 8.0 - 1.0 + 0.01 * k as f64 * (i % 3) as f64
                })
            })
            .collect();
        let a = Hull::<6>::new(&pts).unwrap();
        let mut rev = pts.clone();
        rev.reverse();
        let b = Hull::<6>::new(&rev).unwrap();
        // The joggle (≤ 1e-5 of the scale for this degenerate grid) bounds the difference.
        assert!(
            close(a.volume(), b.volume(), 1e-4),
            "{} {}",
            a.volume(),
            b.volume()
        );
        assert!(close(a.min_offset(), b.min_offset(), 1e-4));
        // Every point is inside or on every facet, and every facet touches the points.
        for f in &a.facets {
            let support = pts.iter().map(|p| f.dist(p)).fold(f64::MIN, f64::max);
            assert!(support.abs() <= 1e-4, "{support}");
        }
    }

    fn set(contacts: &[([f64; 3], [f64; 3])]) -> ContactSet {
        ContactSet {
            version: 1,
            frame: String::new(),
            fingers: contacts
                .iter()
                .enumerate()
                .map(|(i, (p, n))| FingerContacts {
                    finger: format!("f{i}"),
                    contacts: vec![Contact {
                        position: *p,
                        normal: *n,
                        force: None,
                    }],
                })
                .collect(),
        }
    }

    #[test]
    fn wrenches_of_one_contact_by_hand() {
        // Contact at (r, 0, 0) pushing −x, μ = 0.5, 4 edges: forces (−1, ±0.5, 0), (−1, 0, ±0.5)
        // in some rotation of the tangent frame; torques r × f / ρ.
        let s = set(&[([0.03, 0.0, 0.0], [-1.0, 0.0, 0.0])]);
        let w = wrench_points(&s, [0.0; 3], 0.03, QualitySettings { mu: 0.5, edges: 4 });
        assert_eq!(w.len(), 4);
        for p in &w {
            assert!(close(p[0], -1.0, 1e-12));
            assert!(close((p[1] * p[1] + p[2] * p[2]).sqrt(), 0.5, 1e-12));
            // τ = (0.03, 0, 0) × (fx, fy, fz) / 0.03 = (0, −fz, fy)
            assert!(p[3].abs() < 1e-12 && close(p[4], -p[2], 1e-12) && close(p[5], p[1], 1e-12));
        }
    }

    #[test]
    fn two_point_contacts_never_close_and_three_opposed_do() {
        // Antipodal pinch: no torque about the x axis is possible → no 6-D GWS.
        let pinch = set(&[
            ([0.03, 0.0, 0.0], [-1.0, 0.0, 0.0]),
            ([-0.03, 0.0, 0.0], [1.0, 0.0, 0.0]),
        ]);
        let q = grasp_quality(&pinch, [0.0; 3], 0.03, QualitySettings::default());
        assert_eq!((q.epsilon, q.volume, q.force_closure), (0.0, 0.0, false));
        // Four contacts on a sphere at tetrahedron vertices, pushing to the centre, μ = 0.8:
        // force closure; frictionless (μ = 0) they cannot resist any torque.
        let s3 = 1.0 / 3f64.sqrt();
        let tet = [[s3, s3, s3], [s3, -s3, -s3], [-s3, s3, -s3], [-s3, -s3, s3]];
        let c: Vec<_> = tet
            .iter()
            .map(|v| (v.map(|x| 0.03 * x), v.map(|x| -x)))
            .collect();
        let q = grasp_quality(&set(&c), [0.0; 3], 0.03, QualitySettings::default());
        assert!(
            q.force_closure && q.epsilon > 0.05 && q.volume > 0.0,
            "{q:?}"
        );
        let q0 = grasp_quality(
            &set(&c),
            [0.0; 3],
            0.03,
            QualitySettings { mu: 0.0, edges: 8 },
        );
        assert!(!q0.force_closure && q0.volume == 0.0);
        // ε against a direct evaluation: min over directions u of max_i u·w_i ≥ ε, and the
        // facet normals attain it.
        let w = wrench_points(&set(&c), [0.0; 3], 0.03, QualitySettings::default());
        let h = Hull::<6>::new(&w).unwrap();
        for f in &h.facets {
            let support = w.iter().map(|p| dot(&f.normal, p)).fold(f64::MIN, f64::max);
            assert!(close(support, f.offset, 1e-5));
            assert!(support >= q.epsilon - 1e-5);
        }
        // More friction, a larger wrench space.
        let q2 = grasp_quality(
            &set(&c),
            [0.0; 3],
            0.03,
            QualitySettings { mu: 1.2, edges: 8 },
        );
        assert!(q2.epsilon > q.epsilon && q2.volume > q.volume);
    }
}
