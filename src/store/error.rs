//! Store errors: each one line, naming the database, user or session concerned, so a clinician
//! can act on it without a stack trace.

use std::io;
use std::path::PathBuf;

use super::records::{SessionId, SessionStatus};

/// Everything the store can fail with.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// Another process (or another `Store::open` in this one) holds the database's lock.
    #[error("database {} is in use by another myoteleop process", path.display())]
    InUse { path: PathBuf },
    /// `--db` names something that is not a myoteleop database: a file, or a folder holding
    /// other files. Refused before anything is written there.
    #[error(
        "{} is {what}, not a myoteleop database; give --db a new or empty folder, or an \
         existing myoteleop database",
        path.display()
    )]
    NotADatabase { path: PathBuf, what: &'static str },
    /// sled could not open the database.
    #[error("cannot open database {}: {source}", path.display())]
    Open {
        path: PathBuf,
        #[source]
        source: sled::Error,
    },
    /// Written by a newer myoteleop; refusing protects its data from an older reader.
    #[error(
        "{}: database schema v{found} is newer than this myoteleop (v{supported}); upgrade myoteleop",
        path.display()
    )]
    NewerSchema {
        path: PathBuf,
        found: u32,
        supported: u32,
    },
    /// The stored schema metadata is inconsistent.
    #[error("database {}: {message}", path.display())]
    Schema { path: PathBuf, message: String },
    /// sled failed while reading or writing.
    #[error("database {}: {source}", path.display())]
    Db {
        path: PathBuf,
        #[source]
        source: sled::Error,
    },
    /// A file-system operation (directories, permissions, export files) failed.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: io::Error,
    },
    /// A stored value does not decode: the database is damaged or was written by other software.
    #[error(
        "corrupt {what} record at {key}: it does not decode; restore the database from a backup"
    )]
    Corrupt { what: &'static str, key: String },
    #[error("invalid user id '{id}': use 1-32 letters, digits, '_' or '-'")]
    InvalidUserId { id: String },
    #[error("user '{id}' already exists")]
    UserExists { id: String },
    #[error("no user '{id}' in the database")]
    UnknownUser { id: String },
    #[error("no session {id} in the database")]
    UnknownSession { id: SessionId },
    #[error("session {id} is {status}, not in progress: it takes no more trials")]
    SessionNotInProgress {
        id: SessionId,
        status: SessionStatus,
    },
    #[error("session {session} already has trial {index}")]
    TrialExists { session: SessionId, index: u32 },
    #[error("session {session} has no trial {index}")]
    UnknownTrial { session: SessionId, index: u32 },
    /// A record the caller passed breaks a rule of the store (the message says which).
    #[error("{0}")]
    Invalid(String),
}
