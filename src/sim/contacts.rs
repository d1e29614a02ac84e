//! Contact read-out from Rapier's narrow phase: hand–object contacts per link and real finger,
//! tactile pad cells, and checks (hand self-contacts). Only solver manifold points that touch
//! (distance ≤ 0) or carry an impulse count: speculative points at the prediction distance are
//! not touch (rapier-notes §5.4).

use super::world::{ColliderTag, SimWorld};
use crate::model::HandModel;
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
}

fn tag(w: &SimWorld, h: ColliderHandle) -> Option<ColliderTag> {
    w.pw.colliders
        .get(h)
        .and_then(|c| ColliderTag::decode(c.user_data))
}

/// All current hand–object contacts with their forces.
pub fn hand_object_contacts(hand: &HandModel, w: &SimWorld) -> Vec<HandContact> {
    contacts_where(hand, w, |t| t == ColliderTag::Object)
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
        let (t1, t2) = (tag(w, pair.collider1), tag(w, pair.collider2));
        let (link, hand_is_1) = match (t1, t2) {
            (Some(ColliderTag::Hand(l)), Some(o)) if other_ok(o) => (l, true),
            (Some(o), Some(ColliderTag::Hand(l))) if other_ok(o) => (l, false),
            _ => continue,
        };
        let hand_col = if hand_is_1 {
            pair.collider1
        } else {
            pair.collider2
        };
        let cpose = *w.pw.colliders[hand_col].position();
        let pad = hand.pads.iter().position(|p| p.link == link);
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
                out.push(HandContact {
                    link: hand.tree.link_ref(link).name.clone(),
                    finger,
                    point: [wp.x, wp.y, wp.z],
                    normal: [n.x, n.y, n.z],
                    force_n: p.data.impulse / dt,
                    depth_m: (-p.dist).max(0.0),
                    pad: pad_cell,
                });
            }
        }
    }
    out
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

/// Count of touching contact points between two hand colliders (must always be 0).
pub fn hand_self_contacts(w: &SimWorld) -> usize {
    let mut n = 0;
    for pair in w.pw.narrow_phase.contact_pairs() {
        if let (Some(ColliderTag::Hand(_)), Some(ColliderTag::Hand(_))) =
            (tag(w, pair.collider1), tag(w, pair.collider2))
        {
            n += pair
                .solver_manifolds()
                .iter()
                .map(|m| {
                    m.points
                        .iter()
                        .filter(|p| p.dist <= 0.0 || p.data.impulse > 0.0)
                        .count()
                })
                .sum::<usize>();
        }
    }
    n
}
