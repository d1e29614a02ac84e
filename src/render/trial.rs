//! Pictures of a logged trial, from the log alone: link and object shapes from the models in its
//! attachments, their poses from `/tf`, key frames from `/events`, contacts from `/contacts` and
//! virtual fingers from `/vf`.

use super::raster::{draw, Arrow, Camera, Colour, Picture, RgbImage, Solid};
use crate::error::{Error, Result};
use crate::log::read::TrialLog;
use crate::math::{Pose, Quat, Vec3};
use crate::model::urdf::Shape;
use crate::model::{HandModel, Models};
use serde_json::Value;
use std::collections::BTreeMap;

/// Adds a model's collision shapes (link or object frame) at the world pose `world` to `pic`.
pub fn add_shapes(pic: &mut Picture, shapes: &[Shape], world: Pose, colour: Colour, focus: bool) {
    for s in shapes {
        let (shape, fix) = crate::model::urdf::shape_of(&s.geometry);
        pic.solids.push(Solid {
            shape,
            pose: world * s.origin * fix,
            colour,
            focus,
        });
    }
}

/// Colour of the object.
pub const OBJECT: Colour = [0.95, 0.55, 0.12];
/// Colour of fixtures (table, stands).
pub const FIXTURE: Colour = [0.72, 0.72, 0.74];
/// Colour of the palm and of links on no finger.
pub const PALM: Colour = [0.32, 0.34, 0.40];
/// Finger colours, in the order of the hand's fingers (`hand.json`).
/// (No green or magenta: those mark robot and human VFs.)
pub const FINGERS: [Colour; 6] = [
    [0.15, 0.40, 0.95],
    [0.05, 0.75, 0.80],
    [0.95, 0.85, 0.10],
    [0.50, 0.25, 0.80],
    [0.60, 0.40, 0.25],
    [0.55, 0.80, 1.00],
];
/// Robot contacts and VF arrows.
pub const ROBOT: Colour = [0.05, 0.65, 0.10];
/// Human contacts and VF arrows.
pub const HUMAN: Colour = [0.85, 0.10, 0.80];
/// Contact-force arrows.
pub const FORCE: Colour = [0.90, 0.05, 0.05];

/// The colour of link `li` of `hand`.
pub fn link_colour(hand: &HandModel, li: usize) -> Colour {
    match hand.link_finger.get(li).copied().flatten() {
        Some(f) => FINGERS[f.0 % FINGERS.len()],
        None => PALM,
    }
}

/// A point and a unit normal, world frame.
pub type PointNormal = (Vec3, Vec3);

/// A named instant of a trial.
#[derive(Clone, Debug, PartialEq)]
pub struct KeyFrame {
    /// `start`, `first_touch`, `replan1`…, `closed`, `lifted`.
    pub name: String,
    /// Simulated time, s.
    pub t: f32,
}

/// A hand–object contact as logged at the end of closing (world frame).
#[derive(Clone, Debug)]
pub struct LoggedContact {
    /// Hand link.
    pub link: String,
    /// Its real finger (`palm` for the palm).
    pub finger: String,
    /// Contact point, world, m.
    pub point: Vec3,
    /// Unit normal into the object.
    pub normal: Vec3,
    /// Normal force, N.
    pub force_n: f32,
}

/// A VF or contact in the object frame (position, unit normal into the object).
#[derive(Clone, Copy, Debug)]
struct Oriented {
    p: Vec3,
    n: Vec3,
}

/// A logged trial ready to draw.
pub struct LoggedTrial {
    /// Trial id.
    pub id: String,
    models: Models,
    hand: String,
    /// (t, frame → world pose) per `/tf` message, in log order.
    tf: Vec<(f32, BTreeMap<String, Pose>)>,
    events: Vec<(f32, String)>,
    t_close: f32,
    view: Option<Vec3>,
    show_vfs: bool,
    contacts: Vec<LoggedContact>,
    robot_vfs: Vec<Oriented>,
    human_vfs: Vec<Oriented>,
    robot_contacts: Vec<Oriented>,
    human_contacts: Vec<Oriented>,
}

fn v3(v: &Value) -> Option<Vec3> {
    Some(Vec3::new(
        v.get("x")?.as_f64()? as f32,
        v.get("y")?.as_f64()? as f32,
        v.get("z")?.as_f64()? as f32,
    ))
}

fn arr3(v: &Value) -> Option<Vec3> {
    let a = v.as_array()?;
    Some(Vec3::new(
        a.first()?.as_f64()? as f32,
        a.get(1)?.as_f64()? as f32,
        a.get(2)?.as_f64()? as f32,
    ))
}

/// A `{position, normal}` object (a VF or a contact) as plain data.
fn oriented(f: &Value) -> Option<Oriented> {
    Some(Oriented {
        p: arr3(f.get("position")?)?,
        n: arr3(f.get("normal")?)?.normalize_or_zero(),
    })
}

/// The VFs of a `/vf` decomposition.
fn vfs(v: &Value) -> Vec<Oriented> {
    v.get("vfs")
        .and_then(Value::as_array)
        .map(|a| a.iter().filter_map(oriented).collect())
        .unwrap_or_default()
}

/// Every contact of a contact set, all fingers.
fn contact_points(v: &Value) -> Vec<Oriented> {
    v.get("fingers")
        .and_then(Value::as_array)
        .map(|fs| {
            fs.iter()
                .filter_map(|f| f.get("contacts").and_then(Value::as_array))
                .flatten()
                .filter_map(oriented)
                .collect()
        })
        .unwrap_or_default()
}

impl LoggedTrial {
    /// Reads what a picture needs from a log (models from its attachments).
    pub fn from_log(log: &TrialLog) -> Result<Self> {
        let bad = |what: String| Error::parse(&log.path, what);
        let (models, plan) = crate::log::read::logged_models(log)?;
        let json = |m: &crate::log::read::LoggedMessage| -> Result<Value> {
            serde_json::from_slice(&m.data)
                .map_err(|e| bad(format!("{} message {}: {e}", m.topic, m.sequence)))
        };
        let mut tf = Vec::new();
        let mut events = Vec::new();
        let (mut t_close, mut contacts) = (None, Vec::new());
        let (mut robot_vfs, mut human_vfs) = (Vec::new(), Vec::new());
        let (mut robot_contacts, mut human_contacts) = (Vec::new(), Vec::new());
        for m in &log.messages {
            let t = m.log_time as f32 * 1e-9;
            match m.topic.as_str() {
                "/tf" => {
                    let v = json(m)?;
                    let mut frames = BTreeMap::new();
                    for x in v["transforms"].as_array().into_iter().flatten() {
                        let (Some(child), Some(p), Some(r)) = (
                            x["child_frame_id"].as_str(),
                            v3(&x["translation"]),
                            x.get("rotation"),
                        ) else {
                            return Err(bad(format!("/tf message {} is malformed", m.sequence)));
                        };
                        let q = Quat::from_xyzw(
                            r["x"].as_f64().unwrap_or(0.0) as f32,
                            r["y"].as_f64().unwrap_or(0.0) as f32,
                            r["z"].as_f64().unwrap_or(0.0) as f32,
                            r["w"].as_f64().unwrap_or(1.0) as f32,
                        );
                        let pose = Pose::from_parts(p, q.normalize());
                        if !pose.is_finite() {
                            return Err(bad(format!(
                                "/tf message {}: non-finite pose of {child}",
                                m.sequence
                            )));
                        }
                        frames.insert(child.to_string(), pose);
                    }
                    tf.push((t, frames));
                }
                "/events" => {
                    let v = json(m)?;
                    let kind = v["kind"].as_str().unwrap_or("").to_string();
                    if kind == "close_end" {
                        t_close = Some(t);
                    }
                    events.push((t, kind));
                }
                "/contacts" => {
                    let v = json(m)?;
                    for c in v["contacts"].as_array().into_iter().flatten() {
                        if let (Some(point), Some(normal)) = (arr3(&c["point"]), arr3(&c["normal"]))
                        {
                            contacts.push(LoggedContact {
                                link: c["link"].as_str().unwrap_or("").to_string(),
                                finger: c["finger"].as_str().unwrap_or("").to_string(),
                                point,
                                normal: normal.normalize_or_zero(),
                                force_n: c["force_n"].as_f64().unwrap_or(0.0) as f32,
                            });
                        }
                    }
                }
                "/vf" => {
                    let v = json(m)?;
                    robot_vfs = vfs(&v["robot"]);
                    human_vfs = vfs(&v["human"]);
                    robot_contacts = contact_points(&v["robot_contacts"]);
                    human_contacts = contact_points(&v["human_contacts"]);
                }
                _ => {}
            }
        }
        // Time order (the log holds the trace, then the frames of the end of closing).
        tf.sort_by(|a, b| a.0.total_cmp(&b.0));
        if !tf.iter().any(|(_, f)| f.contains_key("object")) {
            return Err(bad("no /tf of the object: not a trial log".into()));
        }
        let t_close = t_close.ok_or_else(|| bad("no close_end event on /events".into()))?;
        Ok(LoggedTrial {
            id: plan.id.clone(),
            hand: plan.hand.clone(),
            models,
            tf,
            events,
            t_close,
            view: None,
            show_vfs: false,
            contacts,
            robot_vfs,
            human_vfs,
            robot_contacts,
            human_contacts,
        })
    }

    /// The hand model of the trial.
    pub fn hand(&self) -> &HandModel {
        self.models
            .hand(&self.hand)
            .expect("from_log loaded the trial's hand")
    }

    /// The hand–object contacts at the end of closing.
    pub fn contacts(&self) -> &[LoggedContact] {
        &self.contacts
    }

    /// The logged events: (t, kind), in log order.
    pub fn events(&self) -> &[(f32, String)] {
        &self.events
    }

    /// The grasp type of the trial's scene.
    pub fn grasp(&self) -> Option<crate::grasp::GraspType> {
        self.models.scenes.values().next().map(|s| s.grasp)
    }

    /// Key frames: start, first touch, each replan, end of closing, lifted (end of the hold
    /// test; the last sample if there was none).
    pub fn key_frames(&self) -> Vec<KeyFrame> {
        let hand = self.hand();
        let palm = &hand.tree.links[hand.palm.0].name;
        let linked: Vec<f32> = self
            .tf
            .iter()
            .filter(|(_, f)| f.contains_key(palm))
            .map(|(t, _)| *t)
            .collect();
        let first = linked.first().copied().unwrap_or(0.0);
        let last = linked.last().copied().unwrap_or(self.t_close);
        let mut k = vec![KeyFrame {
            name: "start".into(),
            t: first,
        }];
        let mut replans = 0;
        for (t, kind) in &self.events {
            let name = match kind.as_str() {
                "first_touch" => "first_touch".to_string(),
                "replan" => {
                    replans += 1;
                    format!("replan{replans}")
                }
                "close_end" => "closed".to_string(),
                "hold" => continue,
                _ => continue,
            };
            k.push(KeyFrame { name, t: *t });
        }
        if self.events.iter().any(|(_, k)| k == "hold") {
            k.push(KeyFrame {
                name: "lifted".into(),
                t: last,
            });
        }
        k.sort_by(|a, b| a.t.total_cmp(&b.t));
        k
    }

    /// The key frame called `name` (`start`, `first_touch`, `replanN`, `closed`, `lifted`).
    pub fn key_frame(&self, name: &str) -> Option<KeyFrame> {
        self.key_frames().into_iter().find(|k| k.name == name)
    }

    /// Every frame's pose at time `t`: the latest logged pose at or before `t` (the first one if
    /// `t` is before all).
    pub fn poses_at(&self, t: f32) -> BTreeMap<String, Pose> {
        let mut out: BTreeMap<String, Pose> = BTreeMap::new();
        for (tt, frames) in &self.tf {
            if *tt > t + 1e-6 {
                for (k, p) in frames {
                    out.entry(k.clone()).or_insert(*p);
                }
                continue;
            }
            for (k, p) in frames {
                out.insert(k.clone(), *p);
            }
        }
        out
    }

    /// Hand, object and fixtures at time `t`, coloured per finger; at or after the end of
    /// closing also the contact-force arrows (5 mm/N, 5–60 mm).
    pub fn picture_at(&self, t: f32) -> Picture {
        let hand = self.hand();
        let scene = self
            .models
            .scenes
            .values()
            .next()
            .expect("from_log loaded the trial's scene");
        let poses = self.poses_at(t);
        let mut pic = Picture::default();
        let mut add = |shapes: &[Shape], world: Pose, colour: Colour, focus: bool| {
            add_shapes(&mut pic, shapes, world, colour, focus)
        };
        for (i, (f, p)) in scene.fixtures.iter().enumerate() {
            let p = poses.get(&format!("fixture{i}")).copied().unwrap_or(*p);
            add(&f.shapes, p, FIXTURE, false);
        }
        if let Some(p) = poses.get("object") {
            add(&scene.object.shapes, *p, OBJECT, true);
        }
        for (li, l) in hand.tree.links.iter().enumerate() {
            if let Some(p) = poses.get(&l.name) {
                add(&l.collisions, *p, link_colour(hand, li), true);
            }
        }
        if t >= self.t_close - 1e-6 && t <= self.t_close + 1e-6 {
            for c in &self.contacts {
                pic.arrow(force_arrow(c.point, c.normal, c.force_n));
            }
            if self.show_vfs {
                // VFs are in the object frame at the end of closing.
                let o = poses.get("object").copied().unwrap_or(Pose::IDENTITY);
                for (vfs, colour) in [(&self.robot_vfs, ROBOT), (&self.human_vfs, HUMAN)] {
                    for v in vfs.iter().filter(|v| v.n != Vec3::ZERO) {
                        let (p, n) = (o.transform_point(v.p), o.rotation * v.n);
                        pic.arrow(Arrow {
                            from: p - n * 0.04,
                            dir: n,
                            length: 0.04,
                            radius: 0.0018,
                            colour,
                        });
                    }
                }
            }
        }
        pic
    }

    /// Also draw the robot (green) and human (magenta) VF arrows, 40 mm, into the object, at the
    /// end of closing (the seed's Fig. 2 shows them over the grasp).
    pub fn show_vfs(&mut self, on: bool) {
        self.show_vfs = on;
    }

    /// The robot's and the human's VFs in the world at the end of closing: (position, normal).
    pub fn vfs_in_world(&self) -> (Vec<PointNormal>, Vec<PointNormal>) {
        let o = self
            .poses_at(self.t_close)
            .get("object")
            .copied()
            .unwrap_or(Pose::IDENTITY);
        let w = |vs: &[Oriented]| {
            vs.iter()
                .map(|v| (o.transform_point(v.p), o.rotation * v.n))
                .collect()
        };
        (w(&self.robot_vfs), w(&self.human_vfs))
    }

    /// Looks from azimuth `az_deg` (about +z, from +x) and elevation `el_deg` (above the
    /// horizon) instead of the automatic view.
    pub fn set_view(&mut self, az_deg: f32, el_deg: f32) {
        self.view = Some(view_from(az_deg, el_deg));
    }

    /// The direction the camera looks along: the one set by [`LoggedTrial::set_view`], else
    /// [`facing`] the grasp at the end of closing.
    pub fn view_dir(&self) -> Vec3 {
        if let Some(v) = self.view {
            return v;
        }
        let hand = self.hand();
        let poses = self.poses_at(self.t_close);
        let palm = poses
            .get(&hand.tree.links[hand.palm.0].name)
            .copied()
            .unwrap_or(Pose::IDENTITY);
        facing(palm)
    }

    /// One camera for all key frames of the trial (it frames the hand and object at every one).
    pub fn camera(&self, width: usize, height: usize) -> Camera {
        self.camera_for(&self.key_frames(), width, height)
    }

    /// One camera that frames the hand and object at each of `frames`.
    pub fn camera_for(&self, frames: &[KeyFrame], width: usize, height: usize) -> Camera {
        let dir = self.view_dir();
        let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for k in frames {
            let (c, r) = self.picture_at(k.t).focus_sphere();
            lo = lo.min(c - Vec3::splat(r));
            hi = hi.max(c + Vec3::splat(r));
        }
        if !lo.is_finite() {
            return Camera::framing(Vec3::ZERO, 0.2, dir, width, height);
        }
        let c = (lo + hi) / 2.0;
        let r = ((hi - lo).max_element() / 2.0).max(0.02);
        Camera::framing(c, r, dir, width, height)
    }

    /// Key frame `k` drawn with `cam`.
    pub fn draw(&self, k: &KeyFrame, cam: &Camera) -> RgbImage {
        draw(&self.picture_at(k.t), cam)
    }

    /// The contact comparison in the object frame: the object, the robot's (green) and the
    /// human's (magenta) contacts as dots and VFs as 40 mm arrows into the object, seen from the
    /// trial camera's direction.
    pub fn comparison(&self, width: usize, height: usize) -> RgbImage {
        let scene = self
            .models
            .scenes
            .values()
            .next()
            .expect("from_log loaded the trial's scene");
        let world_t_object = self
            .poses_at(self.t_close)
            .get("object")
            .copied()
            .unwrap_or(Pose::IDENTITY);
        let mut pic = Picture::default();
        for s in &scene.object.shapes {
            let (shape, fix) = crate::model::urdf::shape_of(&s.geometry);
            pic.solids.push(Solid {
                shape,
                pose: s.origin * fix,
                colour: [0.98, 0.80, 0.55],
                focus: true,
            });
        }
        for (cs, vf, colour) in [
            (&self.human_contacts, &self.human_vfs, HUMAN),
            (&self.robot_contacts, &self.robot_vfs, ROBOT),
        ] {
            for c in cs {
                pic.marker(c.p, 0.0025, colour);
            }
            for v in vf {
                if v.n != Vec3::ZERO {
                    pic.arrow(Arrow {
                        from: v.p - v.n * 0.04,
                        dir: v.n,
                        length: 0.04,
                        radius: 0.0018,
                        colour,
                    });
                }
            }
        }
        let (c, r) = pic.focus_sphere();
        let dir = world_t_object.rotation.inverse() * self.view_dir();
        draw(&pic, &Camera::framing(c, r + 0.03, dir, width, height))
    }
}

/// Draws key frames side by side (a strip), each `width` × `height`, with a 2 px gap.
pub fn strip(trial: &LoggedTrial, frames: &[KeyFrame], width: usize, height: usize) -> RgbImage {
    let cam = trial.camera_for(frames, width, height);
    let gap = 2;
    let n = frames.len().max(1);
    let mut out = RgbImage::filled(n * width + (n - 1) * gap, height, [255, 255, 255]);
    for (i, k) in frames.iter().enumerate() {
        out.blit(&trial.draw(k, &cam), i * (width + gap), 0);
    }
    out
}

/// A strip of key frames followed by the contact comparison (2 px gaps).
pub fn strip_with_comparison(
    trial: &LoggedTrial,
    frames: &[KeyFrame],
    width: usize,
    height: usize,
) -> RgbImage {
    let s = strip(trial, frames, width, height);
    let mut both = RgbImage::filled(s.width + 2 + width, height, [255, 255, 255]);
    both.blit(&s, 0, 0);
    both.blit(&trial.comparison(width, height), s.width + 2, 0);
    both
}

/// The camera direction that faces a grasp whose palm frame is `palm` (world): from the side of
/// the approach (across the palm normal, so fingers and object are seen in profile) and 30° from
/// above.
pub fn facing(palm: Pose) -> Vec3 {
    let normal = palm.rotation * Vec3::Z;
    let flex = palm.rotation * Vec3::X;
    let horiz = |v: Vec3| Vec3::new(v.x, v.y, 0.0);
    let side = if horiz(normal).length() > 0.5 {
        // Side approach: look across the approach, a little from the front of the palm.
        horiz(normal).normalize().cross(Vec3::Z) - horiz(normal).normalize() * 0.35
    } else if horiz(flex).length() > 0.3 {
        // Top approach: look along the flexion axes (fingers close in the image plane).
        horiz(flex).normalize()
    } else {
        Vec3::new(1.0, 1.0, 0.0)
    };
    let side = side.normalize_or(Vec3::X);
    (side - Vec3::Z * 0.58).normalize()
}

/// The camera direction (from the eye towards the scene) of a view from azimuth `az_deg` about
/// +z from +x and elevation `el_deg` above the horizon.
pub fn view_from(az_deg: f32, el_deg: f32) -> Vec3 {
    let (a, e) = (az_deg.to_radians(), el_deg.to_radians());
    -Vec3::new(a.cos() * e.cos(), a.sin() * e.cos(), e.sin())
}

/// The arrow of a contact force: 5 mm/N (5–60 mm), ending at the contact and pointing into the
/// object along `normal` — the force the finger applies.
pub fn force_arrow(point: Vec3, normal: Vec3, force_n: f32) -> Arrow {
    let length = (force_n * 0.005).clamp(0.005, 0.06);
    Arrow {
        from: point - normal * length,
        dir: normal,
        length,
        radius: 0.0012,
        colour: FORCE,
    }
}
