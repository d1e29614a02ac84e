//! From a classification to a trial input: the recognised grasp and the camera-to-hand
//! orientation replace the scene's, turned into the object frame with the scene's camera, so
//! the robot trial that follows runs exactly as if a scene file had said so.

use super::dataset::Classification;
use crate::error::{Error, Result};
use crate::math::{Pose, Quat, Vec3};
use crate::model::Scene;

/// The world pose of the scene's camera, looking along its +z (the renders' convention).
pub fn world_t_camera(scene: &Scene) -> Result<Pose> {
    let cam = &scene.camera;
    let v = |a: [f64; 3]| Vec3::new(a[0] as f32, a[1] as f32, a[2] as f32);
    let (eye, target, up) = (v(cam.position), v(cam.look_at), v(cam.up));
    let fwd = target - eye;
    if !(fwd.length() > 1e-6 && fwd.cross(up).length() > 1e-6 * fwd.length()) {
        return Err(Error::invalid(
            &scene.path,
            "camera",
            "look_at must differ from position and the view direction must not be parallel to up",
        ));
    }
    let world_t_camera = Pose::look_at_rh(eye, target, up).inverse();
    // look_at_rh looks along −z; our renders look along +z: flip about x.
    Ok(Pose::from_parts(
        world_t_camera.translation,
        world_t_camera.rotation * Quat::from_rotation_x(std::f32::consts::PI),
    ))
}

/// The scene with the recognised grasp and palm orientation (the human palm position is kept:
/// the classifier gives no position).
pub fn recognised_scene(scene: &Scene, c: &Classification) -> Result<Scene> {
    let cam = world_t_camera(scene)?;
    let o = c.orientation;
    let camera_t_hand = Quat::from_xyzw(o[0], o[1], o[2], o[3]);
    let world_rot = cam.rotation * camera_t_hand;
    let mut sc = scene.clone();
    sc.grasp = crate::GraspType::try_from(c.grasp).map_err(Error::Usage)?;
    sc.object_t_palm = Pose::from_parts(
        sc.object_t_palm.translation,
        sc.world_t_object.rotation.inverse() * world_rot,
    );
    Ok(sc)
}
