//! What the harness records about a trial's physics beyond what the robot senses: peak contact
//! forces and penetration per touched body over the whole trial, and how the object moved while
//! the hand closed. Read from the same Rapier contacts as everything else; never given to the
//! controller.

use super::contacts::{body_name_into, hand_self_pairs, penetration_peaks, Touching};
use super::world::ColliderTag;
use super::world::SimWorld;
use crate::model::HandModel;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Peaks over a trial, per touched body (`object`, `fixture0`, …).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct PhysicsRecord {
    /// Largest total hand contact force on each body in any step, N.
    pub peak_contact_force_n: BTreeMap<String, f32>,
    /// Deepest geometric penetration of a hand link into each body in any step, m (`hand`:
    /// two hand links of different fingers into each other).
    pub max_penetration_m: BTreeMap<String, f32>,
    /// How far the object moved between the start and the end of closing, m.
    pub object_displacement_close_m: f32,
    /// How far the object moved before the hand closed (settling, approach, replans), m: a
    /// shove by a link the sensors did not feel, or too light for the wrist guard, shows here.
    #[serde(default)]
    pub object_displacement_before_close_m: f32,
    /// The object's largest speed while the hand closed, m/s.
    pub object_peak_speed_close_m_s: f32,
    /// How deep the hand started inside the object or a fixture, m (should be 0: a start pose
    /// must be clear).
    #[serde(default)]
    pub start_penetration_m: f32,
    /// Largest wrist force the arm applied (wrist force/torque sensor), N.
    #[serde(default)]
    pub peak_wrist_force_n: f32,
    /// Largest wrist torque the arm applied, N·m.
    #[serde(default)]
    pub peak_wrist_torque_nm: f32,
    /// Links of different fingers that touched each other (`"thumb_dist|index_mid"`, names in
    /// order), with the pair's largest point force, N.
    #[serde(default)]
    pub self_contacts: BTreeMap<String, f32>,
    /// The smallest hand–object distance at the end of closing, m (0 when touching): how far a
    /// miss missed by.
    #[serde(default)]
    pub close_clearance_m: f32,
    /// The hand touched the object at some step before the end of closing (approach, replans or
    /// closing): a grasp that ends without contact then pushed or knocked the object away
    /// rather than missing it.
    #[serde(default)]
    pub object_touched_before_close_end: bool,
    /// The hand link that touched the object first, and when (s): ground truth, to set beside
    /// what the sensors felt (`first_touch`).
    #[serde(default)]
    pub first_object_contact: Option<(String, f32)>,
}

/// Accumulates a [`PhysicsRecord`] step by step.
#[derive(Clone, Debug, Default)]
pub struct Monitor {
    /// The record so far.
    pub record: PhysicsRecord,
    trial_start: Option<crate::math::Vec3>,
    close_start: Option<crate::math::Vec3>,
    close_done: bool,
    /// Scratch: a record key being looked up, and the step's force per touched body.
    name: String,
    force: Vec<(ColliderTag, f32)>,
}

/// The entry of `key` in a peak map, inserted at 0 when missing (allocates only then).
fn peak<'m>(map: &'m mut BTreeMap<String, f32>, key: &str) -> &'m mut f32 {
    if !map.contains_key(key) {
        map.insert(key.to_string(), 0.0);
    }
    map.get_mut(key).expect("inserted")
}

impl Monitor {
    /// Observes the world after a step; `contacts` are the step's hand contacts with anything
    /// (`contacts::Readout::touching`, read once per step by the caller).
    pub fn observe(&mut self, hand: &HandModel, w: &SimWorld, contacts: &[Touching]) {
        let (f, t) = w.wrist_wrench();
        let r = &mut self.record;
        for c in hand_self_pairs(w) {
            let name = |l| hand.tree.link_ref(l).name.as_str();
            self.name.clear();
            self.name.push_str(name(c.links.0));
            self.name.push('|');
            self.name.push_str(name(c.links.1));
            let p = peak(&mut r.self_contacts, &self.name);
            *p = p.max(c.force_n);
            let d = peak(&mut r.max_penetration_m, "hand");
            *d = d.max(c.depth_m);
        }
        r.peak_wrist_force_n = r.peak_wrist_force_n.max(f.length());
        r.peak_wrist_torque_nm = r.peak_wrist_torque_nm.max(t.length());
        if let Some(c) = contacts.iter().find(|c| c.body == ColliderTag::Object) {
            if !self.close_done {
                r.object_touched_before_close_end = true;
            }
            if r.first_object_contact.is_none() {
                r.first_object_contact = Some((hand.tree.link_ref(c.link).name.clone(), w.t));
            }
        }
        self.force.clear();
        for c in contacts {
            match self.force.iter_mut().find(|(b, _)| *b == c.body) {
                Some((_, f)) => *f += c.force_n,
                None => self.force.push((c.body, c.force_n)),
            }
        }
        for &(b, f) in &self.force {
            body_name_into(b, &mut self.name);
            let p = peak(&mut r.peak_contact_force_n, &self.name);
            *p = p.max(f);
        }
        // Visits the pairs the contacts came from, so every touched body gets its entry.
        let name = &mut self.name;
        penetration_peaks(w, |b, bound, depth| {
            body_name_into(b, name);
            let d = peak(&mut r.max_penetration_m, name);
            if bound.is_nan() || bound > *d {
                *d = d.max(depth());
            }
        });
    }

    /// Marks the start of the trial (the object where the scene put it).
    pub fn trial_started(&mut self, w: &SimWorld) {
        self.trial_start = Some(w.object_pose().translation);
    }

    /// Marks the start of closing.
    pub fn close_started(&mut self, w: &SimWorld) {
        let p = w.object_pose().translation;
        if let Some(p0) = self.trial_start {
            self.record.object_displacement_before_close_m = (p - p0).length();
        }
        self.close_start = Some(p);
    }

    /// Observes a step while closing (object speed), then [`Monitor::observe`].
    pub fn observe_closing(&mut self, hand: &HandModel, w: &SimWorld, contacts: &[Touching]) {
        let v = w.pw.bodies[w.object].linvel().length();
        let r = &mut self.record;
        r.object_peak_speed_close_m_s = r.object_peak_speed_close_m_s.max(v);
        self.observe(hand, w, contacts);
    }

    /// Marks the end of closing.
    pub fn close_ended(&mut self, w: &SimWorld) {
        self.close_done = true;
        if let Some(p0) = self.close_start {
            self.record.object_displacement_close_m = (w.object_pose().translation - p0).length();
        }
    }
}
