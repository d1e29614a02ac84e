//! Every parameter a researcher may vary for a trial, in one place: the physics
//! ([`SimParams`]) and the controller ([`ControllerParams`]), addressed by field name from a
//! sweep spec (`params`, `param_grid`) or `replay --param`.

use crate::execute::ControllerParams;
use crate::sim::SimParams;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::BTreeMap;

/// Physics and controller parameters of one trial (defaults documented on each field).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params {
    /// Simulation settings.
    pub sim: SimParams,
    /// Controller settings.
    pub controller: ControllerParams,
}

fn fields<T: Serialize>(v: &T) -> Vec<String> {
    serde_json::to_value(v)
        .ok()
        .and_then(|j| j.as_object().map(|o| o.keys().cloned().collect()))
        .unwrap_or_default()
}

/// Replaces field `key` of `v` with `value`; `None` when `v` has no such field.
fn set_field<T: Serialize + serde::de::DeserializeOwned>(
    v: &T,
    key: &str,
    value: &Value,
) -> Option<Result<T, String>> {
    let mut j = serde_json::to_value(v).ok()?;
    let obj = j.as_object_mut()?;
    let old = obj.get(key)?;
    if old.is_number() && !value.is_number() {
        return Some(Err(format!("{key}: expected a number, got {value}")));
    }
    obj.insert(key.to_string(), value.clone());
    Some(serde_json::from_value(j).map_err(|e| format!("{key} = {value}: {e}")))
}

/// A parameter value from command-line text: JSON (`0.5`, `4`, `true`), else the text as a
/// string (so the error names what was given).
pub fn value_of(text: &str) -> Value {
    serde_json::from_str(text.trim()).unwrap_or(Value::String(text.trim().to_string()))
}

impl Params {
    /// The same parameters at half the timestep (SPEC §3's check; the convergence study's dt/2).
    pub fn at_half_timestep(&self) -> Params {
        let mut h = *self;
        h.sim.dt /= 2.0;
        h
    }

    /// Every parameter name (simulation fields, then controller fields), sorted within each.
    pub fn names() -> Vec<String> {
        let mut v = fields(&SimParams::default());
        v.extend(fields(&ControllerParams::default()));
        v
    }

    /// Sets one parameter by name. Unknown names and values of the wrong type are errors that
    /// list what is known; ranges are checked by [`Params::validate`].
    pub fn set(&mut self, key: &str, value: &Value) -> Result<(), String> {
        if let Some(r) = set_field(&self.sim, key, value) {
            self.sim = r?;
        } else if let Some(r) = set_field(&self.controller, key, value) {
            self.controller = r?;
        } else {
            return Err(format!(
                "unknown parameter '{key}' (known: {})",
                Params::names().join(", ")
            ));
        }
        Ok(())
    }

    /// Sets one parameter from text (`0.5`, `4`, `true`), as on the command line.
    pub fn set_str(&mut self, key: &str, text: &str) -> Result<(), String> {
        self.set(key, &value_of(text))
    }

    /// These parameters with `overrides` applied in name order, then validated.
    pub fn with(&self, overrides: &BTreeMap<String, Value>) -> Result<Params, String> {
        let mut p = *self;
        for (k, v) in overrides {
            p.set(k, v)?;
        }
        p.validate()?;
        Ok(p)
    }

    /// These parameters with command-line `--param KEY=VALUE` pairs applied in order, then
    /// validated; a message names the flag.
    pub fn with_flags(&self, flags: &[(String, String)]) -> Result<Params, String> {
        let mut p = *self;
        for (k, v) in flags {
            p.set_str(k, v)
                .map_err(|e| format!("--param {k}={v}: {e}"))?;
        }
        p.validate().map_err(|e| format!("--param: {e}"))?;
        Ok(p)
    }

    /// Checks every range; the message names the bad field.
    pub fn validate(&self) -> Result<(), String> {
        self.sim.validate()?;
        self.controller.validate()
    }
}
