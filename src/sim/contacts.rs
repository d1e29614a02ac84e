//! Contact read-out from Rapier's narrow phase: hand contacts per link and real finger (with
//! the object and with fixtures), tactile pad cells, and checks (hand self-contacts). Only
//! solver manifold points that touch (distance ≤ 0) or carried an impulse in the last step
//! count: speculative points at the prediction distance are not touch (docs/rapier-notes.md
//! §5.4), and a point the solver did not see keeps a stale impulse (`step_impulse`). Points of one
//! link closer than [`MERGE_RADIUS_M`] are merged (Rapier can report the same point in two
//! manifolds, which would skew VF means), and the penetration depth comes from a geometric
//! contact query at the current poses (the manifold's `dist` is from before the solver moved
//! the bodies).

use super::world::{ColliderTag, SimWorld};
use crate::model::{FingerId, HandModel, LinkId};
use rapier3d::prelude::*;
use serde::{Deserialize, Serialize};

/// One hand–object contact point, world frame.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct HandContact {
    /// URDF link that touched.
    pub link: String,
    /// Real finger the link belongs to ("palm" counts).
    pub finger: String,
    /// Contact point on the hand surface, world, m.
    pub point: [f32; 3],
    /// Unit contact normal pointing from the hand into the object, world.
    pub normal: [f32; 3],
    /// Normal force, N (solver impulse / dt).
    pub force_n: f32,
    /// Penetration depth, m (> 0 means overlapping).
    pub depth_m: f32,
    /// Tactile pad and cell index, when the link is a pad.
    pub pad: Option<(String, usize)>,
    /// What was touched: `object` or `fixture<i>` (ground truth for the record; the robot's
    /// sensors never see it).
    #[serde(default = "object_body")]
    pub body: String,
}

fn object_body() -> String {
    "object".into()
}

/// Contact points of one link on one body closer than this are one contact, m.
pub const MERGE_RADIUS_M: f32 = 5e-4;

fn body_name(t: ColliderTag) -> String {
    let mut s = String::new();
    body_name_into(t, &mut s);
    s
}

/// Geometric penetration depth of a pair, its manifolds' normals as candidate directions.
fn penetration(w: &SimWorld, pair: &ContactPair) -> f32 {
    super::world::collider_penetration_along(
        &w.pw.colliders[pair.collider1],
        &w.pw.colliders[pair.collider2],
        pair.solver_manifolds().iter().map(|m| m.data.normal),
    )
}

/// Which of a pair's solver manifold points touch.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum TouchingRule {
    /// None: the pair has no touching point.
    None,
    /// Penetrating points, or points carrying an impulse.
    Any,
    /// Only points carrying an impulse: the pair's shapes are apart
    /// ([`super::world::cylinder_pair_gap`]), so a point's claimed penetration is false.
    Pushing,
}

impl TouchingRule {
    /// Whether a point at `dist` that got `impulse` in the last step ([`step_impulse`]) touches.
    fn touches(self, dist: f32, impulse: f32) -> bool {
        match self {
            TouchingRule::None => false,
            TouchingRule::Any => dist <= 0.0 || impulse > 0.0,
            TouchingRule::Pushing => impulse > 0.0,
        }
    }
}

/// The normal impulse the solver applied at point `i` of manifold `m` in the last step: the
/// point's stored impulse when it was one of the manifold's solver contacts, else zero. Rapier
/// writes impulses back only to solver contacts; a point left out of the solver (its manifold
/// reduction keeps at most four points per manifold, the contact hook drops some) keeps the
/// impulse of the last step it was solved in, which is not a push now (measured 2026-12-17:
/// such points up to 5 mm from the object with 10 N, docs/rapier-notes.md §5.15).
/// `mask` is the manifold's [`solved_mask`].
fn step_impulse(m: &ContactManifold, mask: u64, i: usize) -> f32 {
    let solved = if i < 64 {
        mask & 1 << i != 0
    } else {
        solved_ids(m).any(|id| id == i)
    };
    if solved {
        m.points[i].data.impulse
    } else {
        0.0
    }
}

/// Bit `i` set: point `i` (below 64) was one of the manifold's solver contacts this step.
fn solved_mask(m: &ContactManifold) -> u64 {
    solved_ids(m)
        .filter(|&i| i < 64)
        .fold(0, |mask, i| mask | 1 << i)
}

/// The indices of the manifold points the solver saw this step (at most four).
fn solved_ids(m: &ContactManifold) -> impl Iterator<Item = usize> + '_ {
    m.data
        .solver_contacts
        .iter()
        .map(|c| (c.contact_id[0] & !NEW_CONTACT_BIT) as usize)
}

/// Each point of a manifold with the impulse it got in the last step ([`step_impulse`]).
fn points_with_impulse(
    m: &ContactManifold,
) -> impl Iterator<Item = (&rapier3d::geometry::Contact, f32)> {
    let mask = solved_mask(m);
    m.points
        .iter()
        .enumerate()
        .map(move |(i, p)| (p, step_impulse(m, mask, i)))
}

/// Whether a solved point of the manifold pushed in the last step.
fn pushed(m: &ContactManifold) -> bool {
    solved_ids(m).any(|i| m.points.get(i).is_some_and(|p| p.data.impulse > 0.0))
}

/// How a pair's points touch (after [`has_touching_point`]). The shapes' exact distance is
/// computed only for a pair with a point that claims a penetration without pushing, the case
/// a false cylinder manifold produces.
fn touching_rule(w: &SimWorld, pair: &ContactPair) -> TouchingRule {
    let (mut pushing, mut still) = (false, false);
    for m in pair.solver_manifolds() {
        pushing |= pushed(m);
        let mask = solved_mask(m);
        still |= (m.points.iter().enumerate())
            .any(|(i, p)| p.dist <= 0.0 && step_impulse(m, mask, i) <= 0.0);
    }
    match (pushing, still) {
        (false, false) => TouchingRule::None,
        (_, true) if apart(w, pair) => {
            if pushing {
                TouchingRule::Pushing
            } else {
                TouchingRule::None
            }
        }
        _ => TouchingRule::Any,
    }
}

/// Whether a pair has a point that penetrates or pushes: the cheap test every pair passes
/// first (most pairs the narrow phase carries, neighbouring links inside the speculative
/// margin, have none), before its colliders are looked up.
fn has_touching_point(pair: &ContactPair) -> bool {
    pair.solver_manifolds()
        .iter()
        .any(|m| pushed(m) || m.points.iter().any(|p| p.dist <= 0.0))
}

fn apart(w: &SimWorld, pair: &ContactPair) -> bool {
    super::world::cylinder_pair_gap(
        &w.pw.colliders[pair.collider1],
        &w.pw.colliders[pair.collider2],
    )
    .is_some()
}

fn tag(w: &SimWorld, h: ColliderHandle) -> Option<ColliderTag> {
    w.pw.colliders
        .get(h)
        .and_then(|c| ColliderTag::decode(c.user_data))
}

/// A contact pair seen from the hand: its link, what it touches, which collider is the hand's
/// and that collider's pose.
struct HandSide {
    link: LinkId,
    other: ColliderTag,
    hand_is_1: bool,
    cpose: Pose3,
}

fn hand_side(
    w: &SimWorld,
    pair: &ContactPair,
    other_ok: impl Fn(ColliderTag) -> bool,
) -> Option<HandSide> {
    let (link, other, hand_is_1) = match (tag(w, pair.collider1), tag(w, pair.collider2)) {
        (Some(ColliderTag::Hand(l)), Some(o)) if other_ok(o) => (l, o, true),
        (Some(o), Some(ColliderTag::Hand(l))) if other_ok(o) => (l, o, false),
        _ => return None,
    };
    let hand_col = if hand_is_1 {
        pair.collider1
    } else {
        pair.collider2
    };
    Some(HandSide {
        link,
        other,
        hand_is_1,
        cpose: *w.pw.colliders[hand_col].position(),
    })
}

impl std::fmt::Display for HandContact {
    /// One line: finger, link, point (mm), normal, force and, on a pad, its cell.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{:<7} {:<12} p [{:>6.1} {:>6.1} {:>6.1}] mm  n [{:>5.2} {:>5.2} {:>5.2}]  {:>6.2} N{}",
            self.finger,
            self.link,
            self.point[0] * 1e3,
            self.point[1] * 1e3,
            self.point[2] * 1e3,
            self.normal[0],
            self.normal[1],
            self.normal[2],
            self.force_n,
            self.pad
                .as_ref()
                .map(|(p, i)| format!("  pad {p} cell {i}"))
                .unwrap_or_default()
        )
    }
}

/// The wrench everything outside the hand (object, fixtures) applied to it in the last step:
/// force (N) and torque about `about` (N·m), world frame — every solver contact's normal and
/// friction impulse on a hand link, over dt. Forces between the hand's own links are internal
/// and cancel, so they are left out. This is what an external-wrench observer on the arm reads
/// (a KUKA LWR estimates it from its joint torques and its dynamics model): the wrist F/T
/// sensor's reading with the hand's weight, its inertia and the arm coupling's own transients
/// taken out, exact here where a real observer is good to a few newtons. Impulses are the
/// step's (`total_impulse`: every substep's) in Rapier's tangent basis of the force direction
/// (`compute_tangent_contact_directions`: `orthonormal_vector` of −normal).
pub fn external_wrench(w: &SimWorld, about: Vec3) -> (Vec3, Vec3) {
    use rapier3d::utils::OrthonormalBasis;
    let dt = w.pw.integration_parameters.dt;
    let (mut f, mut t) = (Vec3::ZERO, Vec3::ZERO);
    for pair in w.pw.narrow_phase.contact_pairs() {
        let Some(HandSide {
            hand_is_1, cpose, ..
        }) = hand_side(w, pair, touched_by_hand)
        else {
            continue;
        };
        // The solver pushes body 1 along −normal and body 2 the other way.
        let sign = if hand_is_1 { 1.0 } else { -1.0 };
        for m in pair.solver_manifolds() {
            let dir1 = -m.data.normal;
            let t1 = dir1.orthonormal_vector();
            let t2 = dir1.cross(t1);
            for i in solved_ids(m) {
                let Some(p) = m.points.get(i) else { continue };
                let ti = p.data.tangent_impulse;
                let j = (dir1 * p.data.impulse + t1 * ti.x + t2 * ti.y) * (sign / dt);
                let local = if hand_is_1 { p.local_p1 } else { p.local_p2 };
                let at = cpose.transform_point(local);
                f += j;
                t += (at - about).cross(j);
            }
        }
    }
    (f, t)
}

/// All current hand–object contacts with their forces.
pub fn hand_object_contacts(hand: &HandModel, w: &SimWorld) -> Vec<HandContact> {
    named_contacts(hand, w, |t| t == ColliderTag::Object)
}

/// Manifold points of hand–object pairs at most `within_m` apart (touching or nearly), as
/// (link name, world point on the hand): the extent of each link's contact region, whether or
/// not the solver put force through that point this step. A line contact (a palm on a can)
/// carries its load at one end or the other depending on a sub-millimetre tilt; its extent
/// does not flip with it.
pub fn hand_object_points_within(
    hand: &HandModel,
    w: &SimWorld,
    within_m: f32,
) -> Vec<(String, [f32; 3])> {
    let mut out = Vec::new();
    for pair in w.pw.narrow_phase.contact_pairs() {
        let Some(HandSide {
            link,
            hand_is_1,
            cpose,
            ..
        }) = hand_side(w, pair, |t| t == ColliderTag::Object)
        else {
            continue;
        };
        for m in pair.manifolds() {
            for p in m.points.iter().filter(|p| p.dist <= within_m) {
                let local = if hand_is_1 { p.local_p1 } else { p.local_p2 };
                let wp = cpose.transform_point(local);
                out.push((hand.tree.link_ref(link).name.clone(), [wp.x, wp.y, wp.z]));
            }
        }
    }
    out
}

/// All current hand–fixture contacts (table, stands) with their forces.
pub fn hand_fixture_contacts(hand: &HandModel, w: &SimWorld) -> Vec<HandContact> {
    named_contacts(hand, w, |t| matches!(t, ColliderTag::Fixture(_)))
}

/// Everything the hand touches (object and fixtures): what its tactile sensors feel, without
/// knowing what the touched thing is.
pub fn hand_contacts_any(hand: &HandModel, w: &SimWorld) -> Vec<HandContact> {
    named_contacts(hand, w, touched_by_hand)
}

fn touched_by_hand(t: ColliderTag) -> bool {
    matches!(t, ColliderTag::Object | ColliderTag::Fixture(_))
}

/// One touching point of a hand link as the per-step read-out keeps it: ids instead of names
/// and no penetration depth, so reading the contacts every step allocates nothing once the
/// [`Readout`] buffers have grown. [`HandContact`] is the same point with names and depth.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Touching {
    /// Hand link that touched.
    pub link: LinkId,
    /// Its real finger, if the hand assigns it one.
    pub finger: Option<FingerId>,
    /// What was touched (object or a fixture; ground truth, never given to the controller).
    pub body: ColliderTag,
    /// Contact point on the hand surface, world, m.
    pub point: [f32; 3],
    /// Unit contact normal pointing from the hand into the touched body, world.
    pub normal: [f32; 3],
    /// Normal force, N (solver impulse / dt).
    pub force_n: f32,
    /// Pad (index into `HandModel::pads`) and cell, when the link is a pad.
    pub pad: Option<(usize, usize)>,
}

impl Touching {
    /// The name of its real finger, `unassigned` for a link outside every finger.
    pub fn finger_name<'h>(&self, hand: &'h HandModel) -> &'h str {
        self.finger
            .map_or("unassigned", |f| hand.fingers[f.0].name.as_str())
    }
}

/// Reused buffers of the contact read-out ([`Readout::touching`]).
#[derive(Clone, Debug, Default)]
pub struct Readout {
    raw: Vec<(Touching, f32)>,
    keys: Vec<(LinkId, ColliderTag)>,
    merged: Vec<Touching>,
    depth: Vec<f32>,
    weight: Vec<f32>,
}

impl Readout {
    /// Everything the hand touches now (object and fixtures), merged as [`hand_contacts_any`]
    /// merges it, in the same order, without names or depths.
    pub fn touching(&mut self, hand: &HandModel, w: &SimWorld) -> &[Touching] {
        self.read(hand, w, touched_by_hand, false);
        &self.merged
    }

    /// What the last [`Readout::touching`] read (empty before the first).
    pub fn last(&self) -> &[Touching] {
        &self.merged
    }

    /// Reads the touching points of hand pairs whose other collider passes `other_ok`, then
    /// merges per (link, touched body) in order of first appearance: points closer than
    /// [`MERGE_RADIUS_M`] become one, force summed, point and normal force-weighted (equal
    /// weights when no force), depth the largest. `with_depth`: compute each pair's
    /// geometric penetration (`depth`), else leave it NaN.
    fn read(
        &mut self,
        hand: &HandModel,
        w: &SimWorld,
        other_ok: impl Fn(ColliderTag) -> bool,
        with_depth: bool,
    ) {
        let dt = w.pw.integration_parameters.dt;
        self.raw.clear();
        for pair in w.pw.narrow_phase.contact_pairs() {
            if !has_touching_point(pair) {
                continue;
            }
            let Some(HandSide {
                link,
                other,
                hand_is_1,
                cpose,
            }) = hand_side(w, pair, &other_ok)
            else {
                continue;
            };
            let rule = touching_rule(w, pair);
            let pad = hand.pads.iter().position(|p| p.link == link);
            let finger = hand.finger_of(link);
            let mut depth: Option<f32> = None;
            for m in pair.solver_manifolds() {
                let n = if hand_is_1 {
                    m.data.normal
                } else {
                    -m.data.normal
                };
                for (p, impulse) in points_with_impulse(m) {
                    if !rule.touches(p.dist, impulse) {
                        continue;
                    }
                    let local = if hand_is_1 { p.local_p1 } else { p.local_p2 };
                    let wp = cpose.transform_point(local);
                    let pad_cell = pad.and_then(|pi| {
                        let lp = w.link_pose(hand.pads[pi].link).inverse_transform_point(wp);
                        hand.pads[pi].cell_at(lp).map(|c| (pi, c))
                    });
                    let d = if with_depth {
                        *depth.get_or_insert_with(|| penetration(w, pair))
                    } else {
                        f32::NAN
                    };
                    self.raw.push((
                        Touching {
                            link,
                            finger,
                            body: other,
                            point: [wp.x, wp.y, wp.z],
                            normal: [n.x, n.y, n.z],
                            force_n: impulse / dt,
                            pad: pad_cell,
                        },
                        d,
                    ));
                }
            }
        }
        self.keys.clear();
        for (c, _) in &self.raw {
            let k = (c.link, c.body);
            if !self.keys.contains(&k) {
                self.keys.push(k);
            }
        }
        self.merged.clear();
        self.depth.clear();
        self.weight.clear();
        for &(link, body) in &self.keys {
            let start = self.merged.len();
            for (p, pd) in self
                .raw
                .iter()
                .filter(|(c, _)| c.link == link && c.body == body)
            {
                let v = crate::math::vec3(p.point);
                let wp = p.force_n.max(1e-9);
                let hit = (start..self.merged.len()).find(|&i| {
                    (crate::math::vec3(self.merged[i].point) - v).length() < MERGE_RADIUS_M
                });
                match hit {
                    Some(i) => {
                        let (q, wsum) = (&mut self.merged[i], &mut self.weight[i]);
                        let t = wp / (*wsum + wp);
                        let qp = crate::math::vec3(q.point).lerp(v, t);
                        let qn = crate::math::vec3(q.normal)
                            .lerp(crate::math::vec3(p.normal), t)
                            .normalize_or_zero();
                        q.point = crate::math::arr(qp);
                        q.normal = crate::math::arr(qn);
                        q.force_n += p.force_n;
                        self.depth[i] = self.depth[i].max(*pd);
                        *wsum += wp;
                    }
                    None => {
                        self.merged.push(*p);
                        self.depth.push(*pd);
                        self.weight.push(wp);
                    }
                }
            }
        }
    }
}

/// The read-out with names and depths: the records' form of a contact.
fn named_contacts(
    hand: &HandModel,
    w: &SimWorld,
    other_ok: impl Fn(ColliderTag) -> bool,
) -> Vec<HandContact> {
    let mut r = Readout::default();
    r.read(hand, w, other_ok, true);
    r.merged
        .iter()
        .zip(&r.depth)
        .map(|(c, &d)| HandContact {
            link: hand.tree.link_ref(c.link).name.clone(),
            finger: c.finger_name(hand).to_string(),
            point: c.point,
            normal: c.normal,
            force_n: c.force_n,
            depth_m: d,
            pad: c.pad.map(|(pi, cell)| (hand.pads[pi].name.clone(), cell)),
            body: body_name(c.body),
        })
        .collect()
}

/// Raises per-body peaks of the geometric penetration depth of every hand pair touching the
/// object or a fixture, without computing a depth that cannot raise its peak. `visit(body,
/// bound, depth)` is called per pair: `depth()` computes the pair's exact depth, `bound` is an
/// upper bound of it (its overlap along the manifold normals, where the exact search starts and
/// which it only lowers; +∞ when there is none), so a peak at or above `bound` stays as it is
/// and peaks come out bit for bit as with every depth computed.
pub fn penetration_peaks(w: &SimWorld, mut visit: impl FnMut(ColliderTag, f32, &dyn Fn() -> f32)) {
    for pair in w.pw.narrow_phase.contact_pairs() {
        if !has_touching_point(pair) {
            continue;
        }
        let Some(HandSide { other, .. }) = hand_side(w, pair, touched_by_hand) else {
            continue;
        };
        if touching_rule(w, pair) == TouchingRule::None {
            continue;
        }
        let bound = super::world::collider_penetration_bound(
            &w.pw.colliders[pair.collider1],
            &w.pw.colliders[pair.collider2],
            pair.solver_manifolds().iter().map(|m| m.data.normal),
        );
        visit(other, bound, &|| penetration(w, pair));
    }
}

/// The name a record gives a touched body: `object` or `fixture<i>`, written into `buf`.
pub fn body_name_into(t: ColliderTag, buf: &mut String) {
    use std::fmt::Write;
    buf.clear();
    match t {
        ColliderTag::Fixture(i) => {
            let _ = write!(buf, "fixture{i}");
        }
        _ => buf.push_str("object"),
    }
}

/// Per-cell normal force of one pad, N, from the step's touching points.
pub fn pad_cells(hand: &HandModel, pad: usize, touching: &[Touching]) -> Vec<f32> {
    let mut cells = vec![0.0; hand.pads[pad].cells.len()];
    for c in touching {
        if let Some((pi, cell)) = c.pad {
            if pi == pad {
                cells[cell] += c.force_n;
            }
        }
    }
    cells
}

/// A touching pair of hand links of different real fingers (the thumb over the fingers, two
/// fingertips meeting).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SelfContact {
    /// The two links, lower id first.
    pub links: (LinkId, LinkId),
    /// Touching manifold points.
    pub points: usize,
    /// Largest point normal force, N.
    pub force_n: f32,
    /// Geometric penetration depth, m (> 0: overlapping).
    pub depth_m: f32,
}

/// Every touching pair of hand links now, ordered by link ids.
pub fn hand_self_pairs(w: &SimWorld) -> Vec<SelfContact> {
    let dt = w.pw.integration_parameters.dt;
    let mut out = Vec::new();
    for pair in w.pw.narrow_phase.contact_pairs() {
        if !has_touching_point(pair) {
            continue;
        }
        if let (Some(ColliderTag::Hand(a)), Some(ColliderTag::Hand(b))) =
            (tag(w, pair.collider1), tag(w, pair.collider2))
        {
            let rule = touching_rule(w, pair);
            let mut points = 0;
            let mut force_n = 0.0f32;
            for m in pair.solver_manifolds() {
                for (p, impulse) in points_with_impulse(m) {
                    if rule.touches(p.dist, impulse) {
                        points += 1;
                        force_n = force_n.max(impulse / dt);
                    }
                }
            }
            if points > 0 {
                out.push(SelfContact {
                    links: (a.min(b), a.max(b)),
                    points,
                    force_n,
                    depth_m: penetration(w, pair),
                });
            }
        }
    }
    out.sort_by_key(|x| x.links);
    out
}

/// Count of touching contact points between hand links (different fingers).
pub fn hand_self_contacts(w: &SimWorld) -> usize {
    hand_self_pairs(w).iter().map(|p| p.points).sum()
}
