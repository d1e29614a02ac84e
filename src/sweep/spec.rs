//! Sweep specs (JSON, version 1; `sweeps/README.md`) and their expansion into trial specs with
//! stable ids and seeds.

use crate::error::{Error, Result};
use crate::execute::spec::yes;
use crate::execute::{ObjectError, TrialSpec};
use crate::trial::Params;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;

/// The default sweep (the SPEC §5 experiment), embedded so `graspmap sweep` needs no file.
pub const DEFAULT_SWEEP: &str = include_str!("../../sweeps/default.json");

/// Random draws per hand × scene.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RandomDraws {
    /// Draws per hand × scene (default 0).
    #[serde(default)]
    pub count: usize,
    /// ρ uniform in [0, rho_max_m], m.
    #[serde(default)]
    pub rho_max_m: f64,
    /// Yaw uniform in ±yaw_max_deg.
    #[serde(default)]
    pub yaw_max_deg: f64,
}

/// Small random changes of the believed object pose for repeats 1, 2, … of every condition
/// (repeat 0 is never changed). The physics is deterministic, so without them repeats are
/// copies; with them, a trial that sits on a knife edge (docs/convergence.md) shows its odds:
/// held in k of n repeats.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RepeatJitter {
    /// Extra position error, uniform over a disc of this radius in the table plane, m.
    #[serde(default)]
    pub position_m: f64,
    /// Extra yaw error, uniform in ±this, deg.
    #[serde(default)]
    pub yaw_deg: f64,
}

impl RepeatJitter {
    /// No jitter (the default; not written to sweep.json).
    pub fn is_none(&self) -> bool {
        self.position_m == 0.0 && self.yaw_deg == 0.0
    }

    /// `err` with the jitter drawn for trial `id` of a sweep seeded `seed` added (position in
    /// the plane as a vector, yaw as an angle).
    pub fn apply(&self, err: ObjectError, seed: u64, id: &str) -> ObjectError {
        let mut sd = fnv1a(&[&seed.to_le_bytes(), id.as_bytes(), b"jitter"]);
        let r = unit(&mut sd).sqrt() * self.position_m;
        let a = unit(&mut sd) * 2.0 * std::f64::consts::PI;
        let dyaw = (unit(&mut sd) * 2.0 - 1.0) * self.yaw_deg.to_radians();
        let x = err.rho_m * err.beta_rad.cos() + r * a.cos();
        let y = err.rho_m * err.beta_rad.sin() + r * a.sin();
        let rho = x.hypot(y);
        ObjectError {
            rho_m: rho,
            beta_rad: if rho > 0.0 {
                y.atan2(x).rem_euclid(2.0 * std::f64::consts::PI)
            } else {
                0.0
            },
            yaw_rad: err.yaw_rad + dyaw,
        }
    }
}

/// Largest repeat jitter: a perturbation, not a pose error (those are conditions).
const MAX_JITTER_M: f64 = 0.01;
const MAX_JITTER_DEG: f64 = 5.0;

/// A sweep spec.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// Schema version (1).
    pub version: u32,
    /// Name; the default output folder is `results/<name>`.
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Robot hands.
    pub hands: Vec<String>,
    /// Scene stems.
    pub scenes: Vec<String>,
    /// Include the perfect-data condition.
    #[serde(default = "yes")]
    pub include_no_error: bool,
    /// ρ values, m.
    #[serde(default)]
    pub rho_m: Vec<f64>,
    /// Number of β directions.
    #[serde(default = "six")]
    pub directions: usize,
    /// Yaw-error conditions, deg.
    #[serde(default)]
    pub yaw_errors_deg: Vec<f64>,
    /// Random draws.
    #[serde(default)]
    pub random: RandomDraws,
    /// Repetitions.
    #[serde(default = "one")]
    pub repeats: u32,
    /// Believed-pose jitter of repeats 1, 2, … (none by default).
    #[serde(default, skip_serializing_if = "RepeatJitter::is_none")]
    pub repeat_jitter: RepeatJitter,
    /// Sweep seed.
    #[serde(default)]
    pub seed: u64,
    /// Hold test after closing.
    #[serde(default = "yes")]
    pub hold_test: bool,
    /// Fixed parameter overrides for every trial (name → value; names as in `Params`).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub params: BTreeMap<String, Value>,
    /// Parameters to sweep (name → values): their cross product with hands × scenes ×
    /// conditions defines the trials; ids and reports name the values.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub param_grid: BTreeMap<String, Vec<Value>>,
    /// Run every trial again at half the timestep and count in the tables' means only the
    /// results that survive it (same outcome, fingers in contact and VF counts; VF errors within
    /// 3 mm / 5°: SPEC §3). Each checked trial costs about three times as much.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub timestep_check: bool,
    /// Refuse a spec that expands to more trials than this (default [`DEFAULT_MAX_TRIALS`]):
    /// specs are counted before they are expanded, so a typo cannot exhaust memory.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_trials: Option<u64>,
}

/// The largest sweep a spec may expand to unless it sets `max_trials`.
pub const DEFAULT_MAX_TRIALS: u64 = 100_000;
/// Bounds of a sweep's pose errors: beyond a metre the robot is not imitating a grasp of this
/// object at all, and a label of more digits than a file name allows would follow.
const MAX_RHO_M: f64 = 1.0;
const MAX_DIRECTIONS: usize = 3600;

/// One object-pose condition of a spec and the entry that produced it (for error messages).
struct Condition {
    label: String,
    class: String,
    err: ObjectError,
    source: String,
}

fn six() -> usize {
    6
}
fn one() -> u32 {
    1
}

use crate::math::{fnv1a, splitmix_unit as unit};

impl SweepSpec {
    /// Parses and validates a spec; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<SweepSpec> {
        let s: SweepSpec = serde_json::from_str(text).map_err(|e| Error::parse(path, e))?;
        let bad = |el: &str, r: String| Err(Error::invalid(path, el, r));
        if s.version != 1 {
            return bad(
                "version",
                format!(
                    "unsupported version {} (this graspmap reads version 1)",
                    s.version
                ),
            );
        }
        if s.hands.is_empty() || s.scenes.is_empty() {
            return bad(
                "hands/scenes",
                "need at least one hand and one scene".into(),
            );
        }
        for (i, r) in s.rho_m.iter().enumerate() {
            if !(r.is_finite() && (0.0..=MAX_RHO_M).contains(r)) {
                return bad(
                    &format!("rho_m[{i}]"),
                    format!("must be in [0, {MAX_RHO_M}] m, got {r}"),
                );
            }
        }
        for (i, y) in s.yaw_errors_deg.iter().enumerate() {
            if !(y.is_finite() && (-180.0..=180.0).contains(y)) {
                return bad(
                    &format!("yaw_errors_deg[{i}]"),
                    format!("must be in [-180, 180] deg, got {y}"),
                );
            }
        }
        if !s.rho_m.is_empty() && s.directions == 0 {
            return bad("directions", "must be >= 1 when rho_m is given".into());
        }
        if s.directions > MAX_DIRECTIONS {
            return bad(
                "directions",
                format!("must be at most {MAX_DIRECTIONS}, got {}", s.directions),
            );
        }
        if !(s.random.rho_max_m.is_finite() && (0.0..=MAX_RHO_M).contains(&s.random.rho_max_m)) {
            return bad(
                "random.rho_max_m",
                format!("must be in [0, {MAX_RHO_M}] m, got {}", s.random.rho_max_m),
            );
        }
        if !(s.random.yaw_max_deg.is_finite() && (0.0..=180.0).contains(&s.random.yaw_max_deg)) {
            return bad(
                "random.yaw_max_deg",
                format!("must be in [0, 180] deg, got {}", s.random.yaw_max_deg),
            );
        }
        if s.repeats == 0 {
            return bad("repeats", "must be >= 1".into());
        }
        let j = &s.repeat_jitter;
        if !(j.position_m.is_finite() && (0.0..=MAX_JITTER_M).contains(&j.position_m)) {
            return bad(
                "repeat_jitter.position_m",
                format!("must be in [0, {MAX_JITTER_M}] m, got {}", j.position_m),
            );
        }
        if !(j.yaw_deg.is_finite() && (0.0..=MAX_JITTER_DEG).contains(&j.yaw_deg)) {
            return bad(
                "repeat_jitter.yaw_deg",
                format!("must be in [0, {MAX_JITTER_DEG}] deg, got {}", j.yaw_deg),
            );
        }
        if !j.is_none() && s.repeats < 2 {
            return bad(
                "repeat_jitter",
                "needs repeats >= 2 (repeat 0 is never jittered)".into(),
            );
        }
        // The name becomes a folder under results/: one plain path segment, never `.`/`..`.
        let plain = |c: char| c.is_ascii_alphanumeric() || "-_.".contains(c);
        if s.name.is_empty()
            || s.name.len() > 100
            || s.name.chars().all(|c| c == '.')
            || !s.name.chars().all(plain)
        {
            return bad(
                "name",
                format!(
                    "'{}' is not a folder name: use 1-100 of A-Z a-z 0-9 - _ . (not only dots)",
                    s.name
                ),
            );
        }
        s.check_params(path)?;
        s.check_ids(path)?;
        let n = s.count_trials();
        let max = s.max_trials.unwrap_or(DEFAULT_MAX_TRIALS);
        if n > max {
            return bad(
                "max_trials",
                format!(
                    "the spec expands to {n} trials, more than {max}; set \"max_trials\" if you mean it"
                ),
            );
        }
        if n == 0 {
            return bad(
                "conditions",
                "the spec yields no trials (no error excluded and no rho/yaw/random conditions)"
                    .into(),
            );
        }
        Ok(s)
    }

    /// Parameter names and values: known, of the right type, in range, alone and combined.
    fn check_params(&self, path: &Path) -> Result<()> {
        let base = Params::default();
        for (k, v) in &self.params {
            let mut p = base;
            p.set(k, v)
                .and_then(|_| p.validate())
                .map_err(|e| Error::invalid(path, format!("params.{k}"), e))?;
        }
        let fixed = base
            .with(&self.params)
            .map_err(|e| Error::invalid(path, "params", e))?;
        for (k, vs) in &self.param_grid {
            if vs.is_empty() {
                return Err(Error::invalid(
                    path,
                    format!("param_grid.{k}"),
                    "needs at least one value",
                ));
            }
            if self.params.contains_key(k) {
                return Err(Error::invalid(
                    path,
                    format!("param_grid.{k}"),
                    "also set in params: set it in one place",
                ));
            }
            for (i, v) in vs.iter().enumerate() {
                let mut p = fixed;
                p.set(k, v)
                    .and_then(|_| p.validate())
                    .map_err(|e| Error::invalid(path, format!("param_grid.{k}[{i}]"), e))?;
            }
            let mut labels: Vec<String> = vs.iter().map(|v| v.to_string()).collect();
            labels.sort();
            labels.dedup();
            if labels.len() != vs.len() {
                return Err(Error::invalid(
                    path,
                    format!("param_grid.{k}"),
                    "a value is listed twice",
                ));
            }
        }
        for point in self.grid_points() {
            fixed
                .with(&point)
                .map_err(|e| Error::invalid(path, "param_grid", e))?;
        }
        Ok(())
    }

    /// The cross product of `param_grid` (name order; the last name varies fastest); one empty
    /// point without a grid.
    pub fn grid_points(&self) -> Vec<BTreeMap<String, Value>> {
        let mut points = vec![BTreeMap::new()];
        for (k, vs) in &self.param_grid {
            points = points
                .into_iter()
                .flat_map(|p| {
                    vs.iter().map(move |v| {
                        let mut q = p.clone();
                        q.insert(k.clone(), v.clone());
                        q
                    })
                })
                .collect();
        }
        points
    }

    /// The parameters of a trial of this sweep: defaults, then `params`, then its grid values.
    pub fn params_for(&self, t: &TrialSpec) -> std::result::Result<Params, String> {
        Params::default().with(&self.params)?.with(&t.params)
    }

    /// Loads a spec file.
    pub fn load(path: &Path) -> Result<SweepSpec> {
        SweepSpec::parse(&crate::error::read_to_string(path)?, path)
    }

    /// The embedded default.
    pub fn default_spec() -> SweepSpec {
        SweepSpec::parse(DEFAULT_SWEEP, Path::new("sweeps/default.json"))
            .expect("the embedded default sweep is valid")
    }

    /// The spec's fixed object-pose conditions (no error, ρ × β, yaw), each with the entry that
    /// produced it.
    fn conditions(&self) -> Vec<Condition> {
        let mut conds = Vec::new();
        if self.include_no_error {
            conds.push(Condition {
                label: "none".into(),
                class: "none".into(),
                err: ObjectError::NONE,
                source: "include_no_error".into(),
            });
        }
        for (i, &rho) in self.rho_m.iter().enumerate() {
            for k in 0..self.directions {
                let beta = 2.0 * std::f64::consts::PI * k as f64 / self.directions as f64;
                conds.push(Condition {
                    label: format!("rho{:.0}mm_beta{:.0}deg", rho * 1e3, beta.to_degrees()),
                    class: format!("rho{:.0}mm", rho * 1e3),
                    err: ObjectError {
                        rho_m: rho,
                        beta_rad: beta,
                        yaw_rad: 0.0,
                    },
                    source: format!("rho_m[{i}] = {rho} at direction {k} of {}", self.directions),
                });
            }
        }
        for (i, &y) in self.yaw_errors_deg.iter().enumerate() {
            conds.push(Condition {
                label: format!("yaw{y:.0}deg"),
                class: format!("yaw{y:.0}deg"),
                err: ObjectError {
                    rho_m: 0.0,
                    beta_rad: 0.0,
                    yaw_rad: y.to_radians(),
                },
                source: format!("yaw_errors_deg[{i}] = {y}"),
            });
        }
        conds
    }

    /// How many trials the spec expands to, counted without expanding it (saturating).
    pub fn count_trials(&self) -> u64 {
        let per_hand_scene = (self.rho_m.len() as u64)
            .saturating_mul(self.directions as u64)
            .saturating_add(self.yaw_errors_deg.len() as u64)
            .saturating_add(self.include_no_error as u64)
            .saturating_add(self.random.count as u64);
        let points = self
            .param_grid
            .values()
            .fold(1u64, |n, v| n.saturating_mul(v.len() as u64));
        (self.hands.len() as u64)
            .saturating_mul(self.scenes.len() as u64)
            .saturating_mul(per_hand_scene)
            .saturating_mul(points)
            .saturating_mul(self.repeats as u64)
    }

    /// Trial ids are unique by construction: a hand, scene or condition listed twice (or two
    /// values that round to one label, ids name ρ in mm and angles in degrees) is an error that
    /// names both entries.
    fn check_ids(&self, path: &Path) -> Result<()> {
        let twice = |what: &str, list: &[String]| -> Result<()> {
            for (j, x) in list.iter().enumerate() {
                if let Some(i) = list[..j].iter().position(|y| y == x) {
                    return Err(Error::invalid(
                        path,
                        what,
                        format!("{what}[{i}] and {what}[{j}] are both '{x}': every trial id must be unique"),
                    ));
                }
            }
            Ok(())
        };
        twice("hands", &self.hands)?;
        twice("scenes", &self.scenes)?;
        let conds = self.conditions();
        for (j, c) in conds.iter().enumerate() {
            if let Some(i) = conds[..j].iter().position(|d| d.label == c.label) {
                return Err(Error::invalid(
                    path,
                    "conditions",
                    format!(
                        "{} and {} give the same condition '{}' (ids round ρ to mm and angles to degrees): every trial id must be unique",
                        conds[i].source, c.source, c.label
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Expands the spec into trials, in a fixed order: hand, scene, condition, grid point,
    /// repeat.
    pub fn trials(&self) -> Vec<TrialSpec> {
        let points = self.grid_points();
        let conds = self.conditions();
        let mut out = Vec::new();
        for h in &self.hands {
            for s in &self.scenes {
                let mut all: Vec<(String, String, ObjectError)> = conds
                    .iter()
                    .map(|c| (c.label.clone(), c.class.clone(), c.err))
                    .collect();
                for i in 0..self.random.count {
                    let mut sd = fnv1a(&[
                        &self.seed.to_le_bytes(),
                        h.as_bytes(),
                        s.as_bytes(),
                        b"random",
                        &(i as u64).to_le_bytes(),
                    ]);
                    let rho = unit(&mut sd) * self.random.rho_max_m;
                    let beta = unit(&mut sd) * 2.0 * std::f64::consts::PI;
                    let yaw = (unit(&mut sd) * 2.0 - 1.0) * self.random.yaw_max_deg.to_radians();
                    all.push((
                        format!("random{i}"),
                        "random".into(),
                        ObjectError {
                            rho_m: rho,
                            beta_rad: beta,
                            yaw_rad: yaw,
                        },
                    ));
                }
                for (label, class, err) in &all {
                    for point in &points {
                        let params: String =
                            point.iter().map(|(k, v)| format!("/{k}={v}")).collect();
                        for r in 0..self.repeats {
                            let id = format!("{h}/{s}/{label}{params}/r{r}");
                            let seed = fnv1a(&[&self.seed.to_le_bytes(), id.as_bytes()]);
                            let object_error = if r == 0 || self.repeat_jitter.is_none() {
                                *err
                            } else {
                                self.repeat_jitter.apply(*err, self.seed, &id)
                            };
                            out.push(TrialSpec {
                                index: out.len(),
                                id,
                                hand: h.clone(),
                                scene: s.clone(),
                                condition: label.clone(),
                                class: class.clone(),
                                object_error,
                                repeat: r,
                                seed,
                                hold_test: self.hold_test,
                                params: point.clone(),
                            });
                        }
                    }
                }
            }
        }
        out
    }
}

/// `--shard K/N`: 1-based K of N.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// This shard, 1..=n.
    pub k: usize,
    /// Number of shards.
    pub n: usize,
}

impl Shard {
    /// Parses `K/N`.
    pub fn parse(s: &str) -> std::result::Result<Shard, String> {
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| format!("shard '{s}': expected K/N, e.g. 2/8"))?;
        let (k, n): (usize, usize) = (
            k.trim()
                .parse()
                .map_err(|_| format!("shard '{s}': bad K"))?,
            n.trim()
                .parse()
                .map_err(|_| format!("shard '{s}': bad N"))?,
        );
        if n == 0 || k == 0 || k > n {
            return Err(format!("shard '{s}': need 1 <= K <= N"));
        }
        Ok(Shard { k, n })
    }
    /// Whether trial `index` belongs to this shard (round-robin, so shards stay balanced).
    pub fn owns(&self, index: usize) -> bool {
        index % self.n == self.k - 1
    }
}
