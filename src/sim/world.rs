//! Builds one Rapier world for one trial from immutable models (hand, object, fixtures) and
//! holds the handles that map Rapier bodies back to URDF links and joints.
//!
//! Hand: a multibody (reduced coordinates) whose dynamic root is welded by an impulse fixed
//! joint to a kinematic wrist body; the controller moves the wrist (a kinematic multibody root
//! ignores `set_next_kinematic_*`, rapier-notes §5.1). Links joined by fixed URDF joints are
//! merged into one body (their colliders keep their link identity in `user_data`). `<mimic>`
//! becomes an exact `MultibodyDofCoupling`; URDF effort limits become motor force limits.

use super::params::SimParams;
use crate::error::{Error, Result};
use crate::math::{rotation_arc, Pose, Vec3, TOUCH_TOLERANCE_M};
use crate::model::urdf::{Geometry, JointKind, KinematicTree, Shape};
use crate::model::{FingerId, HandModel, JointId, LinkId, ObjectModel};
use rapier3d::prelude::*;

/// Collision group of hand colliders.
pub const HAND_GROUP: Group = Group::GROUP_1;
/// Collision group of the grasped object.
pub const OBJECT_GROUP: Group = Group::GROUP_2;
/// Collision group of fixtures (table, stands).
pub const FIXTURE_GROUP: Group = Group::GROUP_3;

/// What a collider belongs to, decoded from its `user_data`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColliderTag {
    /// A hand link.
    Hand(LinkId),
    /// The grasped object.
    Object,
    /// Fixture number i.
    Fixture(usize),
}

impl ColliderTag {
    fn encode(self) -> u128 {
        match self {
            ColliderTag::Hand(l) => 1 | ((l.0 as u128) << 8),
            ColliderTag::Object => 2,
            ColliderTag::Fixture(i) => 3 | ((i as u128) << 8),
        }
    }
    /// Decodes a collider's user data.
    pub fn decode(u: u128) -> Option<ColliderTag> {
        let idx = (u >> 8) as usize;
        match u & 0xff {
            1 => Some(ColliderTag::Hand(LinkId(idx))),
            2 => Some(ColliderTag::Object),
            3 => Some(ColliderTag::Fixture(idx)),
            _ => None,
        }
    }
}

/// Handles of the hand in a world, index-aligned with the [`HandModel`]'s tree.
#[derive(Clone, Debug)]
pub struct HandRig {
    /// Kinematic wrist body the controller moves.
    pub wrist: RigidBodyHandle,
    /// Dynamic root body (multibody root).
    pub root: RigidBodyHandle,
    /// Body carrying each link (index = LinkId; fixed-joint children share their parent's).
    pub link_body: Vec<RigidBodyHandle>,
    /// Pose of each link frame in its body frame.
    pub body_t_link: Vec<Pose>,
    /// Multibody joint handle of each movable joint (index = JointId).
    pub joint: Vec<Option<MultibodyJointHandle>>,
    /// Pose of the hand base (root link) in the wrist body frame (identity: they coincide).
    pub wrist_t_base: Pose,
    /// The arm's compliant, force-limited coupling between the wrist and the hand root.
    pub arm: ImpulseJointHandle,
}

/// One trial's physics state: the world plus the handles into it.
pub struct SimWorld {
    /// The Rapier world.
    pub pw: PhysicsWorld,
    /// Hand handles.
    pub hand: HandRig,
    /// The grasped object's body.
    pub object: RigidBodyHandle,
    /// Simulated time, s.
    pub t: f32,
    /// Steps taken.
    pub steps: u64,
    /// Set when a step produced a non-finite state; later steps are skipped (Rapier would
    /// panic on NaN input), so a blow-up becomes data instead of a crash.
    pub blown_up: bool,
    /// Steps and wall time per trial phase (`graspmap bench`; not part of any result).
    pub clock: super::PhaseClock,
    /// Constant forces along slider axes (a stalled jaw motor at its force limit), applied
    /// before every step.
    pub slider_forces: Vec<SliderForce>,
    /// Gives cylinder pairs their true gap and drops far hand–hand speculative contacts
    /// before the solver.
    hooks: HandContactHook,
}

/// The contact hook of every hand collider's pairs. Two jobs:
///
/// 1. **Cylinder pairs get their exact gap.** parry 0.31's manifold of a cylinder against a
///    cylinder or a box (`contact_manifold_pfm_pfm`, the cylinder's side approximated by one
///    segment) reports points up to 16 mm deeper than the two shapes really are: measured
///    2026-12-17, a Karlsruhe ring and little finger, which flex in parallel planes 4 mm apart
///    and can never touch, pushed each other with 65 N, Barrett fingers with 29 N, and finger
///    links felt a lid or a can 1–13 mm away with up to 16 N. When such a pair is more than
///    [`TOUCH_TOLERANCE_M`] apart by GJK, no solver contact may claim less than that
///    distance ([`cylinder_pair_gap`]); the sensor read-out applies the same rule
///    (`contacts::touching_rule`).
/// 2. [`SimParams::self_contact_margin_m`]: solver contacts between two hand links farther
///    apart than the margin are removed, unless the links' relative velocity would close the
///    gap within a step or the point pushed in the last step. Such a speculative contact gets
///    no impulse, so the physics is the same up to the order in which the solver visits the
///    remaining constraints (its colouring changes, so results are not bit-identical to not
///    dropping them); the solver just does not carry (and factor) it.
struct HandContactHook {
    margin: f32,
    dt: f32,
}

impl PhysicsHooks for HandContactHook {
    fn modify_solver_contacts(&self, ctx: &mut ContactModificationContext) {
        let colliders = ctx.colliders;
        let (Some(c1), Some(c2)) = (colliders.get(ctx.collider1), colliders.get(ctx.collider2))
        else {
            return;
        };
        let hand =
            |c: &Collider| matches!(ColliderTag::decode(c.user_data), Some(ColliderTag::Hand(_)));
        let hand_hand = hand(c1) && hand(c2);
        let margin = self.margin;
        let (b1, b2) = (ctx.rigid_body1, ctx.rigid_body2);
        let bodies = ctx.bodies;
        let dt = self.dt;
        let Some(m) = ctx.rigid_mut() else {
            return;
        };
        let n = *m.normal;
        let points = &m.manifold.points;
        let vel = |b: Option<RigidBodyHandle>, p: Vec3| {
            b.and_then(|h| bodies.get(h))
                .map(|rb| rb.velocity_at_point(p))
                .unwrap_or_default()
        };
        let within_margin = |c: &SolverContact| {
            // Anchors are world points inside the hook.
            let closing = (vel(b2, c.anchor2) - vel(b1, c.anchor1)).dot(n) * dt;
            let id = (c.contact_id[0] & !rapier3d::geometry::NEW_CONTACT_BIT) as usize;
            let pushed = points.get(id).is_some_and(|p| p.data.impulse != 0.0);
            c.dist < margin || c.dist + closing < margin || pushed
        };
        if hand_hand {
            m.solver_contacts.retain(within_margin);
        }
        // The exact gap only for what the solver will still see (the margin drops most
        // hand–hand contacts first); a contact moved out of the margin by it goes too.
        if m.solver_contacts.is_empty() {
            return;
        }
        if let Some(gap) = cylinder_pair_gap(c1, c2) {
            for c in m.solver_contacts.iter_mut() {
                if c.dist < gap - TOUCH_TOLERANCE_M {
                    c.dist = gap;
                }
            }
            if hand_hand {
                m.solver_contacts.retain(within_margin);
            }
        }
    }
}

/// The exact distance between two colliders more than [`TOUCH_TOLERANCE_M`] apart (the false
/// depths are 1–16 mm) when
/// one of them is a cylinder and the other is not a ball (the pairs whose parry manifolds can
/// claim a false depth, see [`HandContactHook`]); `None` when they are nearer, or for any
/// other pair.
pub(crate) fn cylinder_pair_gap(c1: &Collider, c2: &Collider) -> Option<f32> {
    let (s1, s2) = (c1.shape(), c2.shape());
    let cyl = s1.as_cylinder().is_some() || s2.as_cylinder().is_some();
    if !cyl || s1.as_ball().is_some() || s2.as_ball().is_some() {
        return None;
    }
    let (Some(g1), Some(g2)) = (s1.as_support_map(), s2.as_support_map()) else {
        let d = crate::math::shape_distance(c1.position(), s1, c2.position(), s2);
        return (d > TOUCH_TOLERANCE_M).then_some(d);
    };
    crate::math::gjk_gap(&c1.position().inv_mul(c2.position()), g1, g2)
}

/// A force a slider's motor applies between its two bodies along the joint axis: what a
/// current-limited motor delivers at stall. Rapier's multibody motor constraint is not
/// warm-started and sees a light jaw's small effective mass, so at the default 4 solver
/// iterations a stalled velocity motor reaches a few percent of its force limit
/// (docs/rapier-notes.md §5.13); this force is applied instead once a slider stalls.
#[derive(Clone, Copy, Debug)]
pub struct SliderForce {
    /// The moving body (the jaw).
    pub child: RigidBodyHandle,
    /// The body it slides on.
    pub parent: RigidBodyHandle,
    /// Unit slide axis in the child body's frame.
    pub axis: Vec3,
    /// Signed force along `axis`, N.
    pub force: f32,
}

pub use crate::model::urdf::shape_of;

/// Volume of a primitive, m³ (used to spread a link's mass over its shapes).
pub fn volume(g: &Geometry) -> f32 {
    match *g {
        Geometry::Box { size } => size.x * size.y * size.z,
        Geometry::Cylinder { radius, length } => std::f32::consts::PI * radius * radius * length,
        Geometry::Sphere { radius } => 4.0 / 3.0 * std::f32::consts::PI * radius.powi(3),
        Geometry::Mesh { .. } => shape_of(g).0.mass_properties(1.0).mass(),
    }
}

fn collider_for(
    s: &Shape,
    body_t_link: Pose,
    tag: ColliderTag,
    groups: InteractionGroups,
    friction: f32,
) -> ColliderBuilder {
    let (shape, fix) = shape_of(&s.geometry);
    ColliderBuilder::new(shape)
        .position(body_t_link * s.origin * fix)
        .density(0.0)
        .friction(friction)
        .collision_groups(groups)
        .user_data(tag.encode())
        .active_events(ActiveEvents::COLLISION_EVENTS)
}

fn inertia_matrix(i: [f32; 6]) -> glam::Mat3 {
    let [xx, yy, zz, xy, xz, yz] = i;
    glam::Mat3::from_cols(
        Vec3::new(xx, xy, xz),
        Vec3::new(xy, yy, yz),
        Vec3::new(xz, yz, zz),
    )
}

/// Body-level mass properties from the URDF inertials of the links merged into a body.
fn body_mass_properties(tree: &KinematicTree, members: &[(LinkId, Pose)]) -> MassProperties {
    let mut total = MassProperties::default();
    for &(l, body_t_link) in members {
        if let Some(ine) = &tree.link_ref(l).inertial {
            let f = body_t_link * ine.origin;
            let r = glam::Mat3::from_quat(f.rotation);
            let ib = r * inertia_matrix(ine.inertia) * r.transpose();
            total += MassProperties::with_inertia_matrix(f.translation, ine.mass, ib);
        }
    }
    total
}

/// Collision groups of a hand link: the hand touches the object and fixtures, and links of
/// different real fingers touch each other (the thumb closing over the fingers, two fingertips
/// meeting), as on the real hands. Links of one finger never do (adjacent links share a joint
/// whose collision shapes overlap at the axis), nor do the palm and the fingers, which are
/// mounted on it.
fn hand_groups(hand: &HandModel, link: LinkId) -> InteractionGroups {
    let palm = hand.finger_of(hand.palm);
    let finger = hand.finger_of(link);
    let bit = |f: usize| Group::from_bits_truncate(1u32 << (FIRST_FINGER_BIT + f as u32).min(31));
    let mut memberships = HAND_GROUP;
    let mut filter = OBJECT_GROUP | FIXTURE_GROUP;
    if let Some(f) = finger.filter(|f| Some(*f) != palm) {
        memberships |= bit(f.0);
        for (o, _) in hand.fingers.iter().enumerate() {
            if o != f.0 && Some(FingerId(o)) != palm {
                filter |= bit(o);
            }
        }
    }
    InteractionGroups::new(memberships, filter, InteractionTestMode::And)
}

/// Bit of the first finger's collision group (bits 0–2 are hand, object, fixtures).
const FIRST_FINGER_BIT: u32 = 3;

/// What carries the hand.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mount {
    /// A robot arm: compliant and force/torque-limited (`SimParams::arm_*`).
    Arm,
    /// A rigid placement (the human reference grasps: a pose reconstructed from a photo, not
    /// a controller).
    Rigid,
}

impl SimWorld {
    /// Builds the world: fixtures at their poses, the object at `world_t_object` (its TRUE
    /// pose), and the hand on the arm with its base at `world_t_base` and joints at `q_open`
    /// (one value per joint of the hand tree; mimic joints must already follow their leaders).
    pub fn build(
        hand: &HandModel,
        world_t_base: Pose,
        q_open: &[f32],
        object: &ObjectModel,
        world_t_object: Pose,
        fixtures: &[(ObjectModel, Pose)],
        params: &SimParams,
    ) -> Result<SimWorld> {
        let (o, f) = ((object, world_t_object), fixtures);
        SimWorld::build_mounted(hand, world_t_base, q_open, o, f, params, Mount::Arm)
    }

    /// [`SimWorld::build`] with the hand carried by `mount`.
    pub fn build_mounted(
        hand: &HandModel,
        world_t_base: Pose,
        q_open: &[f32],
        (object, world_t_object): (&ObjectModel, Pose),
        fixtures: &[(ObjectModel, Pose)],
        params: &SimParams,
        mount: Mount,
    ) -> Result<SimWorld> {
        params.validate().map_err(Error::Usage)?;
        let mut pw = PhysicsWorld::new();
        pw.gravity = Vec3::new(0.0, 0.0, -params.gravity);
        let ip = &mut pw.integration_parameters;
        ip.dt = params.dt;
        ip.num_solver_iterations = params.solver_iterations;
        ip.num_internal_pgs_iterations = params.internal_pgs_iterations;
        ip.num_internal_stabilization_iterations = params.internal_stabilization_iterations;
        ip.friction_in_bias_pass = params.friction_in_bias_pass;
        ip.generic_motors_in_stabilization_pass = params.arm_in_stabilization_pass;
        ip.contact_softness.natural_frequency = params.contact_frequency_hz;
        ip.contact_softness.damping_ratio = params.contact_damping_ratio;
        ip.static_contact_softness.natural_frequency = params.static_contact_frequency_hz;
        ip.static_contact_softness.damping_ratio = params.contact_damping_ratio;
        ip.normalized_prediction_distance = params.prediction_distance_m / ip.length_unit;
        if params.coulomb_friction {
            ip.friction_model = rapier3d::dynamics::FrictionModel::Coulomb;
        }
        // Sensing needs fresh contact points every step (recycling freezes them for ~5 cm).
        ip.contact_recycling = false;

        let all = Group::ALL;
        for (i, (f, pose)) in fixtures.iter().enumerate() {
            let b = pw.insert_body(RigidBodyBuilder::fixed().pose(*pose));
            for s in &f.shapes {
                let c = collider_for(
                    s,
                    Pose::IDENTITY,
                    ColliderTag::Fixture(i),
                    InteractionGroups::new(
                        FIXTURE_GROUP,
                        HAND_GROUP | OBJECT_GROUP,
                        InteractionTestMode::And,
                    ),
                    f.props.friction,
                )
                .restitution(f.props.restitution);
                pw.insert_collider(c, Some(b));
            }
        }
        let object_body = pw.insert_body(
            RigidBodyBuilder::dynamic()
                .pose(world_t_object)
                .ccd_enabled(false)
                .can_sleep(false),
        );
        let vol: f32 = object.shapes.iter().map(|s| volume(&s.geometry)).sum();
        for s in &object.shapes {
            let c = collider_for(
                s,
                Pose::IDENTITY,
                ColliderTag::Object,
                InteractionGroups::new(OBJECT_GROUP, all, InteractionTestMode::And),
                object.props.friction,
            )
            .restitution(object.props.restitution)
            .mass(object.mass * volume(&s.geometry) / vol);
            pw.insert_collider(c, Some(object_body));
        }

        let hand_rig = build_hand(&mut pw, hand, world_t_base, q_open, params, mount)?;
        Ok(SimWorld {
            pw,
            hand: hand_rig,
            object: object_body,
            t: 0.0,
            steps: 0,
            blown_up: false,
            slider_forces: Vec::new(),
            clock: Default::default(),
            hooks: HandContactHook {
                margin: params.self_contact_margin_m,
                dt: params.dt,
            },
        })
    }

    /// Holds the object where it is (a fixed body from now on): the human reference's object
    /// stays where the grasp was photographed.
    pub fn fix_object(&mut self) {
        self.pw.bodies[self.object].set_body_type(RigidBodyType::Fixed, true);
    }

    /// One physics step (skipped once the state has blown up).
    pub fn step(&mut self) {
        if !self.blown_up {
            for f in &self.slider_forces {
                for b in [f.child, f.parent] {
                    self.pw.bodies[b].reset_forces(false);
                }
            }
            for f in &self.slider_forces {
                let child = &self.pw.bodies[f.child];
                let force = child.rotation() * f.axis * f.force;
                let at = child.center_of_mass();
                self.pw.bodies[f.child].add_force(force, true);
                self.pw.bodies[f.parent].add_force_at_point(-force, at, true);
            }
            self.pw.step_with_events(&self.hooks, &());
            self.blown_up = self.has_non_finite() || self.multibody_non_finite();
        }
        self.t += self.pw.integration_parameters.dt;
        self.steps += 1;
        self.clock.count_step();
    }

    /// The hand's multibody (all hand joints live in one).
    fn hand_multibody(&self) -> Option<&Multibody> {
        let h = self.hand.joint.iter().flatten().next()?;
        self.pw.multibody_joints.get(*h).map(|(mb, _)| mb)
    }

    fn multibody_non_finite(&self) -> bool {
        self.hand_multibody()
            .is_some_and(|mb| mb.generalized_velocity().iter().any(|v| !v.is_finite()))
    }

    /// Current joint value of a movable hand joint, rad or m.
    pub fn joint_position(&self, j: JointId) -> f32 {
        self.hand.joint[j.0]
            .and_then(|h| self.pw.multibody_joints.get(h))
            .and_then(|(mb, id)| {
                mb.link(id)
                    .map(|l| l.joint().coords()[axis_index(&l.joint().data)])
            })
            .unwrap_or(0.0)
    }

    /// Current joint velocity of a movable hand joint, rad/s or m/s.
    pub fn joint_velocity(&self, j: JointId) -> f32 {
        self.hand.joint[j.0]
            .and_then(|h| self.pw.multibody_joints.get(h))
            .and_then(|(mb, id)| mb.link(id).map(|l| mb.joint_velocity(l)[0]))
            .unwrap_or(0.0)
    }

    /// The torque (N·m; N for a prismatic joint) a hand joint's motor controller commands now:
    /// its PD law `k·(q* − q) + c·(q̇* − q̇)` clamped to its force limit, the figure a real
    /// controller reads as motor current. `None` for joints without a motor (mimic followers).
    /// Rapier does not write multibody motor impulses back (rapier-notes §5), so the law is
    /// evaluated on the joint state.
    pub fn joint_motor_torque(&self, j: JointId) -> Option<f32> {
        let h = self.hand.joint[j.0]?;
        let (mb, id) = self.pw.multibody_joints.get(h)?;
        let link = mb.link(id)?;
        let data = &link.joint().data;
        let ax = axis_index(data);
        if data.motor_axes.bits() & (1 << ax) == 0 {
            return None;
        }
        let m = &data.motors[ax];
        let q = link.joint().coords()[ax];
        let v = mb.joint_velocity(link)[0];
        let tau = m.stiffness * (m.target_pos - q) + m.damping * (m.target_vel - v);
        Some(tau.clamp(-m.max_force, m.max_force))
    }

    /// World pose of a hand link.
    pub fn link_pose(&self, l: LinkId) -> Pose {
        let b = &self.pw.bodies[self.hand.link_body[l.0]];
        *b.position() * self.hand.body_t_link[l.0]
    }

    /// World pose of the object.
    pub fn object_pose(&self) -> Pose {
        *self.pw.bodies[self.object].position()
    }

    /// Edits the multibody joint data of a hand joint (motor, limits).
    pub fn with_joint<R>(
        &mut self,
        j: JointId,
        f: impl FnOnce(&mut GenericJoint) -> R,
    ) -> Option<R> {
        let h = self.hand.joint[j.0]?;
        let (mb, id) = self.pw.multibody_joints.get_mut(h)?;
        let link = mb.link_mut(id)?;
        Some(f(&mut link.joint.data))
    }

    /// Removes the mimic coupling that drives `follower` (a clutch breaking away).
    pub fn release_coupling(&mut self, follower: JointId) -> bool {
        let Some(h) = self.hand.joint[follower.0] else {
            return false;
        };
        let Some((mb, id)) = self.pw.multibody_joints.get_mut(h) else {
            return false;
        };
        let before = mb.couplings().len();
        mb.retain_dof_couplings(|c| c.link2 != id);
        mb.couplings().len() != before
    }

    /// Moves the wrist kinematically towards `world_t_base` over the next step.
    pub fn drive_wrist(&mut self, world_t_base: Pose) {
        let target = world_t_base * self.hand.wrist_t_base.inverse();
        if let Some(b) = self.pw.bodies.get_mut(self.hand.wrist) {
            b.set_next_kinematic_position(target);
        }
    }

    /// The wrist force/torque sensor: the wrench the arm applies to the hand, world frame
    /// (force N, torque N·m about the wrist), read from the coupling's motor impulses.
    pub fn wrist_wrench(&self) -> (Vec3, Vec3) {
        let Some(j) = self.pw.impulse_joints.get(self.hand.arm) else {
            return (Vec3::ZERO, Vec3::ZERO);
        };
        // Joint motor impulses are written back per solver substep (rapier 0.36 substeps
        // num_solver_iterations times per step; measured: impulse·n/dt = the hand's weight),
        // and act on the hand with the opposite sign.
        let ip = &self.pw.integration_parameters;
        let per_s = -(ip.num_solver_iterations as f32) / ip.dt;
        let rot = self.pw.bodies[self.hand.wrist].position().rotation;
        let (f, t) = if j.data.locked_axes.is_empty() {
            let m = &j.data.motors;
            (
                Vec3::new(m[0].impulse, m[1].impulse, m[2].impulse),
                Vec3::new(m[3].impulse, m[4].impulse, m[5].impulse),
            )
        } else {
            let i = &j.impulses;
            (Vec3::new(i[0], i[1], i[2]), Vec3::new(i[3], i[4], i[5]))
        };
        (rot * f * per_s, rot * t * per_s)
    }

    /// Current world pose of the hand base as commanded through the wrist.
    pub fn wrist_pose(&self) -> Pose {
        *self.pw.bodies[self.hand.wrist].position() * self.hand.wrist_t_base
    }

    /// Deepest overlap of a hand collider with the object or a fixture, m, by geometric query
    /// at the bodies' current poses (a trial's start pose must be clear:
    /// `scene::START_PENETRATION_TOL_M`).
    ///
    /// The colliders are placed from their bodies, not read from `Collider::position`: Rapier
    /// moves an attached collider to its body only inside a step, so in a freshly built world
    /// the colliders still sit where the links were inserted (every joint at 0), not in the open
    /// preshape the bodies were put in — the start pose's depth would be measured on a hand the
    /// trial never has (a thumb opened into the can went unnoticed).
    pub fn hand_penetration(&self) -> f32 {
        let placed = |c: &Collider| match (c.parent(), c.position_wrt_parent()) {
            (Some(b), Some(rel)) => *self.pw.bodies[b].position() * *rel,
            _ => *c.position(),
        };
        let others: Vec<(&Collider, Pose3)> = self
            .colliders_tagged(|t| !matches!(t, ColliderTag::Hand(_)))
            .into_iter()
            .map(|o| (o, placed(o)))
            .collect();
        let mut deepest: f32 = 0.0;
        for h in self.colliders_tagged(|t| matches!(t, ColliderTag::Hand(_))) {
            let ph = placed(h);
            for (o, po) in &others {
                deepest = deepest.max(penetration_at(h, &ph, o, po, []));
            }
        }
        deepest
    }

    /// The smallest distance between any hand link and the grasped object, m (0 when they
    /// touch): how far a grasp that closed without touching missed by. A geometric readout for
    /// the report, never a sensor.
    pub fn hand_object_clearance(&self) -> f32 {
        let hand = self.colliders_tagged(|t| matches!(t, ColliderTag::Hand(_)));
        let object = self.colliders_tagged(|t| matches!(t, ColliderTag::Object));
        let mut best = f32::INFINITY;
        for h in &hand {
            for o in &object {
                best = best.min(crate::math::shape_distance(
                    h.position(),
                    h.shape(),
                    o.position(),
                    o.shape(),
                ));
            }
        }
        if best.is_finite() {
            best
        } else {
            0.0
        }
    }

    /// The colliders whose tag `want` accepts (untagged colliders never).
    fn colliders_tagged(&self, want: impl Fn(ColliderTag) -> bool) -> Vec<&Collider> {
        self.pw
            .colliders
            .iter()
            .filter(|(_, c)| ColliderTag::decode(c.user_data).is_some_and(&want))
            .map(|(_, c)| c)
            .collect()
    }

    /// True when any body has a non-finite pose (a physics blow-up).
    pub fn has_non_finite(&self) -> bool {
        self.pw
            .bodies
            .iter()
            .any(|(_, b)| !b.position().is_finite() || !b.linvel().is_finite())
    }
}

/// Geometric penetration depth of two colliders at their current poses, m (0 when apart).
pub fn collider_penetration(a: &Collider, b: &Collider) -> f32 {
    collider_penetration_along(a, b, [])
}

/// How far two support-mapped shapes overlap along `n` (support of `a` along `n` minus that of
/// `b` along `−n`; negative: apart along `n`); +∞ for a zero `n`.
fn overlap_along(
    sa: &dyn rapier3d::parry::shape::SupportMap,
    pa: &Pose3,
    sb: &dyn rapier3d::parry::shape::SupportMap,
    pb: &Pose3,
    n: Vec3,
) -> f32 {
    let n = n.normalize_or_zero();
    if n == Vec3::ZERO {
        return f32::INFINITY;
    }
    sa.support_point(pa, n).dot(n) - sb.support_point(pb, -n).dot(n)
}

/// An upper bound of [`collider_penetration_along`] with the same `normals`, without its contact
/// query or search: the smallest overlap along those normals (the search's first candidates,
/// which it only lowers), at least 0; +∞ when the shapes are not support maps or no normal
/// is given.
pub fn collider_penetration_bound(
    a: &Collider,
    b: &Collider,
    normals: impl IntoIterator<Item = Vec3>,
) -> f32 {
    let (Some(sa), Some(sb)) = (a.shape().as_support_map(), b.shape().as_support_map()) else {
        return f32::INFINITY;
    };
    let (pa, pb) = (a.position(), b.position());
    let mut bound = f32::INFINITY;
    for n in normals {
        let h = overlap_along(sa, pa, sb, pb, n);
        if h < bound {
            bound = h;
        }
    }
    bound.max(0.0)
}

/// Penetration depth of two colliders, m (> 0: overlapping), from their geometry at the current
/// poses; `normals` are further candidate directions (a contact manifold's normals).
///
/// parry's EPA can overstate a depth by tens of millimetres near a cylinder's rim (measured: a
/// Barrett fingertip pad 1–2 mm under the Precision Disc's edge reported 27 mm for single steps).
/// For convex shapes every direction n bounds the depth from above by the overlap of their
/// extents along n (the Minkowski difference's support, `h_A(n) + h_B(-n)`), and the bound is
/// the depth itself along the right n. So the depth is the smallest such overlap, searched on
/// the unit sphere from the best of EPA's normal, the given normals and both shapes' axes:
/// never more than EPA's own direction gives, and the true depth wherever that search reaches
/// the minimising direction. Shapes without a support map keep EPA's figure.
pub fn collider_penetration_along(
    a: &Collider,
    b: &Collider,
    normals: impl IntoIterator<Item = Vec3>,
) -> f32 {
    penetration_at(a, a.position(), b, b.position(), normals)
}

/// [`collider_penetration_along`] with the colliders at the given world poses.
fn penetration_at(
    a: &Collider,
    pa: &Pose3,
    b: &Collider,
    pb: &Pose3,
    normals: impl IntoIterator<Item = Vec3>,
) -> f32 {
    use rapier3d::parry::query;
    let Some(c) = query::contact(pa, a.shape(), pb, b.shape(), 0.0)
        .ok()
        .flatten()
    else {
        return 0.0;
    };
    if c.dist >= 0.0 {
        return 0.0;
    }
    let (Some(sa), Some(sb)) = (a.shape().as_support_map(), b.shape().as_support_map()) else {
        return -c.dist;
    };
    let overlap = |n: Vec3| overlap_along(sa, pa, sb, pb, n);
    let mut best = (overlap(c.normal1), c.normal1);
    let axes = [pa.rotation, pb.rotation]
        .into_iter()
        .flat_map(|r| [Vec3::X, Vec3::Y, Vec3::Z].map(|a| r * a));
    for n in normals.into_iter().chain(axes.flat_map(|n| [n, -n])) {
        let h = overlap(n);
        if h < best.0 {
            best = (h, n.normalize_or_zero());
        }
    }
    // Descend from the best candidate (a pattern search on the unit sphere): near a rim the
    // minimising direction lies between the candidates.
    let mut step = 0.2f32;
    while step > 1e-3 && best.0 > 0.0 {
        let (t1, t2) = best.1.any_orthonormal_pair();
        let better = [t1, -t1, t2, -t2]
            .into_iter()
            .map(|t| {
                let n = (best.1 + t * step).normalize();
                (overlap(n), n)
            })
            .filter(|c| c.0 < best.0)
            .min_by(|x, y| x.0.total_cmp(&y.0));
        match better {
            Some(c) => best = c,
            None => step *= 0.5,
        }
    }
    let depth = best.0;
    depth.max(0.0)
}

fn axis_index(j: &GenericJoint) -> usize {
    // Revolute joints are free about AngX (spatial index 3), prismatic along LinX (0).
    if j.locked_axes.contains(JointAxesMask::ANG_X) {
        0
    } else {
        3
    }
}

fn joint_axis(kind: JointKind) -> JointAxis {
    if kind == JointKind::Prismatic {
        JointAxis::LinX
    } else {
        JointAxis::AngX
    }
}

fn build_hand(
    pw: &mut PhysicsWorld,
    hand: &HandModel,
    world_t_base: Pose,
    q_open: &[f32],
    params: &SimParams,
    mount: Mount,
) -> Result<HandRig> {
    let tree = &hand.tree;
    let n = tree.links.len();
    // Which body each link rides on, and its pose in that body's frame.
    let mut body_link = vec![tree.root; n];
    let mut body_t_link = vec![Pose::IDENTITY; n];
    for j in &tree.joints {
        if j.kind == JointKind::Fixed {
            body_link[j.child.0] = body_link[j.parent.0];
            body_t_link[j.child.0] = body_t_link[j.parent.0] * j.origin;
        } else {
            body_link[j.child.0] = j.child;
        }
    }
    // Bodies are created at the q = 0 pose (multibody insertion rebuilds them from there).
    let zero = vec![0.0; tree.joints.len()];
    let world_t_link0 = tree.forward_kinematics(&zero, world_t_base);
    let wrist = pw.insert_body(RigidBodyBuilder::kinematic_position_based().pose(world_t_base));
    let mut handles: Vec<Option<RigidBodyHandle>> = vec![None; n];
    for l in 0..n {
        if body_link[l].0 != l {
            continue;
        }
        let members: Vec<(LinkId, Pose)> = (0..n)
            .filter(|&k| body_link[k].0 == l)
            .map(|k| (LinkId(k), body_t_link[k]))
            .collect();
        let mp = body_mass_properties(tree, &members);
        let b = pw.insert_body(
            RigidBodyBuilder::dynamic()
                .pose(world_t_link0[l])
                .additional_mass_properties(mp)
                .ccd_enabled(false)
                // Motors do not wake sleeping bodies: slow light fingers fell asleep mid-close.
                .can_sleep(false),
        );
        for &(k, btl) in &members {
            for s in &tree.link_ref(k).collisions {
                pw.insert_collider(
                    collider_for(
                        s,
                        btl,
                        ColliderTag::Hand(k),
                        hand_groups(hand, k),
                        params.hand_friction,
                    )
                    .active_hooks(ActiveHooks::MODIFY_SOLVER_CONTACTS),
                    Some(b),
                );
            }
        }
        handles[l] = Some(b);
    }
    let link_body: Vec<RigidBodyHandle> = (0..n)
        .map(|l| handles[body_link[l].0].expect("every body link has a body"))
        .collect();
    let root = link_body[tree.root.0];
    let arm = match mount {
        Mount::Arm => insert_arm(pw, wrist, root, tree, world_t_base, q_open, params),
        Mount::Rigid => pw.insert_impulse_joint(wrist, root, FixedJointBuilder::new().build()),
    };

    let mut joint_h = vec![None; tree.joints.len()];
    for (ji, j) in tree.joints.iter().enumerate() {
        if j.kind == JointKind::Fixed {
            continue;
        }
        let parent_body = link_body[j.parent.0];
        let child_body = link_body[j.child.0];
        let align = Pose::from_rotation(rotation_arc(Vec3::X, j.axis));
        let frame1 = body_t_link[j.parent.0] * j.origin * align;
        let mask = if j.kind == JointKind::Prismatic {
            JointAxesMask::LOCKED_PRISMATIC_AXES
        } else {
            JointAxesMask::LOCKED_REVOLUTE_AXES
        };
        let lim = j.limit.expect("movable joints have limits");
        let ax = joint_axis(j.kind);
        let mut gj = GenericJointBuilder::new(mask)
            .local_frame1(frame1)
            .local_frame2(align)
            .contacts_enabled(false)
            .build();
        gj.set_limits(ax, [lim.lower, lim.upper]);
        gj.set_motor_model(ax, MotorModel::ForceBased);
        let h = pw
            .multibody_joints
            .insert(parent_body, child_body, gj, true)
            .ok_or_else(|| {
                Error::Sim(format!(
                    "{}: joint '{}': rapier refused the multibody joint",
                    tree.path.display(),
                    j.name
                ))
            })?;
        joint_h[ji] = Some(h);
    }
    // Couplings, motors and the open configuration.
    for (ji, j) in tree.joints.iter().enumerate() {
        let Some(h) = joint_h[ji] else { continue };
        let ax = joint_axis(j.kind);
        let lim = j.limit.expect("movable joints have limits");
        if let Some(m) = j.mimic {
            let lh = joint_h[m.leader.0].expect("mimic leaders are movable");
            let (_, leader_id) = pw.multibody_joints.get(lh).expect("inserted");
            let (mb, id) = pw.multibody_joints.get_mut(h).expect("inserted");
            mb.add_dof_coupling(MultibodyDofCoupling {
                link1: leader_id,
                dof1: 0,
                axis1: if ax == JointAxis::LinX { 0 } else { 3 },
                link2: id,
                dof2: 0,
                axis2: if ax == JointAxis::LinX { 0 } else { 3 },
                coeff: m.multiplier,
                offset: m.offset,
            });
        } else {
            let g = hand.gains[ji];
            let (mb, id) = pw.multibody_joints.get_mut(h).expect("inserted");
            let link = mb.link_mut(id).expect("link exists");
            link.joint
                .data
                .set_motor(ax, q_open[ji], 0.0, g.hold_stiffness, g.hold_damping);
            link.joint
                .data
                .set_motor_max_force(ax, lim.effort.max(1e-3));
        }
        let (mb, id) = pw.multibody_joints.get_mut(h).expect("inserted");
        let armature = hand.gains[ji].armature;
        if armature > 0.0 {
            let dof = mb.link(id).expect("link exists").assembly_id();
            mb.armature_mut()[dof] = armature;
        }
        let link = mb.link_mut(id).expect("link exists");
        link.joint.apply_displacement(&[q_open[ji]]);
    }
    if let Some(h) = joint_h.iter().flatten().next() {
        let (mb, _) = pw.multibody_joints.get_mut(*h).expect("inserted");
        // Rapier gives each angular DoF (revolute joints, the free root's rotations) a damping
        // of 0.1 and every other DoF none; the hand's own damping (hand.json `gains.damping`)
        // or else `joint_damping` replaces the former, and per-joint values follow below.
        let hand_damping = hand.damping.unwrap_or(params.joint_damping);
        for d in mb.damping_mut().iter_mut().filter(|d| **d != 0.0) {
            *d = hand_damping;
        }
        mb.forward_kinematics(&pw.bodies, true);
        mb.update_rigid_bodies(&mut pw.bodies, true);
    }
    for (h, g) in joint_h.iter().zip(&hand.gains) {
        let (Some(h), Some(d)) = (h, g.damping) else {
            continue;
        };
        let (mb, id) = pw.multibody_joints.get_mut(*h).expect("inserted");
        let dof = mb.link(id).expect("link exists").assembly_id();
        mb.damping_mut()[dof] = d;
    }
    Ok(HandRig {
        wrist,
        root,
        link_body,
        body_t_link,
        joint: joint_h,
        wrist_t_base: Pose::IDENTITY,
        arm,
    })
}

/// The arm as seen from the hand: a 6-DoF coupling from the commanded wrist pose (kinematic
/// body) to the hand root, each axis a force-based spring-damper motor whose force (torque) is
/// clamped at the arm's limit. Like an impedance-controlled arm, it yields instead of pushing
/// through: the hand cannot be pressed against anything harder than the limit. Like such an arm
/// it compensates its known payload: the springs' rest points are offset by the hand's weight
/// and gravity torque (at the preshape, in the trial's constant wrist orientation), so the hand
/// does not sag.
fn insert_arm(
    pw: &mut PhysicsWorld,
    wrist: RigidBodyHandle,
    root: RigidBodyHandle,
    tree: &KinematicTree,
    world_t_base: Pose,
    q_open: &[f32],
    params: &SimParams,
) -> ImpulseJointHandle {
    let poses = tree.forward_kinematics(q_open, world_t_base);
    let (mut mass, mut moment) = (0.0f32, Vec3::ZERO);
    for (l, p) in tree.links.iter().zip(&poses) {
        if let Some(i) = &l.inertial {
            mass += i.mass;
            moment += (*p * i.origin).translation * i.mass;
        }
    }
    let com = if mass > 0.0 {
        moment / mass
    } else {
        world_t_base.translation
    };
    let weight = Vec3::new(0.0, 0.0, mass * params.gravity);
    // What the arm must apply to hold the hand still, in the wrist frame.
    let inv = world_t_base.rotation.inverse();
    let f_hold = inv * weight;
    let t_hold = inv * (com - world_t_base.translation).cross(weight);
    let zeta = params.arm_damping_ratio;
    let (k, kr) = (params.arm_stiffness_n_m, params.arm_rot_stiffness_nm_rad);
    // Rotational inertia about the wrist: the hand's mass at about 10 cm.
    let mut j = GenericJointBuilder::new(JointAxesMask::empty()).build();
    let mass = mass.max(0.1);
    let inertia = mass * 0.01;
    let (c, cr) = (
        2.0 * zeta * (k * mass).sqrt(),
        2.0 * zeta * (kr * inertia).sqrt(),
    );
    for (ax, stiff, damp, limit, rest) in [
        (
            JointAxis::LinX,
            k,
            c,
            params.arm_force_limit_n,
            f_hold.x / k,
        ),
        (
            JointAxis::LinY,
            k,
            c,
            params.arm_force_limit_n,
            f_hold.y / k,
        ),
        (
            JointAxis::LinZ,
            k,
            c,
            params.arm_force_limit_n,
            f_hold.z / k,
        ),
        (
            JointAxis::AngX,
            kr,
            cr,
            params.arm_torque_limit_nm,
            t_hold.x / kr,
        ),
        (
            JointAxis::AngY,
            kr,
            cr,
            params.arm_torque_limit_nm,
            t_hold.y / kr,
        ),
        (
            JointAxis::AngZ,
            kr,
            cr,
            params.arm_torque_limit_nm,
            t_hold.z / kr,
        ),
    ] {
        j.set_motor_model(ax, MotorModel::ForceBased);
        j.set_motor(ax, rest, 0.0, stiff, damp);
        j.set_motor_max_force(ax, limit);
    }
    pw.insert_impulse_joint(wrist, root, j)
}
