//! Virtual-finger evaluation (SPEC §4). Pure functions on plain data; no Rapier types.
//!
//! Conventions (the "choice"s of SPEC §4, documented in the README):
//! - A real finger's force f_i is the sum of its contacts' force vectors, each `force · normal`
//!   with the unit inward normal; a contact without a known force counts as the unit normal.
//! - D_c(i,j) = f_i·f_j / (|f_i||f_j|), m_ij = (1 + D_c)/2. With this m, *opposite* forces give
//!   m = 0 and perpendicular ones m = 0.5 (not 0): the formula is implemented as written.
//! - C_V = ∏_{i<j in V} m_ij^ξ, ξ = 1/C(F,2) (geometric mean); a one-finger VF has C_V = 1.
//! - C_eff = ((1/N!) ∏_k C_Vk)^(1/N) over every set partition of the contacting fingers
//!   (restricted-growth enumeration, Bell(n) partitions); ties within 1e-12 go to fewer VFs,
//!   then to the first partition in enumeration order over fingers sorted by name (so the
//!   result does not depend on the order fingers are listed in).
//! - VF pose: mean position of all its contacts; orientation = mean of the contacts' unit
//!   normals, renormalised (falls back to the VF's summed force direction if that mean is 0).
//! - Fingers whose net force is zero (no contacts, or exactly cancelling ones) take no part
//!   and are listed in `ignored`.
//! - Robot vs human: VFs are matched one-to-one minimising the summed position distance
//!   (exact: all injective assignments, at most 6!/0! = 720); errors are means over matched
//!   pairs, so with unequal counts they are a lower bound and the unmatched VFs are named.

use serde::{Deserialize, Serialize};

/// One contact: position and unit inward normal (into the object), in the object frame.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Contact {
    /// Position, m.
    pub position: [f64; 3],
    /// Unit normal pointing from the hand into the object (re-normalised on input).
    pub normal: [f64; 3],
    /// Normal force magnitude, N; absent for hand-tagged contacts (then 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub force: Option<f64>,
}

/// The contacts of one real finger (the palm is a finger).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FingerContacts {
    /// Finger name, e.g. "palm", "thumb", "f1".
    pub finger: String,
    /// Its contacts.
    pub contacts: Vec<Contact>,
}

/// A contact set file (`graspmap vf`), schema version 1.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ContactSet {
    /// Schema version: 1.
    pub version: u32,
    /// Free text naming the frame (should be the object frame of the true pose).
    #[serde(default)]
    pub frame: String,
    /// Contacts grouped by real finger.
    pub fingers: Vec<FingerContacts>,
}

/// Errors of the VF stage.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VfError {
    /// A non-finite number in the input, or one beyond the range a grasp can have (its
    /// squares would overflow: a force of 1e200 N once merged opposite fingers into one VF).
    #[error("finger '{finger}' contact {index}: {what} is not finite or out of range (position within ±1000 m, force and normal components up to 1e6)")]
    NonFinite {
        /// Finger name.
        finger: String,
        /// Contact index within the finger.
        index: usize,
        /// Which field.
        what: &'static str,
    },
    /// A zero-length normal.
    #[error("finger '{finger}' contact {index}: normal has zero length")]
    ZeroNormal {
        /// Finger name.
        finger: String,
        /// Contact index.
        index: usize,
    },
    /// Negative force.
    #[error("finger '{finger}' contact {index}: force {force} < 0")]
    NegativeForce {
        /// Finger name.
        finger: String,
        /// Contact index.
        index: usize,
        /// The value.
        force: f64,
    },
    /// More than six contacting fingers (SPEC: N = 1..6).
    #[error("{0} contacting fingers; the evaluation supports at most 6 (hand + palm)")]
    TooManyFingers(usize),
    /// The same finger listed twice.
    #[error("finger '{0}' is listed twice")]
    DuplicateFinger(String),
}

/// One virtual finger of the best partition.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct VirtualFinger {
    /// Member real fingers (sorted by name).
    pub fingers: Vec<String>,
    /// Number of contacts in it.
    pub contacts: usize,
    /// Cohesive index C_V.
    pub cohesion: f64,
    /// Mean contact position, m.
    pub position: [f64; 3],
    /// Averaged unit normal.
    pub normal: [f64; 3],
}

/// Result of the VF decomposition of one grasp.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct VfDecomposition {
    /// Contacting fingers taking part, sorted by name (index order of `coupling`).
    pub fingers: Vec<String>,
    /// Fingers left out (zero net force).
    pub ignored: Vec<String>,
    /// m_ij for every pair of `fingers`.
    pub coupling: Vec<Vec<f64>>,
    /// The best partition's VFs.
    pub vfs: Vec<VirtualFinger>,
    /// Its effective index C_eff (0 when there are no contacts).
    pub c_eff: f64,
    /// Partitions evaluated (Bell(n)).
    pub partitions_evaluated: usize,
}

type V3 = [f64; 3];
fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn scale(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}
fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn norm(a: V3) -> f64 {
    dot(a, a).sqrt()
}
fn dist(a: V3, b: V3) -> f64 {
    norm([a[0] - b[0], a[1] - b[1], a[2] - b[2]])
}

/// m_ij = (1 + cos∠(f_i, f_j)) / 2 for non-zero forces.
pub fn coupling(fi: V3, fj: V3) -> f64 {
    let d = (dot(fi, fj) / (norm(fi) * norm(fj))).clamp(-1.0, 1.0);
    (1.0 + d) / 2.0
}

/// Cohesive index of the fingers `members` (indices into `m`).
pub fn cohesion(m: &[Vec<f64>], members: &[usize]) -> f64 {
    let f = members.len();
    if f < 2 {
        return 1.0;
    }
    let pairs = (f * (f - 1) / 2) as f64;
    let mut p = 1.0;
    for a in 0..f {
        for b in a + 1..f {
            p *= m[members[a]][members[b]];
        }
    }
    p.powf(1.0 / pairs)
}

/// C_eff of the partition given as block labels (`labels[i]` = VF of finger i, 0..N).
pub fn c_eff(m: &[Vec<f64>], labels: &[usize]) -> f64 {
    let n_vf = labels.iter().copied().max().map_or(0, |x| x + 1);
    if n_vf == 0 {
        return 0.0;
    }
    let mut prod = 1.0;
    let mut members = Vec::with_capacity(labels.len());
    for k in 0..n_vf {
        members.clear();
        members.extend((0..labels.len()).filter(|&i| labels[i] == k));
        prod *= cohesion(m, &members);
    }
    let fact: f64 = (1..=n_vf).map(|x| x as f64).product();
    (prod / fact).powf(1.0 / n_vf as f64)
}

/// Calls `f` with every set partition of n items as restricted-growth labels
/// (`labels[0] = 0`, `labels[i] <= 1 + max(labels[..i])`), in lexicographic order.
pub fn for_each_partition(n: usize, mut f: impl FnMut(&[usize])) {
    if n == 0 {
        return;
    }
    let mut a = vec![0usize; n];
    let mut b = vec![1usize; n]; // b[i] = 1 + max(a[..i])
    loop {
        f(&a);
        // Find the rightmost position that can be incremented.
        let mut i = n - 1;
        loop {
            if i == 0 {
                return;
            }
            if a[i] < b[i] {
                break;
            }
            i -= 1;
        }
        a[i] += 1;
        for j in i + 1..n {
            a[j] = 0;
            b[j] = b[i].max(a[i] + 1);
        }
    }
}

struct Prepared {
    names: Vec<String>,
    ignored: Vec<String>,
    forces: Vec<V3>,
    contacts: Vec<Vec<(V3, V3)>>, // (position, unit normal)
}

/// One real finger while preparing: name, summed force, (position, unit normal) per contact.
type FingerRow = (String, V3, Vec<(V3, V3)>);

fn prepare(set: &ContactSet) -> Result<Prepared, VfError> {
    let mut seen = std::collections::BTreeSet::new();
    let mut rows: Vec<FingerRow> = Vec::new();
    let mut ignored = Vec::new();
    for fc in &set.fingers {
        if !seen.insert(fc.finger.clone()) {
            return Err(VfError::DuplicateFinger(fc.finger.clone()));
        }
        let mut force = [0.0; 3];
        let mut cs = Vec::new();
        for (i, c) in fc.contacts.iter().enumerate() {
            let nf = |what| VfError::NonFinite {
                finger: fc.finger.clone(),
                index: i,
                what,
            };
            let within = |v: f64, max: f64| v.is_finite() && v.abs() <= max;
            if !c.position.iter().all(|&v| within(v, 1e3)) {
                return Err(nf("position"));
            }
            if !c.normal.iter().all(|&v| within(v, 1e6)) {
                return Err(nf("normal"));
            }
            let mag = c.force.unwrap_or(1.0);
            if !within(mag, 1e6) {
                return Err(nf("force"));
            }
            if mag < 0.0 {
                return Err(VfError::NegativeForce {
                    finger: fc.finger.clone(),
                    index: i,
                    force: mag,
                });
            }
            let nn = norm(c.normal);
            if nn < 1e-12 {
                return Err(VfError::ZeroNormal {
                    finger: fc.finger.clone(),
                    index: i,
                });
            }
            let n = scale(c.normal, 1.0 / nn);
            force = add(force, scale(n, mag));
            cs.push((c.position, n));
        }
        if cs.is_empty() || norm(force) < 1e-12 {
            ignored.push(fc.finger.clone());
        } else {
            rows.push((fc.finger.clone(), force, cs));
        }
    }
    rows.sort_by(|a, b| a.0.cmp(&b.0));
    ignored.sort();
    if rows.len() > 6 {
        return Err(VfError::TooManyFingers(rows.len()));
    }
    Ok(Prepared {
        names: rows.iter().map(|r| r.0.clone()).collect(),
        ignored,
        forces: rows.iter().map(|r| r.1).collect(),
        contacts: rows.into_iter().map(|r| r.2).collect(),
    })
}

/// Decomposes a grasp's contacts into its best virtual-finger partition.
pub fn decompose(set: &ContactSet) -> Result<VfDecomposition, VfError> {
    let p = prepare(set)?;
    let n = p.names.len();
    let m: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| {
                    if i != j {
                        coupling(p.forces[i], p.forces[j])
                    } else {
                        1.0
                    }
                })
                .collect()
        })
        .collect();
    // Search in log space (sums, no powf per partition): ln C_eff = (Σ_k ln C_k − ln N!)/N,
    // ln C_k = Σ_pairs ln m / C(F,2). ln 0 = −∞ orders correctly.
    let ln_m: Vec<Vec<f64>> = m
        .iter()
        .map(|r| r.iter().map(|v| v.ln()).collect())
        .collect();
    let ln_fact: Vec<f64> = (0..=n)
        .map(|k| (1..=k).map(|x| (x as f64).ln()).sum())
        .collect();
    let mut best: Option<(f64, usize, Vec<usize>)> = None;
    let mut count = 0;
    for_each_partition(n, |labels| {
        count += 1;
        let k = labels.iter().copied().max().unwrap_or(0) + 1;
        let mut sum_ln = [0.0f64; 6];
        let mut size = [0usize; 6];
        for i in 0..n {
            let li = labels[i];
            size[li] += 1;
            for j in i + 1..n {
                if labels[j] == li {
                    sum_ln[li] += ln_m[i][j];
                }
            }
        }
        let mut total = -ln_fact[k];
        for b in 0..k {
            if size[b] >= 2 {
                total += sum_ln[b] / (size[b] * (size[b] - 1) / 2) as f64;
            }
        }
        let c = total / k as f64;
        let better = match &best {
            None => true,
            Some((bc, bk, _)) => {
                let tol = if bc.is_finite() {
                    1e-12 * bc.abs().max(1.0)
                } else {
                    1e-12
                };
                c > bc + tol
                    || ((c - bc).abs() <= tol && k < *bk)
                    || (*bc == f64::NEG_INFINITY && c == f64::NEG_INFINITY && k < *bk)
            }
        };
        if better {
            best = Some((c, k, labels.to_vec()));
        }
    });
    let best = best.map(|(c, k, l)| (c.exp(), k, l));
    let (c_eff_best, k, labels) = best.unwrap_or((0.0, 0, vec![]));
    let c_eff_best = if k > 0 {
        c_eff(&m, &labels)
    } else {
        c_eff_best
    };
    let vfs = (0..k)
        .map(|vk| {
            let members: Vec<usize> = (0..n).filter(|&i| labels[i] == vk).collect();
            let all: Vec<&(V3, V3)> = members.iter().flat_map(|&i| p.contacts[i].iter()).collect();
            let cnt = all.len() as f64;
            let pos = scale(all.iter().fold([0.0; 3], |s, c| add(s, c.0)), 1.0 / cnt);
            let mut nrm = all.iter().fold([0.0; 3], |s, c| add(s, c.1));
            if norm(nrm) < 1e-12 {
                nrm = members.iter().fold([0.0; 3], |s, &i| add(s, p.forces[i]));
            }
            let l = norm(nrm);
            let nrm = if l > 1e-12 {
                scale(nrm, 1.0 / l)
            } else {
                [0.0; 3]
            };
            VirtualFinger {
                fingers: members.iter().map(|&i| p.names[i].clone()).collect(),
                contacts: all.len(),
                cohesion: cohesion(&m, &members),
                position: pos,
                normal: nrm,
            }
        })
        .collect();
    Ok(VfDecomposition {
        fingers: p.names,
        ignored: p.ignored,
        coupling: m,
        vfs,
        c_eff: c_eff_best,
        partitions_evaluated: count,
    })
}

/// One matched robot–human VF pair.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct VfPair {
    /// Robot VF index.
    pub robot: usize,
    /// Human VF index.
    pub human: usize,
    /// Distance between VF positions, mm.
    pub distance_mm: f64,
    /// Angle between VF orientations, degrees.
    pub angle_deg: f64,
}

/// Robot grasp vs human grasp, both in the object frame of the true pose.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct VfComparison {
    /// Robot VF count.
    pub robot_vfs: usize,
    /// Human VF count.
    pub human_vfs: usize,
    /// Matched pairs.
    pub pairs: Vec<VfPair>,
    /// Mean distance of matched pairs, mm (None without pairs). A lower bound when counts differ.
    pub position_error_mm: Option<f64>,
    /// Mean angle of matched pairs, degrees (None without pairs).
    pub orientation_error_deg: Option<f64>,
    /// Human VFs without a robot partner, by member fingers (e.g. a thumb that never touched).
    pub unmatched_human: Vec<Vec<String>>,
    /// Robot VFs without a human partner.
    pub unmatched_robot: Vec<Vec<String>>,
}

fn angle_deg(a: V3, b: V3) -> f64 {
    let (na, nb) = (norm(a), norm(b));
    if na < 1e-12 || nb < 1e-12 {
        return f64::NAN;
    }
    (dot(a, b) / (na * nb)).clamp(-1.0, 1.0).acos().to_degrees()
}

/// Optimal one-to-one assignment minimising the summed cost: every injective map of the
/// smaller side into the larger (≤ 720 for 6 VFs). Returns (row, col) pairs of `cost[rows][cols]`.
pub fn min_cost_assignment(cost: &[Vec<f64>]) -> Vec<(usize, usize)> {
    let rows = cost.len();
    let cols = cost.first().map_or(0, |r| r.len());
    if rows == 0 || cols == 0 {
        return vec![];
    }
    let transpose = rows > cols;
    let (r, c) = if transpose {
        (cols, rows)
    } else {
        (rows, cols)
    };
    let at = |i: usize, j: usize| if transpose { cost[j][i] } else { cost[i][j] };
    let mut best = (f64::INFINITY, Vec::new());
    let mut used = vec![false; c];
    let mut cur = Vec::with_capacity(r);
    // Branch and bound over the assignment; its state is passed explicitly (no closure
    // recursion), hence the long argument list.
    #[allow(clippy::too_many_arguments)]
    fn rec(
        i: usize,
        r: usize,
        c: usize,
        at: &dyn Fn(usize, usize) -> f64,
        used: &mut [bool],
        cur: &mut Vec<usize>,
        sum: f64,
        best: &mut (f64, Vec<usize>),
    ) {
        if sum >= best.0 {
            return;
        }
        if i == r {
            *best = (sum, cur.clone());
            return;
        }
        for j in 0..c {
            if !used[j] {
                used[j] = true;
                cur.push(j);
                rec(i + 1, r, c, at, used, cur, sum + at(i, j), best);
                cur.pop();
                used[j] = false;
            }
        }
    }
    rec(0, r, c, &at, &mut used, &mut cur, 0.0, &mut best);
    best.1
        .iter()
        .enumerate()
        .map(|(i, &j)| if transpose { (j, i) } else { (i, j) })
        .collect()
}

/// Compares a robot grasp's VFs with the human grasp's.
pub fn compare(robot: &VfDecomposition, human: &VfDecomposition) -> VfComparison {
    let cost: Vec<Vec<f64>> = robot
        .vfs
        .iter()
        .map(|r| {
            human
                .vfs
                .iter()
                .map(|h| dist(r.position, h.position))
                .collect()
        })
        .collect();
    let mut matched = min_cost_assignment(&cost);
    matched.sort();
    let pairs: Vec<VfPair> = matched
        .iter()
        .map(|&(r, h)| VfPair {
            robot: r,
            human: h,
            distance_mm: cost[r][h] * 1e3,
            angle_deg: angle_deg(robot.vfs[r].normal, human.vfs[h].normal),
        })
        .collect();
    let mean = |v: Vec<f64>| {
        if v.is_empty() {
            None
        } else {
            Some(v.iter().sum::<f64>() / v.len() as f64)
        }
    };
    let angles: Vec<f64> = pairs
        .iter()
        .map(|p| p.angle_deg)
        .filter(|a| a.is_finite())
        .collect();
    VfComparison {
        robot_vfs: robot.vfs.len(),
        human_vfs: human.vfs.len(),
        position_error_mm: mean(pairs.iter().map(|p| p.distance_mm).collect()),
        orientation_error_deg: mean(angles),
        unmatched_human: (0..human.vfs.len())
            .filter(|h| !matched.iter().any(|m| m.1 == *h))
            .map(|h| human.vfs[h].fingers.clone())
            .collect(),
        unmatched_robot: (0..robot.vfs.len())
            .filter(|r| !matched.iter().any(|m| m.0 == *r))
            .map(|r| robot.vfs[r].fingers.clone())
            .collect(),
        pairs,
    }
}

impl std::fmt::Display for VfDecomposition {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "{} contacting fingers [{}], {} partitions evaluated, best C_eff = {:.6}",
            self.fingers.len(),
            self.fingers.join(", "),
            self.partitions_evaluated,
            self.c_eff
        )?;
        if !self.ignored.is_empty() {
            writeln!(f, "  ignored (zero net force): {}", self.ignored.join(", "))?;
        }
        for (k, v) in self.vfs.iter().enumerate() {
            let p = v.position;
            let n = v.normal;
            writeln!(
                f,
                "  VF{} {{{}}}: C = {:.6}, {} contacts, position [{:.1}, {:.1}, {:.1}] mm, normal [{:.3}, {:.3}, {:.3}]",
                k + 1,
                v.fingers.join(", "),
                v.cohesion,
                v.contacts,
                p[0] * 1e3,
                p[1] * 1e3,
                p[2] * 1e3,
                n[0],
                n[1],
                n[2]
            )?;
        }
        Ok(())
    }
}

impl std::fmt::Display for VfComparison {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "robot {} VFs vs human {} VFs",
            self.robot_vfs, self.human_vfs
        )?;
        for p in &self.pairs {
            writeln!(
                f,
                "  robot VF{} <-> human VF{}: {:.1} mm, {:.1} deg",
                p.robot + 1,
                p.human + 1,
                p.distance_mm,
                p.angle_deg
            )?;
        }
        match (self.position_error_mm, self.orientation_error_deg) {
            (Some(pe), oe) => writeln!(
                f,
                "  position error {:.1} mm, orientation error {}{}",
                pe,
                oe.map(|o| format!("{o:.1} deg")).unwrap_or("n/a".into()),
                if self.robot_vfs != self.human_vfs {
                    " (lower bound: VF counts differ)"
                } else {
                    ""
                }
            )?,
            _ => writeln!(f, "  no matched VFs")?,
        }
        for u in &self.unmatched_human {
            writeln!(f, "  human VF {{{}}} has no robot partner", u.join(", "))?;
        }
        for u in &self.unmatched_robot {
            writeln!(f, "  robot VF {{{}}} has no human partner", u.join(", "))?;
        }
        Ok(())
    }
}
