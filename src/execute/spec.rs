//! What a trial is asked to do: the plain-data input of the execute stage.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The object-pose error injected into the robot's belief (SPEC §5):
/// p̂_o = p_o + ρ·[cos β, sin β, 0], optionally a yaw error about z.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectError {
    /// ρ, m.
    pub rho_m: f64,
    /// β, rad.
    pub beta_rad: f64,
    /// Yaw error about world z, rad (default 0).
    #[serde(default)]
    pub yaw_rad: f64,
}

impl ObjectError {
    /// No error (perfect data).
    pub const NONE: ObjectError = ObjectError {
        rho_m: 0.0,
        beta_rad: 0.0,
        yaw_rad: 0.0,
    };

    /// Parses `5cm@60deg`, `0.05m@1.047rad`, `50mm@60deg`, `0`; units are required (m, cm, mm;
    /// deg, rad): `5cm@60` is an error, not 60 rad. ρ in [0, 1] m.
    pub fn parse(s: &str) -> Result<ObjectError, String> {
        let s = s.trim();
        if s == "0" || s.eq_ignore_ascii_case("none") {
            return Ok(ObjectError::NONE);
        }
        let (r, b) = s
            .split_once('@')
            .ok_or_else(|| format!("object error '{s}': expected RHO@BETA, e.g. 5cm@60deg"))?;
        let num = |t: &str, units: &[(&str, f64)]| -> Result<f64, String> {
            let t = t.trim();
            for (u, k) in units {
                if let Some(v) = t.strip_suffix(u) {
                    return v
                        .trim()
                        .parse::<f64>()
                        .map(|x| x * k)
                        .map_err(|_| format!("object error '{s}': bad number '{v}'"));
                }
            }
            let names: Vec<&str> = units.iter().map(|(u, _)| *u).collect();
            Err(format!(
                "object error '{s}': '{t}' needs a unit ({}), e.g. 5cm@60deg",
                names.join(", ")
            ))
        };
        let rho = num(r, &[("mm", 1e-3), ("cm", 1e-2), ("m", 1.0)])?;
        let beta = num(b, &[("deg", std::f64::consts::PI / 180.0), ("rad", 1.0)])?;
        if !(rho.is_finite() && (0.0..=1.0).contains(&rho) && beta.is_finite()) {
            return Err(format!(
                "object error '{s}': rho must be in [0, 1] m and beta finite"
            ));
        }
        Ok(ObjectError {
            rho_m: rho,
            beta_rad: beta,
            yaw_rad: 0.0,
        })
    }

    /// A label for the condition: `none`, `rho50mm_beta60deg`, `yaw10deg` or both joined by `_`.
    pub fn label(&self) -> String {
        let mut parts = Vec::new();
        if self.rho_m != 0.0 {
            parts.push(format!(
                "rho{:.0}mm_beta{:.0}deg",
                self.rho_m * 1e3,
                self.beta_rad.to_degrees()
            ));
        }
        if self.yaw_rad != 0.0 {
            parts.push(format!("yaw{:.0}deg", self.yaw_rad.to_degrees()));
        }
        if parts.is_empty() {
            "none".into()
        } else {
            parts.join("_")
        }
    }

    /// The world-frame offset ρ[cos β, sin β, 0], m.
    pub fn offset(&self) -> [f64; 3] {
        [
            self.rho_m * self.beta_rad.cos(),
            self.rho_m * self.beta_rad.sin(),
            0.0,
        ]
    }
}

/// One trial: which hand executes which scene, with what belief error, seed and parameter
/// values. Built by a sweep's expansion (with a stable id and index) or by
/// [`TrialSpec::single`] for a one-off run; recorded in every result and log.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrialSpec {
    /// Position in the sweep's enumeration (the order of every output; 0 for a single trial).
    #[serde(default)]
    pub index: usize,
    /// Stable id `hand/scene/condition[/param=value...]/rN`.
    pub id: String,
    /// Hand name (folder under hands/).
    pub hand: String,
    /// Scene name (file stem under scenes/).
    pub scene: String,
    /// Condition label, e.g. `none`, `rho50mm_beta60deg`, `yaw10deg`, `random3`.
    #[serde(default = "none")]
    pub condition: String,
    /// Condition class for the summary: `none`, `rho50mm`, `yaw10deg`, `random`.
    #[serde(default = "none")]
    pub class: String,
    /// Error of the believed object pose.
    #[serde(default)]
    pub object_error: ObjectError,
    /// Repeat number.
    #[serde(default)]
    pub repeat: u32,
    /// Seed (the physics is deterministic; the seed is recorded and reserved for randomised
    /// perturbations, so specs stay stable when those arrive).
    #[serde(default)]
    pub seed: u64,
    /// Run the hold test after closing (default: true).
    #[serde(default = "yes")]
    pub hold_test: bool,
    /// The parameter values of this trial's `param_grid` point (name → value); the parameters
    /// it runs with are the defaults, then the sweep's fixed `params`, then these.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub params: BTreeMap<String, serde_json::Value>,
}

impl TrialSpec {
    /// A one-off trial (no sweep): id `hand/scene/condition/r0`, index 0, no grid values.
    pub fn single(
        hand: &str,
        scene: &str,
        object_error: ObjectError,
        seed: u64,
        hold_test: bool,
    ) -> TrialSpec {
        let condition = object_error.label();
        TrialSpec {
            index: 0,
            id: format!("{hand}/{scene}/{condition}/r0"),
            hand: hand.into(),
            scene: scene.into(),
            class: condition.clone(),
            condition,
            object_error,
            repeat: 0,
            seed,
            hold_test,
            params: BTreeMap::new(),
        }
    }

    /// The grid values as `name=value` labels joined by `/` ("" without a grid).
    pub fn params_label(&self) -> String {
        self.params
            .iter()
            .map(|(k, v)| format!("{k}={v}"))
            .collect::<Vec<_>>()
            .join("/")
    }
}

fn none() -> String {
    "none".into()
}

/// serde default `true`.
pub(crate) fn yes() -> bool {
    true
}
