//! What the robot feels (SPEC §3, "What the robot can feel"): its tactile pads (cells, normal
//! forces from Rapier's contact manifolds), its finger joints' motor torques, and the wrist
//! force/torque sensor. It knows the fixtures' geometry (table, stands) as the seed's robot knows
//! the table, so it attributes a touch located on that geometry to a fixture; it never learns
//! which collider it touched. A contact on a link without a pad is felt only as a joint-torque
//! or wrist-force rise. The sensor model of each hand is documented in `hands/README.md`.

use crate::math::{Pose, Vec3};
use crate::model::{HandModel, JointId, ObjectModel};
use crate::sim::contacts::Touching;
use crate::sim::SimWorld;
use rapier3d::geometry::SharedShape;
use serde::{Deserialize, Serialize};

/// A touch closer than this to the known fixture geometry is the fixture's, m (contact points
/// lie on the surfaces within the contact's penetration, ≤ 2–3 mm).
pub const FIXTURE_TOL_M: f32 = 3e-3;

/// Joint-torque readings are low-passed with this time constant, s (a motor-current filter:
/// the solver's step-to-step jitter is not a touch).
pub const TORQUE_FILTER_S: f32 = 0.01;

/// Which sensor reported a touch.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Sensor {
    /// A tactile pad cell (palm or fingertip).
    #[default]
    Pad,
    /// A finger joint's motor torque rose above the hand's threshold.
    JointTorque,
    /// The wrist force rose above the controller's guard.
    Wrist,
    /// The arm's external-wrench observer read more than `wrist_touch_n` (volar approaches).
    ExternalForce,
}

/// The fixtures as the robot knows them: shapes at their world poses.
#[derive(Clone, Debug, Default)]
pub struct KnownFixtures {
    shapes: Vec<(SharedShape, Pose)>,
}

impl KnownFixtures {
    /// From the scene's fixtures (what the robot is told, like the table height).
    pub fn new(fixtures: &[(ObjectModel, Pose)]) -> KnownFixtures {
        let mut shapes = Vec::new();
        for (f, pose) in fixtures {
            shapes.extend(f.shapes.iter().map(|s| s.placed(*pose)));
        }
        KnownFixtures { shapes }
    }

    /// Distance from a world point to the nearest fixture (0 inside one), m.
    pub fn distance_to(&self, p: Vec3) -> f32 {
        self.shapes
            .iter()
            .map(|(s, pose)| s.distance_to_point(pose, p, true))
            .fold(f32::INFINITY, f32::min)
    }

    /// Distance between a hand link (its URDF collision shapes at the pose the robot's joint
    /// encoders give) and the nearest fixture, m.
    pub fn distance_to_link(&self, hand: &HandModel, world_t_link: Pose, link: usize) -> f32 {
        let mut best = f32::INFINITY;
        for c in &hand.tree.links[link].collisions {
            let (sa, pa) = c.placed(world_t_link);
            for (sb, pb) in &self.shapes {
                best = best.min(crate::math::shape_distance(
                    &pa,
                    sa.as_ref(),
                    pb,
                    sb.as_ref(),
                ));
            }
        }
        best
    }
}

/// A touch as a sensor reports it.
#[derive(Clone, Debug, PartialEq)]
pub struct Felt {
    /// The sensor.
    pub sensor: Sensor,
    /// The sensed link: the pad's link; for a joint torque, the joint's child link.
    pub link: String,
    /// Its real finger.
    pub finger: String,
    /// Where the touch is, world, m: the pad contact point; for a joint torque, the middle of
    /// the loaded finger part (a joint sensor cannot tell where along it the force acts).
    pub point: Vec3,
    /// Reading: pad normal force (N) or joint torque rise (N·m).
    pub reading: f32,
    /// On the palm pad?
    pub palm: bool,
}

/// The robot's touch sensing during an approach, tared on the settled hand.
#[derive(Clone, Debug)]
pub struct Senses {
    fixtures: KnownFixtures,
    tare_torque: Vec<Option<f32>>,
    filtered: Vec<Option<f32>>,
}

impl Senses {
    /// Tares the joint-torque readings on the settled hand (gravity load of the preshape).
    pub fn tare(hand: &HandModel, w: &SimWorld, fixtures: KnownFixtures) -> Senses {
        let tare_torque: Vec<Option<f32>> = (0..hand.tree.joints.len())
            .map(|j| w.joint_motor_torque(JointId(j)))
            .collect();
        Senses {
            fixtures,
            filtered: tare_torque.clone(),
            tare_torque,
        }
    }

    /// The strongest touch this step that the hand's own sensors report and that is not on a
    /// known fixture: the palm pad first, then a fingertip pad, then a finger joint torque.
    /// `contacts` are the step's physical contacts (`contacts::Readout::touching`); only those
    /// on a pad cell are felt as touches.
    pub fn feel(&mut self, hand: &HandModel, w: &SimWorld, contacts: &[Touching]) -> Option<Felt> {
        let k = (w.pw.integration_parameters.dt / TORQUE_FILTER_S).min(1.0);
        for (j, f) in self.filtered.iter_mut().enumerate() {
            if let (Some(f), Some(now)) = (f.as_mut(), w.joint_motor_torque(JointId(j))) {
                *f += k * (now - *f);
            }
        }
        let palm_pad = hand.palm_pad;
        let on_palm = |c: &Touching| c.pad.is_some_and(|p| p.0 == palm_pad);
        let pad_touch = contacts
            .iter()
            .filter(|c| c.pad.is_some() && c.force_n >= hand.tactile_threshold_n)
            .filter(|c| self.fixtures.distance_to(crate::math::vec3(c.point)) > FIXTURE_TOL_M)
            .max_by(|x, y| {
                on_palm(x)
                    .cmp(&on_palm(y))
                    .then(x.force_n.total_cmp(&y.force_n))
            });
        if let Some(c) = pad_touch {
            return Some(Felt {
                sensor: Sensor::Pad,
                link: hand.tree.link_ref(c.link).name.clone(),
                finger: c.finger_name(hand).to_string(),
                point: crate::math::vec3(c.point),
                reading: c.force_n,
                palm: on_palm(c),
            });
        }
        self.joint_torque_touch(hand, w)
    }

    fn joint_torque_touch(&self, hand: &HandModel, w: &SimWorld) -> Option<Felt> {
        let mut best: Option<(f32, usize)> = None;
        for (j, (tare, now)) in self.tare_torque.iter().zip(&self.filtered).enumerate() {
            let (Some(tare), Some(now)) = (tare, now) else {
                continue;
            };
            let rise = (now - tare).abs();
            if rise >= hand.joint_torque_threshold_nm && best.is_none_or(|(r, _)| rise > r) {
                best = Some((rise, j));
            }
        }
        let (rise, j) = best?;
        let joint = hand.tree.joint_ref(JointId(j));
        let finger = hand.finger_of(joint.child)?;
        // The loaded part: the joint's child and the links after it on the finger.
        let links = &hand.fingers[finger.0].links;
        let from = links.iter().position(|l| *l == joint.child)?;
        let part = &links[from..];
        let poses: Vec<(usize, Pose)> = part.iter().map(|l| (l.0, w.link_pose(*l))).collect();
        // A finger pressed on the table or a stand is the fixture's.
        if poses
            .iter()
            .any(|(l, p)| self.fixtures.distance_to_link(hand, *p, *l) <= FIXTURE_TOL_M)
        {
            return None;
        }
        let point = poses.iter().map(|(_, p)| p.translation).sum::<Vec3>() / poses.len() as f32;
        Some(Felt {
            sensor: Sensor::JointTorque,
            link: hand.tree.link_ref(joint.child).name.clone(),
            finger: hand.fingers[finger.0].name.clone(),
            point,
            reading: rise,
            palm: false,
        })
    }
}

/// Where a force whose line of action passes through `on_line` along `into_hand` (the direction
/// it pushes the hand) first meets the hand's surface: the robot's own link shapes at the poses
/// its joint encoders give. A single contact pushes the hand inwards where the line enters it
/// (intrinsic contact sensing from a wrist wrench: Salisbury 1984, Bicchi et al. 1993), so on a
/// convex link this is the contact point itself, and it moves little when friction tilts the
/// line — unlike the line's point nearest the palm centre. `None` when the line misses the hand
/// (several contacts whose resultant runs outside it).
pub fn line_entry_on_hand(
    hand: &HandModel,
    w: &SimWorld,
    on_line: Vec3,
    into_hand: Vec3,
) -> Option<Vec3> {
    use rapier3d::parry::query::Ray;
    const REACH_M: f32 = 1.0;
    let d = into_hand.try_normalize()?;
    let ray = Ray::new(on_line - d * REACH_M, d);
    let mut best: Option<f32> = None;
    for (l, link) in hand.tree.links.iter().enumerate() {
        if link.collisions.is_empty() {
            continue;
        }
        let world_t_link = w.link_pose(crate::model::LinkId(l));
        for c in &link.collisions {
            let (shape, pose) = c.placed(world_t_link);
            if let Some(toi) = shape.cast_ray(&pose, &ray, 2.0 * REACH_M, true) {
                if best.is_none_or(|b| toi < b) {
                    best = Some(toi);
                }
            }
        }
    }
    best.map(|toi| ray.point_at(toi))
}
