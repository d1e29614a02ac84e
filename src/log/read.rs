//! Reading trial logs: the messages, metadata and attachments of an MCAP file, checked (chunk
//! CRCs, schemas, the content checksum), and the models a log was run with, from its
//! attachments alone. Replay, pictures and reports read logs through here.

use crate::error::{io_err, Error, Result};
use crate::execute::TrialSpec;
use crate::log::CHANNELS;
use crate::model::Models;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One message of a log.
#[derive(Clone, Debug, PartialEq)]
pub struct LoggedMessage {
    /// Topic.
    pub topic: String,
    /// Sequence number within the channel.
    pub sequence: u32,
    /// Log time, ns.
    pub log_time: u64,
    /// JSON payload.
    pub data: Vec<u8>,
}

/// A graspmap trial log, read and checked.
#[derive(Clone, Debug)]
pub struct TrialLog {
    /// The file.
    pub path: PathBuf,
    /// `graspmap` metadata.
    pub metadata: BTreeMap<String, String>,
    /// Attachments: (name, bytes).
    pub attachments: Vec<(String, Vec<u8>)>,
    /// Messages in file order.
    pub messages: Vec<LoggedMessage>,
}

/// Reads a log; truncated, empty, foreign (not graspmap) and wrong-schema files are errors.
pub fn read_log(path: &Path) -> Result<TrialLog> {
    let bytes = std::fs::read(path).map_err(|e| io_err(path, e))?;
    parse_log(&bytes, path)
}

/// Largest uncompressed chunk accepted, bytes (graspmap writes chunks of a few hundred kB).
const MAX_CHUNK_BYTES: u64 = 1 << 30;

/// Decompresses every chunk within its declared size and checks its CRC before any of its
/// records is parsed. The mcap reader streams a chunk's records and checks the CRC only at the
/// chunk's end, so a flipped bit in the compressed data could first decompress to a record
/// length of exabytes, which it would try to allocate (an abort, not an error).
fn check_chunks(bytes: &[u8]) -> std::result::Result<(), String> {
    let reader = mcap::read::LinearReader::new(bytes).map_err(|e| format!("records: {e}"))?;
    for (i, r) in reader.enumerate() {
        let r = r.map_err(|e| format!("record {i} (corrupt or truncated): {e}"))?;
        let mcap::records::Record::Chunk { header, data } = r else {
            continue;
        };
        let size = header.uncompressed_size;
        if size > MAX_CHUNK_BYTES {
            return Err(format!(
                "record {i}: a chunk declares {size} bytes uncompressed (corrupt log)"
            ));
        }
        let raw = match header.compression.as_str() {
            "" => data.to_vec(),
            "zstd" => zstd::bulk::decompress(&data, size as usize).map_err(|e| {
                format!("record {i}: chunk does not decompress (corrupt log: its CRC cannot match): {e}")
            })?,
            other => return Err(format!("record {i}: unsupported chunk compression '{other}'")),
        };
        if raw.len() as u64 != size {
            return Err(format!(
                "record {i}: chunk decompresses to {} bytes, its header says {size} (corrupt log)",
                raw.len()
            ));
        }
        let crc = crc32fast::hash(&raw);
        if header.uncompressed_crc != 0 && crc != header.uncompressed_crc {
            return Err(format!(
                "record {i}: chunk CRC mismatch (stored {:08x}, computed {crc:08x}): corrupt log",
                header.uncompressed_crc
            ));
        }
    }
    Ok(())
}

/// Parses the bytes of a log; `path` names it in errors and in the result.
pub fn parse_log(bytes: &[u8], path: &Path) -> Result<TrialLog> {
    let bad = |r: String| Error::parse(path, r);
    if bytes.is_empty() {
        return Err(bad("empty file, not an MCAP log".into()));
    }
    let summary = mcap::Summary::read(bytes)
        .map_err(|e| bad(format!("not a readable MCAP file (truncated?): {e}")))?
        .ok_or_else(|| {
            bad("MCAP file without a summary section (truncated or not finished)".into())
        })?;
    let md_index = summary
        .metadata_indexes
        .iter()
        .find(|m| m.name == "graspmap")
        .ok_or_else(|| bad("not a graspmap log: no 'graspmap' metadata".into()))?;
    let metadata = mcap::read::metadata(bytes, md_index)
        .map_err(|e| bad(format!("metadata: {e}")))?
        .metadata;
    for key in [
        "sweep_spec",
        "trial_plan",
        "sim_params",
        "controller_params",
    ] {
        if !metadata.contains_key(key) {
            return Err(bad(format!("graspmap metadata lacks '{key}'")));
        }
    }
    check_chunks(bytes).map_err(bad)?;
    let mut messages = Vec::new();
    // Chunk CRCs are checked on every read: a flipped bit is a corrupt log, not a replay
    // divergence.
    let opts = enumset::enum_set!(mcap::read::Options::ValidateChunkCrcs);
    for m in mcap::MessageStream::new_with_options(bytes, opts)
        .map_err(|e| bad(format!("messages: {e}")))?
    {
        let m = m.map_err(|e| bad(format!("message stream (corrupt or truncated): {e}")))?;
        let want = CHANNELS
            .iter()
            .find(|(t, _)| *t == m.channel.topic)
            .map(|(_, s)| *s);
        let have = m
            .channel
            .schema
            .as_ref()
            .map(|s| s.name.clone())
            .unwrap_or_default();
        if want != Some(have.as_str()) {
            return Err(bad(format!("channel '{}' has schema '{have}', expected {:?}: wrong schema or not a graspmap log", m.channel.topic, want)));
        }
        messages.push(LoggedMessage {
            topic: m.channel.topic.clone(),
            sequence: m.sequence,
            log_time: m.log_time,
            data: m.data.to_vec(),
        });
    }
    let mut attachments = Vec::new();
    for a in &summary.attachment_indexes {
        let at = mcap::read::attachment(bytes, a)
            .map_err(|e| bad(format!("attachment '{}': {e}", a.name)))?;
        attachments.push((at.name.clone(), at.data.to_vec()));
    }
    if let Some(want) = metadata.get(crate::log::CONTENT_KEY) {
        let got = crate::log::content_checksum(
            messages
                .iter()
                .map(|m| (m.topic.as_str(), m.sequence, m.log_time, m.data.as_slice())),
            attachments.iter().map(|(n, d)| (n.as_str(), d.as_slice())),
        );
        if got != *want {
            return Err(bad(format!(
                "content checksum {got} does not match the {want} its writer recorded: the log was altered or is corrupt"
            )));
        }
    }
    Ok(TrialLog {
        path: path.to_path_buf(),
        metadata,
        attachments,
        messages,
    })
}

/// A private folder (random name, created exclusively, mode 0700) removed when dropped, on
/// success and on every error path.
pub struct TempDir(tempfile::TempDir);

impl TempDir {
    /// The folder.
    pub fn path(&self) -> &Path {
        self.0.path()
    }
}

/// Extracts the attachments into a private folder with their repository layout.
pub fn extract(log: &TrialLog) -> Result<TempDir> {
    let p = &log.path;
    let tmp = std::env::temp_dir();
    let dir = TempDir(
        tempfile::Builder::new()
            .prefix("graspmap-replay-")
            .tempdir_in(&tmp)
            .map_err(|e| io_err(&tmp, e))?,
    );
    for (name, data) in &log.attachments {
        if name.contains("..") || name.starts_with('/') {
            return Err(Error::parse(
                p,
                format!("attachment name '{name}' is not a relative path"),
            ));
        }
        let f = dir.path().join(name);
        if let Some(parent) = f.parent() {
            std::fs::create_dir_all(parent).map_err(|e| io_err(parent, e))?;
        }
        std::fs::write(&f, data).map_err(|e| io_err(&f, e))?;
    }
    Ok(dir)
}

/// The models and trial spec of a log, from the log alone (for pictures and reports).
pub fn logged_models(log: &TrialLog) -> Result<(Models, TrialSpec)> {
    // Only the trial plan is needed (a one-off trial's log has no sweep spec).
    let mut plan_json: Value = serde_json::from_str(&log.metadata["trial_plan"])
        .map_err(|e| Error::parse(&log.path, format!("metadata trial_plan: {e}")))?;
    if let Some(o) = plan_json.as_object_mut() {
        o.entry("hold_test").or_insert(Value::Bool(true));
    }
    let plan: TrialSpec = serde_json::from_value(plan_json)
        .map_err(|e| Error::parse(&log.path, format!("metadata trial_plan: {e}")))?;
    let dir = extract(log)?;
    let hand_dir = dir
        .path()
        .join("hands")
        .join(Path::new(&plan.hand).file_name().unwrap_or_default());
    let models = load_extracted(log, &dir, &plan.hand, hand_dir, &plan.scene)?;
    Ok((models, plan))
}

/// Rewrites an error about a file in the extraction folder to name the log and the attachment,
/// never the temporary folder.
pub fn in_log(log: &TrialLog, dir: &TempDir, e: Error) -> Error {
    let root = format!("{}/", dir.path().display());
    let msg = e.to_string();
    if msg.contains(&root) {
        Error::parse(&log.path, format!("attachment {}", msg.replace(&root, "")))
    } else {
        e
    }
}

/// Loads hand `hand` from `hand_dir` beside the human hand and scene `scene` of an extracted
/// log. Models keep their files' paths (writing a log attaches those files again); drawing and
/// reading need only the models, so `dir` may be removed after loading for those.
pub fn load_extracted(
    log: &TrialLog,
    dir: &TempDir,
    hand: &str,
    hand_dir: PathBuf,
    scene: &str,
) -> Result<Models> {
    let logged_hands = dir.path().join("hands");
    let mut models = Models::from_dirs(
        &[(hand.to_string(), hand_dir)],
        &logged_hands.join(crate::model::models::HUMAN),
    )
    .map_err(|e| in_log(log, dir, e))?;
    Models::scene_path(&dir.path().join("scenes"), scene)
        .and_then(|sc| models.add_scene(&sc))
        .map_err(|e| in_log(log, dir, e))?;
    Ok(models)
}
