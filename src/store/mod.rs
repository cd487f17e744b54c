//! The store: myoteleop's only persistent state, and the only module that touches sled.
//!
//! One sled database (a folder, `myoteleop.db` in the data directory) holds users, study days,
//! collection sessions with their trials and kept heatmap windows, recalibration events, donning
//! checks, vocabulary decisions, trained models, Motion Test results, robot task trials, teleoperation demonstrations (learned mode switching) and the SUS /
//! NASA-TLX questionnaires answered after task trials. Raw recordings (`.rhd`) stay outside, in
//! the data directory's `recordings/`; sessions refer to them by relative path.
//!
//! Guarantees the rest of the program builds on:
//! - **Durable writes.** Every write is fsynced before it returns; [`Store::commit_trial`]
//!   stores a trial and all its windows in one transaction, so after a crash (kill -9, power)
//!   a trial is either complete or absent.
//! - **One process.** sled locks the database file; a second opener gets
//!   [`StoreError::InUse`] at once.
//! - **Versioned schema.** A newer database is refused, an older one migrated
//!   ([`schema`] documents the keyspace, encodings and migrations).
//! - **No panics on bad data.** A value that does not decode is [`StoreError::Corrupt`].
//! - **Private files.** On unix the database folder is 0700 and its files 0600.
//!
//! The typed API is [`Store`]; [`export_user`] writes a user's data as CSV/JSON.

mod db;
mod demonstrations;
pub mod error;
pub mod export;
mod models;
mod motion_tests;
mod questionnaires;
pub mod records;
pub mod schema;
mod sessions;
mod task_trials;
pub mod text;
mod users;
mod vocab;

pub use db::{LOCK_RETRY_BUDGET, Store};
pub use demonstrations::demonstration_key;
pub use error::StoreError;
pub use export::{ExportSummary, export_user};
pub use models::{
    ModelActivation, ModelMetrics, ModelRecord, Normalisation, NormalisationSource, TrainingScope,
};
pub use motion_tests::{ContactRest, GestureMotionResult, MotionTestRecord, MotionTestTotals};
pub use questionnaires::{QuestionnaireRecord, Respondent};
pub use records::{
    CollectionSession, Day, DonningRecord, EffortBand, Heatmap, ModelId, Phase, RecalibrationEvent,
    RecalibrationReason, SessionId, SessionKind, SessionStatus, Trial, User, validate_user_id,
};
pub use schema::SCHEMA_VERSION;
pub use task_trials::{ModeChangeLog, Pilot, StopLog, TaskTrialRecord};
pub use vocab::{ScreeningWindows, VocabDecision};
