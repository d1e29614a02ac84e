//! Small pose helpers on rapier's glam types (f32). Frames follow REP-103: metres, radians,
//! z up. Names read `a_T_b` = pose of frame b in frame a.

pub use rapier3d::math::{Pose, Rotation as Quat, Vector as Vec3};

/// URDF `xyz`/`rpy` (fixed-axis roll about x, then pitch about y, then yaw about z) to a pose.
pub fn pose_from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Pose {
    let q = Quat::from_euler(
        glam::EulerRot::ZYX,
        rpy[2] as f32,
        rpy[1] as f32,
        rpy[0] as f32,
    );
    Pose::from_parts(Vec3::new(xyz[0] as f32, xyz[1] as f32, xyz[2] as f32), q)
}

/// Roll/pitch/yaw (URDF convention) of a rotation.
pub fn rpy_of(q: Quat) -> [f32; 3] {
    let (yaw, pitch, roll) = q.to_euler(glam::EulerRot::ZYX);
    [roll, pitch, yaw]
}

/// SplitMix64: the next raw 64-bit value of a seed (the one generator behind every
/// deterministic draw in graspmap: trial seeds, random conditions, renders, LSH planes).
pub fn splitmix64(seed: &mut u64) -> u64 {
    *seed = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *seed;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Uniform in [0, 1) from [`splitmix64`].
pub fn splitmix_unit(seed: &mut u64) -> f64 {
    (splitmix64(seed) >> 11) as f64 / (1u64 << 53) as f64
}

/// Vector as a plain array (for serde output).
pub fn arr(v: Vec3) -> [f32; 3] {
    [v.x, v.y, v.z]
}

/// Plain array to vector.
pub fn vec3(a: [f32; 3]) -> Vec3 {
    Vec3::new(a[0], a[1], a[2])
}

/// Rotation taking unit `from` onto unit `to` (shortest arc).
pub fn rotation_arc(from: Vec3, to: Vec3) -> Quat {
    Quat::from_rotation_arc(from.normalize(), to.normalize())
}

/// FNV-1a 64-bit: a stable hash for seeds and config fingerprints (std's hasher is not stable).
pub fn fnv1a(parts: &[&[u8]]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for p in parts {
        for &b in *p {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
        h ^= 0xff;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// A pose as plain data: position (m) and quaternion [x, y, z, w].
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct PoseRecord {
    /// Position, m.
    pub xyz: [f32; 3],
    /// Orientation quaternion [x, y, z, w].
    pub xyzw: [f32; 4],
}

impl From<PoseRecord> for Pose {
    fn from(p: PoseRecord) -> Self {
        let [x, y, z, w] = p.xyzw;
        Pose::from_parts(vec3(p.xyz), Quat::from_xyzw(x, y, z, w).normalize())
    }
}

impl From<Pose> for PoseRecord {
    fn from(p: Pose) -> Self {
        let q = p.rotation;
        PoseRecord {
            xyz: arr(p.translation),
            xyzw: [q.x, q.y, q.z, q.w],
        }
    }
}

/// Shapes GJK finds within this distance of each other touch, m: touching shapes come out up
/// to 14 µm apart (measured 2026-12-17).
pub const TOUCH_TOLERANCE_M: f32 = 1e-4;

/// The GJK distance of two support-mapped shapes (`pos12`: the second's pose in the first's
/// frame): `None` when they are within [`TOUCH_TOLERANCE_M`] or overlap, else the distance
/// GJK finds continuing from the simplex that proved them apart. Most pairs asked about
/// touch, and GJK stops for them as soon as it knows.
pub fn gjk_gap(
    pos12: &Pose,
    g1: &dyn rapier3d::parry::shape::SupportMap,
    g2: &dyn rapier3d::parry::shape::SupportMap,
) -> Option<f32> {
    use rapier3d::parry::query::gjk::{self, CsoPoint, GJKResult, VoronoiSimplex};
    let dir = (-pos12.translation).try_normalize().unwrap_or(Vec3::X);
    let mut simplex = VoronoiSimplex::new();
    simplex.reset(CsoPoint::from_shapes(pos12, g1, g2, dir));
    if !matches!(
        gjk::closest_points(pos12, g1, g2, TOUCH_TOLERANCE_M, false, &mut simplex),
        GJKResult::NoIntersection(_)
    ) {
        return None;
    }
    match gjk::closest_points(pos12, g1, g2, f32::MAX, true, &mut simplex) {
        GJKResult::ClosestPoints(p1, p2, _) => {
            let d = (p1 - p2).length();
            (d > TOUCH_TOLERANCE_M).then_some(d)
        }
        _ => None,
    }
}

/// Distance between two shapes at their world poses, m (0 when they overlap; infinity when
/// parry cannot measure the pair). Not parry's `query::distance` alone: its single exact GJK
/// run from a fresh start can stop at points far from the closest ones — a 25 mm handle
/// standing on the 1 m table, 0.05 mm into it, came out 164 mm away (parry 0.31.1, measured
/// 2026-12-17, docs/rapier-notes.md §5.16). Touch is decided first ([`gjk_gap`]): shapes within
/// [`TOUCH_TOLERANCE_M`] keep parry's distance only up to that tolerance; for shapes apart the
/// smaller of the two runs counts (GJK's points lie on the shapes, so a run can only
/// over-estimate).
pub fn shape_distance(
    pa: &Pose,
    sa: &dyn rapier3d::parry::shape::Shape,
    pb: &Pose,
    sb: &dyn rapier3d::parry::shape::Shape,
) -> f32 {
    let parry =
        || rapier3d::parry::query::distance(pa, sa, pb, sb).map_or(f32::INFINITY, |d| d.distance);
    match (sa.as_support_map(), sb.as_support_map()) {
        (Some(g1), Some(g2)) => match gjk_gap(&pa.inv_mul(pb), g1, g2) {
            None => parry().min(TOUCH_TOLERANCE_M),
            Some(d) => d.min(parry()),
        },
        _ => parry(),
    }
}
