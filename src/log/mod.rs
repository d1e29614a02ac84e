//! MCAP trial logs: one self-contained file per trial (`logs/<id>.mcap`): JSON messages with
//! JSON-schema schemas (`docs/schemas/`), metadata (versions, spec, seeds, parameters) and the
//! input files as attachments, so a log can be replayed with nothing else.
//!
//! One file per trial (not per shard): a trial is the unit of resume, sharding and replay; files
//! are written by independent rayon workers without coordination, and a killed sweep leaves at
//! most the in-flight trials unwritten (each log is written to a temp file and renamed).

pub mod read;

use crate::error::{to_json, Error, Result};
use crate::execute::trial::PoseRecord;
use crate::math::{Pose, Quat, Vec3};
use crate::model::urdf::Geometry;
use crate::model::Models;
use crate::trial::{TrialOutcome, TrialRecord};
use serde_json::{json, Value};
use std::borrow::Cow;
use std::collections::BTreeMap;

/// The Rapier version this build links (checked against Cargo.lock by a test).
pub const RAPIER_VERSION: &str = "0.36.1";

/// Schemas by name, as shipped in docs/schemas.
pub const SCHEMAS: [(&str, &str); 9] = [
    (
        "graspmap.Trial",
        include_str!("../../docs/schemas/graspmap.Trial.json"),
    ),
    (
        "graspmap.JointStates",
        include_str!("../../docs/schemas/graspmap.JointStates.json"),
    ),
    (
        "graspmap.Contacts",
        include_str!("../../docs/schemas/graspmap.Contacts.json"),
    ),
    (
        "graspmap.Tactile",
        include_str!("../../docs/schemas/graspmap.Tactile.json"),
    ),
    (
        "graspmap.Wrench",
        include_str!("../../docs/schemas/graspmap.Wrench.json"),
    ),
    (
        "graspmap.Vf",
        include_str!("../../docs/schemas/graspmap.Vf.json"),
    ),
    (
        "graspmap.Event",
        include_str!("../../docs/schemas/graspmap.Event.json"),
    ),
    (
        "foxglove.FrameTransforms",
        include_str!("../../docs/schemas/foxglove.FrameTransforms.json"),
    ),
    (
        "foxglove.SceneUpdate",
        include_str!("../../docs/schemas/foxglove.SceneUpdate.json"),
    ),
];

/// Topics and their schema names.
pub const CHANNELS: [(&str, &str); 9] = [
    ("/trial", "graspmap.Trial"),
    ("/joint_states", "graspmap.JointStates"),
    ("/contacts", "graspmap.Contacts"),
    ("/tactile/palm", "graspmap.Tactile"),
    ("/wrist", "graspmap.Wrench"),
    ("/vf", "graspmap.Vf"),
    ("/events", "graspmap.Event"),
    ("/tf", "foxglove.FrameTransforms"),
    ("/scene", "foxglove.SceneUpdate"),
];

fn ts(t: f32) -> Value {
    let ns = (t.max(0.0) as f64 * 1e9).round() as u64;
    json!({ "sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000 })
}

fn ns(t: f32) -> u64 {
    (t.max(0.0) as f64 * 1e9).round() as u64
}

fn pose_json(p: Pose) -> Value {
    json!({ "position": { "x": p.translation.x, "y": p.translation.y, "z": p.translation.z }, "orientation": { "x": p.rotation.x, "y": p.rotation.y, "z": p.rotation.z, "w": p.rotation.w } })
}

fn pose_of(r: &PoseRecord) -> Pose {
    Pose::from_parts(
        Vec3::from(r.xyz),
        Quat::from_xyzw(r.xyzw[0], r.xyzw[1], r.xyzw[2], r.xyzw[3]),
    )
}

fn tf(t: f32, parent: &str, child: &str, p: Pose) -> Value {
    json!({ "timestamp": ts(t), "parent_frame_id": parent, "child_frame_id": child,
        "translation": { "x": p.translation.x, "y": p.translation.y, "z": p.translation.z },
        "rotation": { "x": p.rotation.x, "y": p.rotation.y, "z": p.rotation.z, "w": p.rotation.w } })
}

fn primitive_entities(
    shapes: &[crate::model::urdf::Shape],
    frame: &str,
    id: &str,
    t: f32,
    color: Value,
) -> Value {
    let (mut cubes, mut spheres, mut cylinders, mut triangles) = (vec![], vec![], vec![], vec![]);
    for s in shapes {
        let p = pose_json(s.origin);
        match s.geometry {
            // Foxglove's TriangleListPrimitive: three points per triangle.
            Geometry::Mesh { ref mesh } => {
                let hull = [(mesh.points.clone(), mesh.triangles.clone())];
                let parts = if mesh.parts.is_empty() { &hull[..] } else { &mesh.parts[..] };
                for (pts, tris) in parts {
                    triangles.push(json!({ "pose": p, "color": color, "colors": [], "indices": [],
                        "points": tris.iter().flat_map(|t| t.iter().map(|&i| { let v = pts[i as usize]; json!({ "x": v.x, "y": v.y, "z": v.z }) })).collect::<Vec<_>>() }));
                }
            }
            Geometry::Box { size } => cubes.push(json!({ "pose": p, "size": { "x": size.x, "y": size.y, "z": size.z }, "color": color })),
            Geometry::Sphere { radius } => spheres.push(json!({ "pose": p, "size": { "x": 2.0 * radius, "y": 2.0 * radius, "z": 2.0 * radius }, "color": color })),
            Geometry::Cylinder { radius, length } => cylinders.push(json!({ "pose": p, "size": { "x": 2.0 * radius, "y": 2.0 * radius, "z": length }, "bottom_scale": 1.0, "top_scale": 1.0, "color": color })),
        }
    }
    json!({ "timestamp": ts(t), "frame_id": frame, "id": id, "lifetime": { "sec": 0, "nsec": 0 }, "frame_locked": true, "metadata": [],
        "arrows": [], "cubes": cubes, "spheres": spheres, "cylinders": cylinders, "lines": [], "triangles": triangles, "texts": [], "models": [] })
}

fn arrow(from: Vec3, dir: Vec3, len: f32, color: Value) -> Value {
    let rot = Quat::from_rotation_arc(Vec3::X, dir.normalize_or_zero());
    json!({ "pose": pose_json(Pose::from_parts(from, rot)), "shaft_length": len, "shaft_diameter": 0.002, "head_length": 0.006, "head_diameter": 0.005, "color": color })
}

/// What a log records besides the outcome: provenance for replay and reports.
#[derive(Clone, Debug, Default)]
pub struct LogMeta {
    /// The sweep spec the trial came from, as JSON (empty for a one-off trial).
    pub sweep_spec: String,
    /// Configuration fingerprint (spec + input files + version).
    pub config_hash: String,
    /// Extra metadata entries (a replay records what it changed).
    pub extra: BTreeMap<String, String>,
}

/// An MCAP writer with graspmap's channels; numbers each channel's messages from 1.
struct Log {
    w: mcap::Writer<std::io::Cursor<Vec<u8>>>,
    channels: BTreeMap<&'static str, u16>,
    seq: BTreeMap<&'static str, u32>,
    what: String,
    /// Every message written (topic, sequence, log time, bytes), for the content checksum.
    written: Vec<(&'static str, u32, u64, Vec<u8>)>,
}

/// Metadata key of a log's content checksum ([`content_checksum`]).
pub const CONTENT_KEY: &str = "content_fnv1a";

/// A log's content checksum: FNV-1a over every message (topic, sequence, log time, bytes; in
/// topic, sequence order, so no writer's chunking or ordering changes it) and every attachment
/// (name, bytes; by name). Stored in the metadata; a reader that finds another value reports
/// the log as altered or corrupt (chunk CRCs catch flipped bits, this catches a rewritten log
/// whose CRCs were recomputed).
pub fn content_checksum<'a>(
    messages: impl IntoIterator<Item = (&'a str, u32, u64, &'a [u8])>,
    attachments: impl IntoIterator<Item = (&'a str, &'a [u8])>,
) -> String {
    let mut m: Vec<(&str, u32, u64, &[u8])> = messages.into_iter().collect();
    m.sort_by(|a, b| (a.0, a.1, a.2).cmp(&(b.0, b.1, b.2)));
    let mut a: Vec<(&str, &[u8])> = attachments.into_iter().collect();
    a.sort();
    let heads: Vec<[u8; 12]> = m
        .iter()
        .map(|x| {
            let mut h = [0u8; 12];
            h[..4].copy_from_slice(&x.1.to_le_bytes());
            h[4..].copy_from_slice(&x.2.to_le_bytes());
            h
        })
        .collect();
    let mut parts: Vec<&[u8]> = Vec::with_capacity(3 * m.len() + 2 * a.len());
    for (x, h) in m.iter().zip(&heads) {
        parts.extend([x.0.as_bytes(), h.as_slice(), x.3]);
    }
    for (n, d) in &a {
        parts.extend([n.as_bytes(), *d]);
    }
    format!("{:016x}", crate::math::fnv1a(&parts))
}

impl Log {
    fn new(what: String) -> Result<Log> {
        let err = |e: mcap::McapError| Error::encode(&what, e);
        let mut w = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(1)
            .profile("")
            .create(std::io::Cursor::new(Vec::new()))
            .map_err(err)?;
        let mut schema_ids = BTreeMap::new();
        for (name, text) in SCHEMAS {
            schema_ids.insert(
                name,
                w.add_schema(name, "jsonschema", text.as_bytes())
                    .map_err(err)?,
            );
        }
        let mut channels = BTreeMap::new();
        for (topic, schema) in CHANNELS {
            channels.insert(
                topic,
                w.add_channel(schema_ids[schema], topic, "json", &BTreeMap::new())
                    .map_err(err)?,
            );
        }
        Ok(Log {
            w,
            channels,
            seq: BTreeMap::new(),
            what,
            written: Vec::new(),
        })
    }

    fn err(&self, e: mcap::McapError) -> Error {
        Error::encode(&self.what, e)
    }

    /// One JSON message on `topic` at sim time `t`.
    fn put(&mut self, topic: &'static str, t: f32, v: &Value) -> Result<()> {
        let s = self.seq.entry(topic).or_insert(0);
        *s += 1;
        let h = mcap::records::MessageHeader {
            channel_id: self.channels[topic],
            sequence: *s,
            log_time: ns(t),
            publish_time: ns(t),
        };
        let bytes = to_json(v, &format!("{topic} message"))?;
        self.w
            .write_to_known_channel(&h, bytes.as_bytes())
            .map_err(|e| Error::encode(&self.what, e))?;
        self.written
            .push((topic, h.sequence, h.log_time, bytes.into_bytes()));
        Ok(())
    }
}

/// The MCAP bytes of one trial's log. Needs a finished robot trial and its reference
/// (`outcome.trial` and `outcome.reference`); reads `models` only for link shapes and the input
/// files it attaches. Message order: static scene, the trace, the result at the end of closing,
/// events, VFs, the trial; then metadata and attachments.
pub fn write(outcome: &TrialOutcome, models: &Models, meta: &LogMeta) -> Result<Vec<u8>> {
    let plan = &outcome.spec;
    let what = format!("the MCAP log of {}", plan.id);
    let t = outcome
        .trial
        .as_ref()
        .ok_or_else(|| Error::encode(&what, "the trial did not finish"))?;
    if outcome.reference.is_none() {
        return Err(Error::encode(&what, "the human reference did not finish"));
    }
    let hand = models.hand(&plan.hand)?;
    let scene = models.scene(&plan.scene)?;
    let mut log = Log::new(what)?;
    put_scene(&mut log, hand, scene, pose_of(&t.true_object_pose))?;
    put_trace(&mut log, hand, t)?;
    let t_close = t
        .execution
        .as_ref()
        .and_then(|e| e.waypoints.iter().find(|w| w.kind == "close"))
        .map(|w| w.t + t.close.duration_s)
        .unwrap_or(t.sim_time_s);
    put_closed(&mut log, outcome, t, t_close)?;
    put_events(&mut log, t, t_close)?;
    log.put(
        "/vf",
        t_close,
        &json!({ "timestamp": ts(t_close), "robot": outcome.robot_vf, "human": outcome.human_vf, "comparison": outcome.comparison,
            "robot_contacts": t.contact_set, "human_contacts": outcome.reference.as_ref().map(|r| &r.trial.contact_set) }),
    )?;
    let mut trial_json = serde_json::to_value(t).map_err(|e| Error::encode(&log.what, e))?;
    if let Some(o) = trial_json.as_object_mut() {
        o.remove("trace");
    }
    let rec = TrialRecord::of(outcome, &meta.config_hash);
    let t_end = t.sim_time_s;
    log.put(
        "/trial",
        t_end,
        &json!({ "timestamp": ts(t_end), "record": rec, "trial": trial_json, "true_object_pose": t.true_object_pose, "believed_object_pose": t.believed_object_pose }),
    )?;
    let mut files = Vec::new();
    for (name, f) in models.trial_attachments(hand, scene) {
        let data = std::fs::read(&f).map_err(|e| crate::error::io_err(&f, e))?;
        files.push((name, f, data));
    }
    let mut md = metadata(outcome, meta)?;
    md.insert(
        CONTENT_KEY.to_string(),
        content_checksum(
            log.written
                .iter()
                .map(|(t, q, l, d)| (*t, *q, *l, d.as_slice())),
            files.iter().map(|(n, _, d)| (n.as_str(), d.as_slice())),
        ),
    );
    log.w
        .write_metadata(&mcap::records::Metadata {
            name: "graspmap".into(),
            metadata: md,
        })
        .map_err(|e| log.err(e))?;
    for (name, f, data) in files {
        let ext = f
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        let media = match ext.as_str() {
            "urdf" => "application/xml",
            "json" => "application/json",
            "stl" => "model/stl",
            "obj" => "model/obj",
            _ => "application/octet-stream",
        };
        log.w
            .attach(&mcap::Attachment {
                log_time: 0,
                create_time: 0,
                name,
                media_type: media.into(),
                data: Cow::Owned(data),
            })
            .map_err(|e| log.err(e))?;
    }
    log.w.finish().map_err(|e| log.err(e))?;
    Ok(log.w.into_inner().into_inner())
}

/// The static scene at t = 0: object, fixture and link primitives, and the fixed frames.
fn put_scene(
    log: &mut Log,
    hand: &crate::model::HandModel,
    scene: &crate::model::Scene,
    world_t_object: Pose,
) -> Result<()> {
    let mut entities = vec![primitive_entities(
        &scene.object.shapes,
        "object",
        "object",
        0.0,
        json!({ "r": 0.8, "g": 0.6, "b": 0.2, "a": 0.8 }),
    )];
    for (i, (f, _)) in scene.fixtures.iter().enumerate() {
        entities.push(primitive_entities(
            &f.shapes,
            &format!("fixture{i}"),
            &format!("fixture{i}"),
            0.0,
            json!({ "r": 0.6, "g": 0.6, "b": 0.6, "a": 0.5 }),
        ));
    }
    for (li, l) in hand.tree.links.iter().enumerate() {
        if !l.collisions.is_empty() {
            entities.push(primitive_entities(
                &l.collisions,
                &l.name,
                &format!("link{li}"),
                0.0,
                json!({ "r": 0.3, "g": 0.4, "b": 0.9, "a": 0.7 }),
            ));
        }
    }
    log.put(
        "/scene",
        0.0,
        &json!({ "deletions": [], "entities": entities }),
    )?;
    let mut fixture_tf: Vec<Value> = vec![tf(0.0, "world", "object", world_t_object)];
    for (i, (_, p)) in scene.fixtures.iter().enumerate() {
        fixture_tf.push(tf(0.0, "world", &format!("fixture{i}"), *p));
    }
    log.put("/tf", 0.0, &json!({ "transforms": fixture_tf }))
}

/// Per trace sample: joint states, palm-pad cells, the wrist sensor, every link frame (FK from
/// the joint values and the measured wrist pose) and the object's frame.
fn put_trace(
    log: &mut Log,
    hand: &crate::model::HandModel,
    t: &crate::execute::Trial,
) -> Result<()> {
    let names: Vec<String> = hand.tree.joints.iter().map(|j| j.name.clone()).collect();
    let tare = t.execution.as_ref().and_then(|x| x.wrist_tare);
    for s in &t.trace {
        let tt = s.joints.t;
        log.put(
            "/joint_states",
            tt,
            &json!({ "timestamp": ts(tt), "t": tt, "name": names, "position": s.joints.q }),
        )?;
        log.put(
            "/tactile/palm",
            tt,
            &json!({ "timestamp": ts(tt), "t": tt, "pad": hand.pads[hand.palm_pad].name, "cells": s.palm_cells, "total_n": s.palm_cells.iter().sum::<f32>() }),
        )?;
        let departure = tare.map(|z| (Vec3::from(s.wrist_force) - Vec3::from(z)).length());
        log.put(
            "/wrist",
            tt,
            &json!({ "timestamp": ts(tt), "t": tt, "frame_id": "world", "force": s.wrist_force, "torque": s.wrist_torque, "departure_n": departure }),
        )?;
        let q = s.wrist_xyzw;
        let base = Pose::from_parts(Vec3::from(s.wrist), Quat::from_xyzw(q[0], q[1], q[2], q[3]));
        let poses = hand.tree.forward_kinematics(&s.joints.q, base);
        let mut tfs: Vec<Value> = hand
            .tree
            .links
            .iter()
            .enumerate()
            .map(|(i, l)| tf(tt, "world", &l.name, poses[i]))
            .collect();
        if let Some(o) = &s.object {
            tfs.push(tf(tt, "world", "object", pose_of(o)));
        }
        log.put("/tf", tt, &json!({ "transforms": tfs }))?;
    }
    Ok(())
}

/// At the end of closing: the object's frame, the contacts, and the contact arrows (length ∝
/// force, 5 mm/N) with the robot (green) and human (magenta) VF arrows, in the world frame.
fn put_closed(
    log: &mut Log,
    outcome: &TrialOutcome,
    t: &crate::execute::Trial,
    t_close: f32,
) -> Result<()> {
    // VFs are in the object frame where the contacts were taken: the end of closing.
    let world_t_object = pose_of(&t.object_pose_after_close);
    log.put(
        "/tf",
        t_close,
        &json!({ "transforms": [tf(t_close, "world", "object", world_t_object)] }),
    )?;
    log.put(
        "/contacts",
        t_close,
        &json!({ "timestamp": ts(t_close), "t": t_close, "contacts": t.contacts, "fixture_contacts": t.fixture_contacts, "physics": t.physics }),
    )?;
    let mut arrows: Vec<Value> = t
        .contacts
        .iter()
        .map(|c| {
            arrow(
                Vec3::from(c.point),
                Vec3::from(c.normal),
                (c.force_n * 0.005).clamp(0.005, 0.08),
                json!({ "r": 1.0, "g": 0.1, "b": 0.1, "a": 1.0 }),
            )
        })
        .collect();
    for (d, color) in [
        (
            &outcome.robot_vf,
            json!({ "r": 0.1, "g": 0.8, "b": 0.1, "a": 1.0 }),
        ),
        (
            &outcome.human_vf,
            json!({ "r": 0.9, "g": 0.2, "b": 0.9, "a": 1.0 }),
        ),
    ] {
        for v in d.iter().flat_map(|d| d.vfs.iter()) {
            let p = world_t_object.transform_point(Vec3::new(
                v.position[0] as f32,
                v.position[1] as f32,
                v.position[2] as f32,
            ));
            let n = world_t_object.rotation
                * Vec3::new(v.normal[0] as f32, v.normal[1] as f32, v.normal[2] as f32);
            arrows.push(arrow(p - n * 0.05, n, 0.05, color.clone()));
        }
    }
    let arrow_entity = json!({ "timestamp": ts(t_close), "frame_id": "world", "id": "contacts_and_vfs", "lifetime": { "sec": 0, "nsec": 0 }, "frame_locked": false, "metadata": [],
        "arrows": arrows, "cubes": [], "spheres": [], "cylinders": [], "lines": [], "triangles": [], "texts": [], "models": [] });
    log.put(
        "/scene",
        t_close,
        &json!({ "deletions": [], "entities": [arrow_entity] }),
    )
}

/// Events: first touch, replans, breakaways, end of closing, hold.
fn put_events(log: &mut Log, t: &crate::execute::Trial, t_close: f32) -> Result<()> {
    let event = |log: &mut Log, at: f32, kind: &str, detail: Value| {
        log.put(
            "/events",
            at,
            &json!({ "timestamp": ts(at), "t": at, "kind": kind, "detail": detail }),
        )
    };
    if let Some(e) = &t.execution {
        if let Some(f) = &e.first_touch {
            event(log, f.t, "first_touch", json!(f))?;
        }
        for r in &e.replans {
            event(log, r.touch.t, "replan", json!(r))?;
        }
    }
    for b in &t.close.breakaways {
        event(log, b.t, "breakaway", json!(b))?;
    }
    event(
        log,
        t_close,
        "close_end",
        json!({ "joints": t.close.joints, "timed_out": t.close.timed_out }),
    )?;
    if let Some(h) = &t.hold {
        event(log, t.sim_time_s, "hold", json!(h))?;
    }
    Ok(())
}

/// The `graspmap` metadata record: versions, provenance and the parameters.
fn metadata(outcome: &TrialOutcome, meta: &LogMeta) -> Result<BTreeMap<String, String>> {
    let plan = &outcome.spec;
    let mut md = BTreeMap::new();
    md.insert(
        "graspmap_version".to_string(),
        env!("CARGO_PKG_VERSION").to_string(),
    );
    md.insert(
        "git_commit".to_string(),
        crate::GIT_COMMIT.unwrap_or("unknown").to_string(),
    );
    md.insert("rapier_version".to_string(), RAPIER_VERSION.to_string());
    md.insert("sweep_spec".to_string(), meta.sweep_spec.clone());
    md.insert(
        "trial_plan".to_string(),
        to_json(plan, "metadata trial_plan")?,
    );
    md.insert("trial_seed".to_string(), plan.seed.to_string());
    md.insert("config_hash".to_string(), meta.config_hash.clone());
    md.insert(
        "sim_params".to_string(),
        to_json(&outcome.params.sim, "metadata sim_params")?,
    );
    md.insert(
        "controller_params".to_string(),
        to_json(&outcome.params.controller, "metadata controller_params")?,
    );
    for (k, v) in &meta.extra {
        md.insert(k.clone(), v.clone());
    }
    Ok(md)
}
