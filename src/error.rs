//! Library error type. Every variant names the file (and where it applies the element) so a
//! user can find the problem without a debugger; `main` prints the chain with `{:#}`.

use std::path::{Path, PathBuf};

/// Errors from loading, compiling and simulating. Library code never panics on bad input.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// An I/O failure on a named file.
    #[error("{}: {err}", path.display())]
    Io {
        /// The file that could not be read or written.
        path: PathBuf,
        /// The underlying error.
        err: std::io::Error,
    },
    /// A file that parses but whose content is wrong: names the element and the reason.
    #[error("{}: {element}: {reason}", path.display())]
    Invalid {
        /// The file holding the element.
        path: PathBuf,
        /// e.g. `joint 'f1_j2'`.
        element: String,
        /// What is wrong, with the offending values.
        reason: String,
    },
    /// A file that does not parse (bad XML or JSON, unknown field).
    #[error("{}: {reason}", path.display())]
    Parse {
        /// The file that failed to parse.
        path: PathBuf,
        /// The parser's message.
        reason: String,
    },
    /// A bad command-line or API argument (unknown hand, preshape, grasp).
    #[error("{0}")]
    Usage(String),
    /// The physics produced something unusable (NaN, blow-up, an engine panic).
    #[error("simulation: {0}")]
    Sim(String),
    /// An output could not be encoded (JSON, MCAP, plot): names what was being written.
    #[error("encoding {what}: {reason}")]
    Encode {
        /// What was being encoded, e.g. `the MCAP log of barrett/pinch/none/r0`.
        what: String,
        /// The encoder's message.
        reason: String,
    },
}

/// Result alias used throughout the library.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// Shorthand for [`Error::Invalid`].
    pub fn invalid(path: &Path, element: impl Into<String>, reason: impl Into<String>) -> Self {
        Error::Invalid {
            path: path.to_path_buf(),
            element: element.into(),
            reason: reason.into(),
        }
    }
    /// Shorthand for [`Error::Parse`].
    pub fn parse(path: &Path, reason: impl std::fmt::Display) -> Self {
        Error::Parse {
            path: path.to_path_buf(),
            reason: reason.to_string(),
        }
    }
}

impl Error {
    /// Shorthand for [`Error::Encode`].
    pub fn encode(what: impl Into<String>, reason: impl std::fmt::Display) -> Self {
        Error::Encode {
            what: what.into(),
            reason: reason.to_string(),
        }
    }
}

/// Pretty JSON of `v`; an encoding failure is an error naming `what`.
pub fn to_json_pretty<T: serde::Serialize + ?Sized>(v: &T, what: &str) -> Result<String> {
    serde_json::to_string_pretty(v).map_err(|e| Error::encode(what, e))
}

/// Compact JSON of `v`; an encoding failure is an error naming `what`.
pub fn to_json<T: serde::Serialize + ?Sized>(v: &T, what: &str) -> Result<String> {
    serde_json::to_string(v).map_err(|e| Error::encode(what, e))
}

/// Reads a whole file, attaching its path to any I/O error.
pub fn read_to_string(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|err| Error::Io {
        path: path.to_path_buf(),
        err,
    })
}

/// Parses a JSON file into `T`; unknown fields are rejected by the types' serde attributes.
pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = read_to_string(path)?;
    serde_json::from_str(&text).map_err(|e| Error::parse(path, e))
}

/// The I/O error of `path`.
pub fn io_err(path: &Path, err: std::io::Error) -> Error {
    Error::Io {
        path: path.to_path_buf(),
        err,
    }
}

/// Inputs are read-only: an output path (given by `flag`, e.g. `--out`) must not be an input,
/// however the path is spelled (compared after resolving it: `./s1/`, symlinks). `what` names
/// the input in the error.
pub fn refuse_input_as_output(flag: &str, out: &Path, input: &Path, what: &str) -> Result<()> {
    let same = match (std::fs::canonicalize(out), std::fs::canonicalize(input)) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    if same {
        return Err(Error::Usage(format!(
            "{flag} {} is {what}; inputs are never overwritten",
            out.display()
        )));
    }
    Ok(())
}

/// `p` made absolute with symlinks resolved in the part that exists; the part not yet created
/// is appended lexically (it cannot hold symlinks), so a new output path is judged by where it
/// would be created.
pub fn resolved_path(p: &Path) -> Option<PathBuf> {
    use std::path::Component;
    let abs = if p.is_absolute() {
        p.to_path_buf()
    } else {
        std::env::current_dir().ok()?.join(p)
    };
    let comps: Vec<Component> = abs.components().collect();
    for k in (1..=comps.len()).rev() {
        let prefix: PathBuf = comps[..k].iter().collect();
        if let Ok(mut c) = std::fs::canonicalize(&prefix) {
            for comp in &comps[k..] {
                match comp {
                    Component::ParentDir => {
                        c.pop();
                    }
                    Component::Normal(s) => c.push(s),
                    _ => {}
                }
            }
            return Some(c);
        }
    }
    None
}

/// Refuses an output path that is one of `inputs` or lies inside a folder holding one of them
/// (a hand folder, the scenes or objects folder) or inside one of `folders` (the hands folder):
/// a command never writes where it reads. `flag` names the output in the error (`--out`).
/// Compared after resolving both (symlinks, `..`, relative spellings), never as strings.
pub fn refuse_output_among_inputs<'a>(
    flag: &str,
    out: &Path,
    inputs: impl IntoIterator<Item = &'a Path>,
    folders: &[&Path],
) -> Result<()> {
    let Some(o) = resolved_path(out) else {
        return Ok(());
    };
    let inputs = inputs.into_iter().map(|i| (i, false));
    for (i, is_folder) in inputs.chain(folders.iter().map(|f| (*f, true))) {
        let Ok(ic) = std::fs::canonicalize(i) else {
            continue;
        };
        let dir = if is_folder {
            ic.as_path()
        } else {
            ic.parent().unwrap_or(&ic)
        };
        if o == ic || o.starts_with(dir) {
            return Err(Error::Usage(format!(
                "{flag} {} lies in {}, a folder this command reads its inputs from ({}); \
                 write outputs elsewhere",
                out.display(),
                dir.display(),
                i.display()
            )));
        }
    }
    Ok(())
}

/// Writes `bytes` to `path` atomically: a temp file in the same folder, then a rename, so a
/// reader (or a resumed run) never sees a half-written file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = path.with_extension(format!(
        "{}.tmp",
        path.extension().and_then(|e| e.to_str()).unwrap_or("")
    ));
    // A failed write names the file asked for (the temp file is ours, not the user's).
    std::fs::write(&tmp, bytes).map_err(|e| io_err(path, e))?;
    std::fs::rename(&tmp, path).map_err(|e| io_err(path, e))
}
