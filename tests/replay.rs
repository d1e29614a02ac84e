//! Replay from the log alone: every trial of a small sweep verifies bit for bit in a folder
//! without the repository's files; an altered message is caught and named; broken or foreign
//! files are clear errors; what-if replays record their change; export works.
use super::util::*;
use graspmap::replay::{read_log, replay, Changes};
use graspmap::sweep::{run_sweep, SweepConfig, SweepSpec};
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn small_sweep_logs(test: &str) -> Vec<PathBuf> {
    let d = setup(test);
    let text = r#"{"version": 1, "name": "replay", "hands": ["barrett"], "scenes": ["small_diameter", "pinch"], "rho_m": [0.05], "directions": 1, "seed": 3}"#;
    let spec = SweepSpec::parse(text, Path::new("t.json")).unwrap();
    let cfg = SweepConfig {
        spec,
        hands_dir: repo().join("hands"),
        scenes_dir: repo().join("scenes"),
        out: d.join("out"),
        threads: 2,
        shard: None,
        resume: false,
        logs: true,
        progress: graspmap::sweep::run::Progress::Off,
    };
    run_sweep(&cfg).unwrap();
    // Move the logs away from anything the repository provides.
    let away = d.join("elsewhere");
    std::fs::create_dir_all(&away).unwrap();
    let mut logs = vec![];
    for e in std::fs::read_dir(d.join("out/logs")).unwrap() {
        let p = e.unwrap().path();
        let to = away.join(p.file_name().unwrap());
        std::fs::copy(&p, &to).unwrap();
        logs.push(to);
    }
    logs.sort();
    logs
}

/// Byte range of the first chunk's (compressed) records in an MCAP file: top-level records are
/// opcode u8 + length u64 LE; a chunk's body starts with start/end time, uncompressed size
/// (u64 each), CRC (u32), compression (u32 length + bytes) and the records' length (u64).
fn first_chunk_records(b: &[u8]) -> (usize, usize) {
    let mut i = 8;
    while i + 9 <= b.len() {
        let len = u64::from_le_bytes(b[i + 1..i + 9].try_into().unwrap()) as usize;
        if b[i] == 0x06 {
            let body = i + 9;
            let clen = u32::from_le_bytes(b[body + 28..body + 32].try_into().unwrap()) as usize;
            return (body + 32 + clen + 8, body + len);
        }
        i += 9 + len;
    }
    panic!("no chunk");
}

/// The perfect-data Small Diameter log (its hand closes on the handle, so it has contacts).
fn with_contacts(logs: &[PathBuf]) -> &PathBuf {
    logs.iter()
        .find(|l| l.to_string_lossy().contains("small_diameter__none"))
        .expect("the small sweep has barrett/small_diameter/none")
}

fn graspmap_in(dir: &Path, args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_graspmap"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Rewrites a log, passing every message through `edit(topic, sequence, data)`.
/// Rewrites a log through `edit` with another writer; `reseal` recomputes the content
/// checksum in its metadata (a careful forger), otherwise the old one is kept.
fn rewrite(src: &Path, dst: &Path, reseal: bool, edit: impl Fn(&str, u32, &[u8]) -> Vec<u8>) {
    let bytes = std::fs::read(src).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let mut w = mcap::WriteOptions::new()
        .create(std::io::BufWriter::new(std::fs::File::create(dst).unwrap()))
        .unwrap();
    let mut ids = BTreeMap::new();
    let mut written: Vec<(String, u32, u64, Vec<u8>)> = Vec::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let id = *ids.entry(m.channel.topic.clone()).or_insert_with(|| {
            let s = m.channel.schema.as_ref().unwrap();
            let sid = w.add_schema(&s.name, &s.encoding, &s.data).unwrap();
            w.add_channel(
                sid,
                &m.channel.topic,
                &m.channel.message_encoding,
                &BTreeMap::new(),
            )
            .unwrap()
        });
        let data = edit(&m.channel.topic, m.sequence, &m.data);
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: id,
                sequence: m.sequence,
                log_time: m.log_time,
                publish_time: m.publish_time,
            },
            &data,
        )
        .unwrap();
        written.push((m.channel.topic.clone(), m.sequence, m.log_time, data));
    }
    let attachments: Vec<mcap::Attachment> = summary
        .attachment_indexes
        .iter()
        .map(|ai| mcap::read::attachment(&bytes, ai).unwrap())
        .collect();
    for mi in &summary.metadata_indexes {
        let mut md = mcap::read::metadata(&bytes, mi).unwrap();
        if reseal {
            md.metadata.insert(
                graspmap::log::CONTENT_KEY.into(),
                graspmap::log::content_checksum(
                    written
                        .iter()
                        .map(|(t, q, l, d)| (t.as_str(), *q, *l, d.as_slice())),
                    attachments.iter().map(|a| (a.name.as_str(), &a.data[..])),
                ),
            );
        }
        w.write_metadata(&md).unwrap();
    }
    for a in &attachments {
        w.attach(&mcap::Attachment {
            log_time: a.log_time,
            create_time: a.create_time,
            name: a.name.clone(),
            media_type: a.media_type.clone(),
            data: Cow::Owned(a.data.to_vec()),
        })
        .unwrap();
    }
    w.finish().unwrap();
}

#[test]
fn every_trial_of_a_small_sweep_replays_bit_identically_from_the_log_alone() {
    let logs = small_sweep_logs("replay_all");
    assert_eq!(logs.len(), 4);
    let dir = logs[0].parent().unwrap();
    for l in &logs {
        let (code, out, err) = graspmap_in(
            dir,
            &[
                "--hands-dir",
                "/nonexistent",
                "replay",
                l.to_str().unwrap(),
                "--verify",
            ],
        );
        assert_eq!(code, 0, "{}: {out}{err}", l.display());
        assert!(out.contains("bit-identical"), "{out}");
    }
}

#[test]
fn an_altered_contact_message_fails_verification_and_is_named() {
    let logs = small_sweep_logs("replay_altered");
    let grasp = with_contacts(&logs);
    let bad = grasp.with_file_name("altered.mcap");
    let edit = |topic: &str, _: u32, data: &[u8]| {
        if topic != "/contacts" {
            return data.to_vec();
        }
        let mut v: serde_json::Value = serde_json::from_slice(data).unwrap();
        let f = v["contacts"][0]["force_n"].as_f64().unwrap();
        v["contacts"][0]["force_n"] = serde_json::json!(f + 1.0);
        serde_json::to_vec(&v).unwrap()
    };
    // Altered without updating the content checksum: reported as an altered log.
    let forged = grasp.with_file_name("forged.mcap");
    rewrite(grasp, &forged, false, edit);
    let (code, _, err) = graspmap_in(
        forged.parent().unwrap(),
        &["replay", forged.to_str().unwrap(), "--verify"],
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("forged.mcap") && err.contains("content checksum"),
        "{err}"
    );
    // Resealed (a consistent but different log): verification names the divergence.
    rewrite(grasp, &bad, true, edit);
    let (code, out, _) = graspmap_in(
        bad.parent().unwrap(),
        &["replay", bad.to_str().unwrap(), "--verify"],
    );
    assert_eq!(code, 1, "{out}");
    assert!(
        out.contains("channel /contacts") && out.contains(".contacts[0].force_n"),
        "{out}"
    );
    // The unaltered copy still verifies through the library as well.
    let logged = read_log(&logs[0]).unwrap();
    let r = replay(&logged, &Changes::default()).unwrap();
    assert_eq!(graspmap::replay::compare_logs(&logged, &r.log), None);
    // Metadata and attachments are compared too (the writer's versions are reported apart).
    let mut m = r.log.clone();
    m.attachments.push(("notes.txt".into(), b"x".to_vec()));
    let d = graspmap::replay::compare_logs(&logged, &m).expect("an extra attachment differs");
    assert_eq!(
        (d.topic.as_str(), d.field.as_str()),
        ("(attachments)", "names")
    );
    let mut m = r.log.clone();
    m.attachments[0].1.push(b' ');
    let d = graspmap::replay::compare_logs(&logged, &m).expect("attachment bytes differ");
    assert_eq!(d.field, logged.attachments[0].0);
    let mut m = r.log.clone();
    m.metadata.insert("config_hash".into(), "0000".into());
    let d = graspmap::replay::compare_logs(&logged, &m).expect("metadata differs");
    assert_eq!(
        (d.topic.as_str(), d.field.as_str()),
        ("(metadata)", "config_hash")
    );
    let mut m = r.log.clone();
    m.metadata.insert("graspmap_version".into(), "0.0.0".into());
    assert_eq!(
        graspmap::replay::compare_logs(&logged, &m),
        None,
        "versions are notes, not divergences"
    );
    // A log written before a parameter existed lacks it, meaning its default: the same
    // physics, not a divergence; a parameter with another value is one.
    let sim: serde_json::Value = serde_json::from_str(&logged.metadata["sim_params"]).unwrap();
    let mut older = sim.clone();
    older
        .as_object_mut()
        .unwrap()
        .remove("friction_in_bias_pass");
    let mut m = r.log.clone();
    m.metadata.insert("sim_params".into(), older.to_string());
    assert_eq!(graspmap::replay::compare_logs(&m, &r.log), None);
    let mut other = sim;
    other["internal_pgs_iterations"] = serde_json::json!(2);
    m.metadata.insert("sim_params".into(), other.to_string());
    let d = graspmap::replay::compare_logs(&m, &r.log).expect("another parameter value differs");
    assert_eq!(
        (d.topic.as_str(), d.field.as_str()),
        ("(metadata)", "sim_params")
    );
}

#[test]
fn broken_and_foreign_files_are_clear_errors() {
    let logs = small_sweep_logs("replay_bad");
    let d = logs[0].parent().unwrap().to_path_buf();
    let empty = write(&d, "empty.mcap", "");
    assert!(read_log(&empty)
        .unwrap_err()
        .to_string()
        .contains("empty file"));
    let bytes = std::fs::read(&logs[0]).unwrap();
    let cut = d.join("truncated.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let e = read_log(&cut).unwrap_err().to_string();
    assert!(e.contains("truncated.mcap"), "{e}");
    // A flipped bit anywhere in a chunk's compressed records is a clear error, never an abort:
    // before the chunks were checked first, one such flip decompressed to a record length of
    // 3.2e18 bytes, which the mcap reader tried to allocate.
    let (start, end) = first_chunk_records(&bytes);
    let flips = 97;
    for k in 0..flips {
        let mut b = bytes.clone();
        let at = start + (end - start) * k / flips;
        b[at] ^= 1 << (k % 8);
        let e = graspmap::log::read::parse_log(&b, Path::new("flipped.mcap"))
            .err()
            .unwrap_or_else(|| panic!("a bit flipped at byte {at} went unnoticed"))
            .to_string();
        assert!(
            e.contains("flipped.mcap") && e.contains("corrupt"),
            "byte {at}: {e}"
        );
    }
    let text = write(&d, "text.mcap", "hello, not mcap");
    assert!(read_log(&text)
        .unwrap_err()
        .to_string()
        .contains("text.mcap"));
    // A valid MCAP from someone else.
    let foreign = d.join("foreign.mcap");
    {
        let mut w = mcap::WriteOptions::new()
            .create(std::io::BufWriter::new(
                std::fs::File::create(&foreign).unwrap(),
            ))
            .unwrap();
        let s = w
            .add_schema("x.Y", "jsonschema", br#"{"type":"object"}"#)
            .unwrap();
        let c = w.add_channel(s, "/foo", "json", &BTreeMap::new()).unwrap();
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: c,
                sequence: 1,
                log_time: 0,
                publish_time: 0,
            },
            b"{}",
        )
        .unwrap();
        w.finish().unwrap();
    }
    assert!(read_log(&foreign)
        .unwrap_err()
        .to_string()
        .contains("not a graspmap log"));
    // graspmap metadata but a channel with the wrong schema.
    let wrong = d.join("wrong_schema.mcap");
    {
        let bytes = std::fs::read(&logs[0]).unwrap();
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        let mut w = mcap::WriteOptions::new()
            .create(std::io::BufWriter::new(
                std::fs::File::create(&wrong).unwrap(),
            ))
            .unwrap();
        let s = w
            .add_schema("not.Trial", "jsonschema", br#"{"type":"object"}"#)
            .unwrap();
        let c = w
            .add_channel(s, "/trial", "json", &BTreeMap::new())
            .unwrap();
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: c,
                sequence: 1,
                log_time: 0,
                publish_time: 0,
            },
            b"{}",
        )
        .unwrap();
        for mi in &summary.metadata_indexes {
            w.write_metadata(&mcap::read::metadata(&bytes, mi).unwrap())
                .unwrap();
        }
        w.finish().unwrap();
    }
    assert!(read_log(&wrong)
        .unwrap_err()
        .to_string()
        .contains("wrong schema"));
    let (code, _, err) = graspmap_in(&d, &["replay", "truncated.mcap", "--verify"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("truncated.mcap"), "{err}");
}

#[test]
fn what_if_replay_records_the_change_and_export_works() {
    let logs = small_sweep_logs("replay_whatif");
    let l = with_contacts(&logs);
    let d = l.parent().unwrap();
    let out = d.join("whatif.mcap");
    let (code, text, err) = graspmap_in(
        d,
        &[
            "replay",
            l.to_str().unwrap(),
            "--object-error",
            "5cm@90deg",
            "--param",
            "hand_friction=0.5",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert_eq!(code, 0, "{text}{err}");
    let new = read_log(&out).unwrap();
    let ch = &new.metadata["replay_changes"];
    assert!(
        ch.contains("object_error=50mm@90deg") && ch.contains("hand_friction=0.5"),
        "{ch}"
    );
    assert!(new.metadata["sim_params"].contains("\"hand_friction\":0.5"));
    // A what-if hand from a user's folder outside any hands/ tree: its log attaches the hand
    // under its role (hands/<folder>/…), so that log replays and verifies on its own.
    let mine = copy_hand("barrett", &d.join("my_hands")).with_file_name("my_barrett");
    std::fs::rename(d.join("my_hands/barrett"), &mine).unwrap();
    let out2 = d.join("whatif_hand.mcap");
    let (code, text, err) = graspmap_in(
        d,
        &[
            "replay",
            l.to_str().unwrap(),
            "--hand",
            mine.to_str().unwrap(),
            "--out",
            out2.to_str().unwrap(),
        ],
    );
    assert_eq!(code, 0, "{text}{err}");
    let names: Vec<String> = read_log(&out2)
        .unwrap()
        .attachments
        .iter()
        .map(|(n, _)| n.clone())
        .collect();
    assert!(
        names.contains(&"hands/my_barrett/hand.json".to_string()),
        "{names:?}"
    );
    let (code, text, err) = graspmap_in(d, &["replay", out2.to_str().unwrap(), "--verify"]);
    assert_eq!(code, 0, "the what-if log replays alone: {text}{err}");
    assert!(text.contains("bit-identical"), "{text}");
    let (code, _, err) = graspmap_in(d, &["replay", l.to_str().unwrap(), "--param", "no_such=1"]);
    assert_eq!(code, 2);
    assert!(err.contains("no_such"), "{err}");
    let (code, csv, _) = graspmap_in(
        d,
        &[
            "export",
            l.to_str().unwrap(),
            "--what",
            "joints",
            "--format",
            "csv",
        ],
    );
    assert_eq!(code, 0);
    let rows = csv.lines().count();
    let logged = read_log(l).unwrap();
    let n = logged
        .messages
        .iter()
        .filter(|m| m.topic == "/joint_states")
        .count();
    assert!(
        csv.starts_with("t,") && rows == n + 1,
        "{rows} rows for {n} messages"
    );
    let (code, json, _) = graspmap_in(
        d,
        &[
            "export",
            l.to_str().unwrap(),
            "--what",
            "contacts",
            "--format",
            "json",
        ],
    );
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert!(!v[0]["contacts"].as_array().unwrap().is_empty());
    // The wrist sensor: one row per trace sample; the departure is |force - tare|, and the
    // settled hand reads its weight (tare) before the approach.
    let (code, csv, _) = graspmap_in(d, &["export", l.to_str().unwrap(), "--what", "wrist"]);
    assert_eq!(code, 0);
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|r| r.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert!(
        csv.starts_with("t,fx_n,fy_n,fz_n,tx_nm,ty_nm,tz_nm,departure_n\n") && rows.len() == n,
        "{} rows for {n} trace samples: {csv}",
        rows.len()
    );
    let trial_msg = logged
        .messages
        .iter()
        .find(|m| m.topic == "/trial")
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&trial_msg.data).unwrap();
    let tare: Vec<f64> = (0..3)
        .map(|i| v["trial"]["execution"]["wrist_tare"][i].as_f64().unwrap())
        .collect();
    for r in &rows {
        let f = (0..3)
            .map(|i| (r[i + 1] - tare[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(
            (f - r[7]).abs() < 1e-3,
            "departure {} vs |f - tare| {f}",
            r[7]
        );
    }
    assert!(
        rows[0][3] > 10.0 && rows.iter().any(|r| r[7] > 1.0),
        "{csv}"
    );
    let (code, text, _) = graspmap_in(d, &["inspect", l.to_str().unwrap()]);
    assert_eq!(code, 0);
    assert!(
        text.contains("/joint_states") && text.contains("barrett/"),
        "{text}"
    );
}

#[test]
fn replay_never_writes_to_its_inputs() {
    // Used to truncate every file of the hand folder (copied onto itself) and to let --out name
    // the log being replayed.
    let logs = small_sweep_logs("replay_inputs_read_only");
    let l = &logs[0];
    let d = l.parent().unwrap();
    let hand = copy_hand("karlsruhe", &d.join("myhands"));
    let before: Vec<(PathBuf, Vec<u8>)> = std::fs::read_dir(&hand)
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            let b = std::fs::read(&p).unwrap();
            (p, b)
        })
        .collect();
    let (code, text, err) = graspmap_in(
        d,
        &[
            "replay",
            l.to_str().unwrap(),
            "--hand",
            hand.to_str().unwrap(),
        ],
    );
    assert_eq!(code, 0, "{text}{err}");
    assert!(text.contains("hand="), "{text}");
    for (p, b) in &before {
        assert_eq!(&std::fs::read(p).unwrap(), b, "{} changed", p.display());
    }
    let log_before = std::fs::read(l).unwrap();
    let same_file = d.join(".").join(l.file_name().unwrap());
    let (code, _, err) = graspmap_in(
        d,
        &[
            "replay",
            l.to_str().unwrap(),
            "--param",
            "hand_friction=0.5",
            "--out",
            same_file.to_str().unwrap(),
        ],
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("is the log being replayed"), "{err}");
    assert_eq!(std::fs::read(l).unwrap(), log_before);
}
