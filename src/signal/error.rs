//! Errors of the signal layer. Every variant names the file (or parameter) and what is wrong,
//! so that the CLI can print one clear line and exit non-zero.

use std::path::PathBuf;

/// What can go wrong reading, writing or processing a signal.
#[derive(Debug, thiserror::Error)]
pub enum SignalError {
    /// The file could not be opened, read or written.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The file was read but its content is not what its format promises.
    #[error("{path}: {problem}")]
    Malformed { path: PathBuf, problem: String },
    /// A parameter (sample rate, channel count, mains frequency …) is out of range.
    #[error("invalid {name} = {value}: {reason}")]
    InvalidParameter {
        name: &'static str,
        value: String,
        reason: String,
    },
}

impl SignalError {
    /// Shorthand for a malformed-content error on `path`.
    pub fn malformed(path: impl Into<PathBuf>, problem: impl Into<String>) -> Self {
        SignalError::Malformed {
            path: path.into(),
            problem: problem.into(),
        }
    }

    /// Shorthand for an I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        SignalError::Io {
            path: path.into(),
            source,
        }
    }

    /// Shorthand for an out-of-range parameter.
    pub fn invalid(name: &'static str, value: impl ToString, reason: impl Into<String>) -> Self {
        SignalError::InvalidParameter {
            name,
            value: value.to_string(),
            reason: reason.into(),
        }
    }
}
