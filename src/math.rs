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
