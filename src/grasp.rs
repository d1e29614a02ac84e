//! The six human grasp types of the KTH papers (Cutkosky numbering, KTH labels).
//!
//! Cutkosky's own 1989 table calls grasp 4 *Adducted* Thumb and numbers Power Sphere 11
//! (10 is Power Disk there); we keep the KTH labels and numbers, as SPEC §1 requires.

use serde::{Deserialize, Serialize};
use std::fmt;

/// A human grasp type, identified by its KTH/Cutkosky number.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(try_from = "u8", into = "u8")]
pub enum GraspType {
    /// 1: power wrap of a large cylinder (volar).
    LargeDiameter = 1,
    /// 2: power wrap of a thin handle (volar).
    SmallDiameter = 2,
    /// 4: "Abducted Thumb" (KTH label; Cutkosky: Adducted Thumb); executed non-volar.
    AbductedThumb = 4,
    /// 9: thumb–index pinch (non-volar).
    Pinch = 9,
    /// 10: "Power Sphere" (KTH label; Cutkosky 10 is Power Disk); executed non-volar.
    PowerSphere = 10,
    /// 12: precision disc, fingertips around a rim (non-volar).
    PrecisionDisc = 12,
}

impl GraspType {
    /// All six, in id order.
    pub const ALL: [GraspType; 6] = [
        GraspType::LargeDiameter,
        GraspType::SmallDiameter,
        GraspType::AbductedThumb,
        GraspType::Pinch,
        GraspType::PowerSphere,
        GraspType::PrecisionDisc,
    ];

    /// The KTH/Cutkosky number.
    pub fn id(self) -> u8 {
        self as u8
    }

    /// Human-readable KTH label, e.g. "Large Diameter".
    pub fn label(self) -> &'static str {
        match self {
            GraspType::LargeDiameter => "Large Diameter",
            GraspType::SmallDiameter => "Small Diameter",
            GraspType::AbductedThumb => "Abducted Thumb",
            GraspType::Pinch => "Pinch",
            GraspType::PowerSphere => "Power Sphere",
            GraspType::PrecisionDisc => "Precision Disc",
        }
    }

    /// Snake-case name used for scene files, e.g. `large_diameter`.
    pub fn slug(self) -> &'static str {
        match self {
            GraspType::LargeDiameter => "large_diameter",
            GraspType::SmallDiameter => "small_diameter",
            GraspType::AbductedThumb => "abducted_thumb",
            GraspType::Pinch => "pinch",
            GraspType::PowerSphere => "power_sphere",
            GraspType::PrecisionDisc => "precision_disc",
        }
    }

    /// Whether the human grasp involves the palm (SPEC §1, "volar" column, human side).
    pub fn human_volar(self) -> bool {
        !matches!(self, GraspType::Pinch | GraspType::PrecisionDisc)
    }

    /// Parses an id ("9") or a slug ("pinch").
    pub fn parse(s: &str) -> Option<GraspType> {
        if let Ok(n) = s.trim().parse::<u8>() {
            return GraspType::try_from(n).ok();
        }
        let s = s.trim().to_ascii_lowercase().replace(['-', ' '], "_");
        GraspType::ALL.into_iter().find(|g| g.slug() == s)
    }
}

impl TryFrom<u8> for GraspType {
    type Error = String;
    fn try_from(n: u8) -> Result<Self, String> {
        GraspType::ALL
            .into_iter()
            .find(|g| g.id() == n)
            .ok_or_else(|| format!("unknown grasp type {n} (known: 1, 2, 4, 9, 10, 12)"))
    }
}

impl From<GraspType> for u8 {
    fn from(g: GraspType) -> u8 {
        g.id()
    }
}

impl fmt::Display for GraspType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} {}", self.id(), self.label())
    }
}
