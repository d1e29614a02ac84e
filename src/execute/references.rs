//! What a human reference grasp must touch (`hands/human/references.json`): the seed's
//! photo-tagged human contacts as checkable data — required link groups, forbidden links, a
//! least force, which real fingers are opposed (different VFs) or together (one VF), and which
//! links must rest on each other (the thumb over the wrapped fingers of a hammer grip).
//! Used by the tests and by `examples/tune_human`, which places the reference palms by it.

use super::trial::Trial;
use crate::error::{read_json, Error, Result};
use crate::GraspType;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// The requirements of one grasp.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Requirement {
    /// What the grasp is, in words.
    pub name: String,
    /// Groups of alternative links; each group needs a contact on at least one of its links.
    pub require: Vec<Vec<String>>,
    /// Links that must not touch.
    #[serde(default)]
    pub forbid: Vec<String>,
    /// Least summed normal force per required group, N.
    #[serde(default)]
    pub min_force_n: f32,
    /// Real-finger pairs that must be in different VFs.
    #[serde(default)]
    pub opposed: Vec<[String; 2]>,
    /// Real-finger pairs that must be in the same VF.
    #[serde(default)]
    pub together: Vec<[String; 2]>,
    /// Pairs of link groups that must touch each other — some link of the first on some link
    /// of the second (a hand–hand contact, `Trial::physics.self_contacts`: the pair's peak
    /// force over the trial), with at least `min_force_n`.
    #[serde(default)]
    pub hand_contacts: Vec<[Vec<String>; 2]>,
}

/// The whole file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct References {
    /// Must be 1.
    pub version: u32,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Keyed by grasp id.
    pub grasps: BTreeMap<String, Requirement>,
}

impl References {
    /// Reads `path` (errors name it).
    pub fn load(path: &Path) -> Result<References> {
        let r: References = read_json(path)?;
        if r.version != 1 {
            return Err(Error::Parse {
                path: path.to_path_buf(),
                reason: format!("version {} (expected 1)", r.version),
            });
        }
        Ok(r)
    }

    /// The requirements of grasp `g`, if the file has them.
    pub fn of(&self, g: GraspType) -> Option<&Requirement> {
        self.grasps.get(&g.id().to_string())
    }
}

/// What a trial left unmet of a [`Requirement`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Unmet {
    /// Required groups without a (strong enough) contact.
    pub groups: Vec<Vec<String>>,
    /// Everything else: forbidden links that touch, opposed/together pairs not so.
    pub violations: Vec<String>,
}

impl Unmet {
    /// Nothing unmet.
    pub fn is_empty(&self) -> bool {
        self.groups.is_empty() && self.violations.is_empty()
    }
}

impl Requirement {
    /// What `t` does not meet of the requirement (empty: all met).
    pub fn unmet(&self, t: &Trial) -> Unmet {
        let touching: Vec<_> = t.contacts.iter().filter(|c| c.force_n > 0.0).collect();
        let mut out = Unmet::default();
        for g in &self.require {
            let f: f32 = touching
                .iter()
                .filter(|c| g.contains(&c.link))
                .map(|c| c.force_n)
                .sum();
            if !(f > 0.0 && f >= self.min_force_n) {
                out.groups.push(g.clone());
            }
        }
        for c in touching.iter().filter(|c| self.forbid.contains(&c.link)) {
            out.violations.push(format!("{} must not touch", c.link));
        }
        for [a, b] in &self.hand_contacts {
            let f = t
                .physics
                .self_contacts
                .iter()
                .filter(|(pair, _)| {
                    pair.split_once('|').is_some_and(|(x, y)| {
                        let has = |g: &Vec<String>, l: &str| g.iter().any(|n| n == l);
                        (has(a, x) && has(b, y)) || (has(a, y) && has(b, x))
                    })
                })
                .map(|(_, f)| *f)
                .fold(0.0f32, f32::max);
            if !(f > 0.0 && f >= self.min_force_n) {
                out.violations
                    .push(format!("one of {a:?} must touch one of {b:?}"));
            }
        }
        let dec = crate::vf::decompose(&t.contact_set).ok();
        let vf_of = |f: &str| {
            dec.as_ref()?
                .vfs
                .iter()
                .position(|v| v.fingers.iter().any(|x| x == f))
        };
        for (pairs, apart, word) in [
            (&self.opposed, true, "opposed (different VFs)"),
            (&self.together, false, "together (one VF)"),
        ] {
            for [a, b] in pairs {
                let (va, vb) = (vf_of(a), vf_of(b));
                if !(va.is_some() && vb.is_some() && (va != vb) == apart) {
                    out.violations.push(format!("{a} and {b} must be {word}"));
                }
            }
        }
        out
    }
}
