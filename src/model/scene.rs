//! Scene files (`scenes/*.json`, schema version 1): the object and its true pose on the table,
//! fixtures, the human grasp and the human palm pose relative to the object (SPEC §2), and a
//! camera for the vision stage. Unknown fields are an error. Paths are relative to the scene.

use super::object::ObjectModel;
use crate::error::{read_json, Error, Result};
use crate::grasp::GraspType;
use crate::math::{pose_from_xyz_rpy, Pose, Quat, Vec3};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// A pose in a scene file: position plus either URDF roll/pitch/yaw or two axes of the rotated
/// frame (x and z; y = z × x, x re-orthogonalised against z). No rotation given: identity.
#[derive(Clone, Debug, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawPose {
    /// Position, m.
    pub xyz: [f64; 3],
    /// [roll, pitch, yaw], rad.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rpy: Option<[f64; 3]>,
    /// Frame x axis (with `z_axis`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x_axis: Option<[f64; 3]>,
    /// Frame z axis (with `x_axis`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub z_axis: Option<[f64; 3]>,
}

/// A placed URDF.
#[derive(Clone, Debug, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawPlaced {
    /// URDF path, relative to the scene file.
    pub urdf: String,
    /// Pose in the world frame.
    pub pose: RawPose,
}

/// Camera for the vision stage (pinhole).
#[derive(Clone, Debug, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Camera {
    /// Eye position, world, m.
    pub position: [f64; 3],
    /// Point looked at, world, m.
    pub look_at: [f64; 3],
    /// Up hint (default: +z).
    #[serde(default = "d_up")]
    pub up: [f64; 3],
    /// Vertical field of view, degrees (default: 40).
    #[serde(default = "d_fov")]
    pub fov_deg: f64,
    /// Image width, px (default: 128).
    #[serde(default = "d_px")]
    pub width: u32,
    /// Image height, px (default: 128).
    #[serde(default = "d_px")]
    pub height: u32,
}
fn d_up() -> [f64; 3] {
    [0.0, 0.0, 1.0]
}
fn d_fov() -> f64 {
    40.0
}
fn d_px() -> u32 {
    128
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScene {
    version: u32,
    name: String,
    #[serde(default)]
    description: String,
    grasp: u8,
    object: RawPlaced,
    #[serde(default)]
    fixtures: Vec<RawPlaced>,
    human_palm_in_object: RawPose,
    camera: Camera,
}

/// How deep an object may start inside a fixture (or a hand inside either), m.
pub const START_PENETRATION_TOL_M: f32 = 5e-4;
/// An object must start within this of a fixture (it rests on one; the shipped scenes touch).
pub const REST_GAP_TOL_M: f32 = 5e-3;
/// The human palm must be within this of the object's origin (a grasp of that object).
pub const MAX_PALM_DISTANCE_M: f32 = 0.5;

/// A compiled scene. The true object pose lives here; the robot side never sees this type
/// (it receives a believed pose only).
#[derive(Clone, Debug)]
pub struct Scene {
    /// Scene file.
    pub path: PathBuf,
    /// Scene name.
    pub name: String,
    /// Free text.
    pub description: String,
    /// Human grasp type G_h.
    pub grasp: GraspType,
    /// The object.
    pub object: ObjectModel,
    /// True object pose p_o in the world.
    pub world_t_object: Pose,
    /// Static bodies (table, stands) with their world poses.
    pub fixtures: Vec<(ObjectModel, Pose)>,
    /// Human palm frame in the object frame (p_h→o, o_h→o).
    pub object_t_palm: Pose,
    /// Camera for rendering.
    pub camera: Camera,
}

fn rotation_of(p: &RawPose, path: &Path, el: &str) -> Result<Quat> {
    Ok(match (p.rpy, p.x_axis, p.z_axis) {
        (None, None, None) => Quat::IDENTITY,
        (Some(rpy), None, None) => {
            if rpy.iter().any(|v| !v.is_finite()) {
                return Err(Error::invalid(path, el, "rpy has a non-finite value"));
            }
            pose_from_xyz_rpy([0.0; 3], rpy).rotation
        }
        (None, Some(x_axis), Some(z_axis)) => {
            let v = |a: [f64; 3]| Vec3::new(a[0] as f32, a[1] as f32, a[2] as f32);
            let z = v(z_axis);
            let x0 = v(x_axis);
            if !(z.is_finite() && x0.is_finite()) || z.length() < 1e-6 {
                return Err(Error::invalid(
                    path,
                    el,
                    "x_axis/z_axis must be finite and non-zero",
                ));
            }
            let z = z.normalize();
            let x = x0 - z * x0.dot(z);
            if x.length() < 1e-6 {
                return Err(Error::invalid(path, el, "x_axis is parallel to z_axis"));
            }
            let x = x.normalize();
            let y = z.cross(x);
            Quat::from_mat3(&glam::Mat3::from_cols(x, y, z)).normalize()
        }
        _ => {
            return Err(Error::invalid(
                path,
                el,
                "give either rpy, or both x_axis and z_axis",
            ))
        }
    })
}

fn pose_of(p: &RawPose, path: &Path, el: &str) -> Result<Pose> {
    if p.xyz.iter().any(|v| !v.is_finite()) {
        return Err(Error::invalid(
            path,
            el,
            format!("xyz {:?} has a non-finite value", p.xyz),
        ));
    }
    let r = rotation_of(p, path, el)?;
    Ok(Pose::from_parts(
        Vec3::new(p.xyz[0] as f32, p.xyz[1] as f32, p.xyz[2] as f32),
        r,
    ))
}

impl Scene {
    /// Loads and compiles a scene file and the URDFs it names.
    pub fn load(path: &Path) -> Result<Scene> {
        // serde_json cannot parse NaN, so non-finite values only arrive as huge literals; the
        // finiteness checks below still catch 1e999 → inf.
        let raw: RawScene = read_json(path)?;
        if raw.version != 1 {
            return Err(Error::invalid(
                path,
                "version",
                format!(
                    "unsupported version {} (this graspmap reads version 1)",
                    raw.version
                ),
            ));
        }
        let grasp = GraspType::try_from(raw.grasp).map_err(|e| Error::invalid(path, "grasp", e))?;
        let dir = path.parent().unwrap_or(Path::new("."));
        // A missing or broken model is named by the scene element that refers to it.
        let in_scene = |el: &str, e: Error| Error::invalid(path, el, e.to_string());
        let object = ObjectModel::load(&dir.join(&raw.object.urdf))
            .map_err(|e| in_scene("object.urdf", e))?;
        if object.mass <= 0.0 {
            return Err(Error::invalid(
                path,
                "object",
                format!(
                    "{} has no mass; a grasped object must be dynamic",
                    object.path.display()
                ),
            ));
        }
        let world_t_object = pose_of(&raw.object.pose, path, "object.pose")?;
        let mut fixtures = Vec::new();
        for (i, f) in raw.fixtures.iter().enumerate() {
            let m = ObjectModel::load(&dir.join(&f.urdf))
                .map_err(|e| in_scene(&format!("fixtures[{i}].urdf"), e))?;
            fixtures.push((m, pose_of(&f.pose, path, &format!("fixtures[{i}].pose"))?));
        }
        let object_t_palm = pose_of(&raw.human_palm_in_object, path, "human_palm_in_object")?;
        let c = &raw.camera;
        if c.position
            .iter()
            .chain(&c.look_at)
            .chain(&c.up)
            .any(|v| !v.is_finite())
            || !(c.fov_deg > 0.0 && c.fov_deg < 180.0)
            || c.width == 0
            || c.height == 0
        {
            return Err(Error::invalid(
                path,
                "camera",
                "needs finite position/look_at/up, 0 < fov_deg < 180 and a non-empty image size",
            ));
        }
        {
            // A view direction and an up vector not along it (else the image basis is NaN).
            let d: Vec<f64> = (0..3).map(|i| c.look_at[i] - c.position[i]).collect();
            let u = c.up;
            let norm = |x: &[f64]| x.iter().map(|v| v * v).sum::<f64>().sqrt();
            let cross = [
                d[1] * u[2] - d[2] * u[1],
                d[2] * u[0] - d[0] * u[2],
                d[0] * u[1] - d[1] * u[0],
            ];
            if norm(&d) < 1e-6 || norm(&u) < 1e-9 || norm(&cross) < 1e-6 * norm(&d) * norm(&u) {
                return Err(Error::invalid(
                    path,
                    "camera",
                    "look_at must differ from position, and up must not be zero or along the view direction",
                ));
            }
            if c.width > 4096 || c.height > 4096 {
                return Err(Error::invalid(
                    path,
                    "camera",
                    "width and height at most 4096 px",
                ));
            }
        }
        // A scene starts at rest: the object may touch its fixtures but not overlap them.
        for (i, (f, fpose)) in fixtures.iter().enumerate() {
            let deepest = object
                .shapes
                .iter()
                .flat_map(|a| {
                    f.shapes
                        .iter()
                        .map(move |b| super::urdf::penetration(a, world_t_object, b, *fpose))
                })
                .fold(0.0f32, f32::max);
            if deepest > START_PENETRATION_TOL_M {
                return Err(Error::invalid(
                    path,
                    format!("fixtures[{i}]"),
                    format!(
                        "the object starts {:.1} mm inside {} (at most {:.1} mm allowed): move it so the scene starts at rest",
                        deepest * 1e3,
                        f.path.display(),
                        START_PENETRATION_TOL_M * 1e3
                    ),
                ));
            }
        }
        // ... and it rests on something: an object far from every fixture (1 m under the table,
        // 100 m away) would fall before the hand arrives.
        if !fixtures.is_empty() {
            let gap = fixtures
                .iter()
                .flat_map(|(f, fpose)| {
                    object.shapes.iter().flat_map(move |a| {
                        f.shapes
                            .iter()
                            .map(move |b| super::urdf::distance(a, world_t_object, b, *fpose))
                    })
                })
                .fold(f32::INFINITY, f32::min);
            if gap > REST_GAP_TOL_M {
                return Err(Error::invalid(
                    path,
                    "object.pose",
                    format!(
                        "the object is {:.1} mm from the nearest fixture (at most {:.1} mm): it rests on nothing and would fall",
                        gap * 1e3,
                        REST_GAP_TOL_M * 1e3
                    ),
                ));
            }
        }
        let reach = object_t_palm.translation.length();
        if reach > MAX_PALM_DISTANCE_M {
            return Err(Error::invalid(
                path,
                "human_palm_in_object",
                format!(
                    "the human palm is {:.0} mm from the object's origin (at most {:.0} mm): no grasp of it",
                    reach * 1e3,
                    MAX_PALM_DISTANCE_M * 1e3
                ),
            ));
        }
        Ok(Scene {
            path: path.to_path_buf(),
            name: raw.name,
            description: raw.description,
            grasp,
            object,
            world_t_object,
            fixtures,
            object_t_palm,
            camera: raw.camera,
        })
    }

    /// Human palm normal in the world frame (unit).
    pub fn human_palm_normal_world(&self) -> Vec3 {
        (self.world_t_object * self.object_t_palm).rotation * Vec3::Z
    }
}
