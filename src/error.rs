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
    /// The physics produced something unusable (NaN, blow-up).
    #[error("simulation: {0}")]
    Sim(String),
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
