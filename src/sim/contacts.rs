//! Contact read-out from Rapier's narrow phase: hand contacts per link and real finger (with
//! the object and with fixtures), tactile pad cells, and checks (hand self-contacts). Only
//! solver manifold points that touch (distance ≤ 0) or carry an impulse count: speculative
//! points at the prediction distance are not touch (docs/rapier-notes.md §5.4). Points of one
//! link closer than [`MERGE_RADIUS_M`] are merged (Rapier can report the same point in two
//! manifolds, which would skew VF means), and the penetration depth comes from a geometric
//! contact query at the current poses (the manifold's `dist` is from before the solver moved
//! the bodies).

use super::world::{ColliderTag, SimWorld};
use crate::model::{HandModel, LinkId};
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
    match t {
        ColliderTag::Fixture(i) => format!("fixture{i}"),
        _ => "object".into(),
    }
}

/// Geometric penetration depth of a pair, its manifolds' normals as candidate directions.
fn penetration(w: &SimWorld, pair: &ContactPair) -> f32 {
    super::world::collider_penetration_along(
        &w.pw.colliders[pair.collider1],
        &w.pw.colliders[pair.collider2],
        pair.solver_manifolds().iter().map(|m| m.data.normal),
    )
}

/// Merges points closer than [`MERGE_RADIUS_M`]: force summed, point and normal
/// force-weighted (equal weights when no force), depth the largest.
fn merge_close(points: Vec<HandContact>) -> Vec<HandContact> {
    let mut out: Vec<(HandContact, f32)> = Vec::new();
    for p in points {
        let v = crate::math::vec3(p.point);
        let hit = out
            .iter_mut()
            .find(|(q, _)| (crate::math::vec3(q.point) - v).length() < MERGE_RADIUS_M);
        match hit {
            Some((q, wsum)) => {
                let wp = p.force_n.max(1e-9);
                let t = wp / (*wsum + wp);
                let qp = crate::math::vec3(q.point).lerp(v, t);
                let qn = crate::math::vec3(q.normal)
                    .lerp(crate::math::vec3(p.normal), t)
                    .normalize_or_zero();
                q.point = crate::math::arr(qp);
                q.normal = crate::math::arr(qn);
                q.force_n += p.force_n;
                q.depth_m = q.depth_m.max(p.depth_m);
                *wsum += wp;
            }
            None => {
                let wp = p.force_n.max(1e-9);
                out.push((p, wp));
            }
        }
    }
    out.into_iter().map(|(p, _)| p).collect()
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

/// All current hand–object contacts with their forces.
pub fn hand_object_contacts(hand: &HandModel, w: &SimWorld) -> Vec<HandContact> {
    contacts_where(hand, w, |t| t == ColliderTag::Object)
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
    contacts_where(hand, w, |t| matches!(t, ColliderTag::Fixture(_)))
}

/// Everything the hand touches (object and fixtures): what its tactile sensors feel, without
/// knowing what the touched thing is.
pub fn hand_contacts_any(hand: &HandModel, w: &SimWorld) -> Vec<HandContact> {
    contacts_where(hand, w, |t| {
        matches!(t, ColliderTag::Object | ColliderTag::Fixture(_))
    })
}

fn contacts_where(
    hand: &HandModel,
    w: &SimWorld,
    other_ok: impl Fn(ColliderTag) -> bool,
) -> Vec<HandContact> {
    let dt = w.pw.integration_parameters.dt;
    let mut out = Vec::new();
    for pair in w.pw.narrow_phase.contact_pairs() {
        let Some(HandSide {
            link,
            other,
            hand_is_1,
            cpose,
        }) = hand_side(w, pair, &other_ok)
        else {
            continue;
        };
        let pad = hand.pads.iter().position(|p| p.link == link);
        let mut points = Vec::new();
        let mut depth: Option<f32> = None;
        for m in pair.solver_manifolds() {
            let n = if hand_is_1 {
                m.data.normal
            } else {
                -m.data.normal
            };
            for p in &m.points {
                if !(p.dist <= 0.0 || p.data.impulse > 0.0) {
                    continue;
                }
                let local = if hand_is_1 { p.local_p1 } else { p.local_p2 };
                let wp = cpose.transform_point(local);
                let pad_cell = pad.and_then(|pi| {
                    let pad = &hand.pads[pi];
                    let lp = w.link_pose(pad.link).inverse_transform_point(wp);
                    pad.cell_at(lp).map(|c| (pad.name.clone(), c))
                });
                let finger = hand
                    .finger_of(link)
                    .map(|f| hand.fingers[f.0].name.clone())
                    .unwrap_or_else(|| "unassigned".into());
                let d = *depth.get_or_insert_with(|| penetration(w, pair));
                points.push(HandContact {
                    link: hand.tree.link_ref(link).name.clone(),
                    finger,
                    point: [wp.x, wp.y, wp.z],
                    normal: [n.x, n.y, n.z],
                    force_n: p.data.impulse / dt,
                    depth_m: d,
                    pad: pad_cell,
                    body: body_name(other),
                });
            }
        }
        out.extend(points);
    }
    // Merge per (link, touched body), keeping the order of first appearance.
    let mut keys: Vec<(String, String)> = Vec::new();
    for c in &out {
        let k = (c.link.clone(), c.body.clone());
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    keys.into_iter()
        .flat_map(|(l, b)| {
            merge_close(
                out.iter()
                    .filter(|c| c.link == l && c.body == b)
                    .cloned()
                    .collect(),
            )
        })
        .collect()
}

/// Per-cell normal force of one pad, N, from the contacts.
pub fn pad_reading(hand: &HandModel, pad: usize, contacts: &[HandContact]) -> Vec<f32> {
    let p = &hand.pads[pad];
    let mut cells = vec![0.0; p.cells.len()];
    for c in contacts {
        if let Some((name, cell)) = &c.pad {
            if *name == p.name {
                cells[*cell] += c.force_n;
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
        if let (Some(ColliderTag::Hand(a)), Some(ColliderTag::Hand(b))) =
            (tag(w, pair.collider1), tag(w, pair.collider2))
        {
            let mut points = 0;
            let mut force_n = 0.0f32;
            for m in pair.solver_manifolds() {
                for p in &m.points {
                    if p.dist <= 0.0 || p.data.impulse > 0.0 {
                        points += 1;
                        force_n = force_n.max(p.data.impulse / dt);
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
