//! The records the store keeps. Field names are part of the on-disk format (postcard encodes
//! fields in declaration order) and of the exports: change them only with a schema migration.

use std::collections::BTreeMap;
use std::fmt;

use chrono::NaiveDate;
use serde::{Deserialize, Serialize};

use crate::control::{ModeMapping, StabilityParams};
use crate::gesture::Gesture;
use crate::profile::ProfileTemplate;
use crate::signal::{Arm, CHANNELS_PER_ARM};

use super::error::StoreError;

/// Collection session id, allocated by the store: 1, 2, 3… per database, never reused.
pub type SessionId = u64;
/// Model id, allocated by the store per database (models arrive in a later issue).
pub type ModelId = u64;

/// Longest pseudonymous user id.
pub const MAX_USER_ID_LEN: usize = 32;

/// Checks a pseudonymous user id: 1–32 of `[A-Za-z0-9_-]`. Ids are key components, so they must
/// never contain the `\0` separator; keeping them short and plain also keeps names out of them.
pub fn validate_user_id(id: &str) -> Result<(), StoreError> {
    let ok = !id.is_empty()
        && id.len() <= MAX_USER_ID_LEN
        && id
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-');
    if ok {
        Ok(())
    } else {
        Err(StoreError::InvalidUserId { id: id.to_string() })
    }
}

/// A person who calibrates and uses myoteleop, identified only by a pseudonym.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct User {
    /// Pseudonymous id, `[A-Za-z0-9_-]{1,32}`.
    pub id: String,
    pub display_name: String,
    /// Name of the profile template the user was created from.
    pub template: String,
    /// RFC 3339.
    pub created_utc: String,
    pub arms: Vec<Arm>,
    pub vocabulary: BTreeMap<Arm, Vec<Gesture>>,
    /// Latest MVC RMS per arm and gesture, µV.
    pub mvc_reference_uv: BTreeMap<Arm, BTreeMap<Gesture, f32>>,
    pub mapping: ModeMapping,
    pub stability: StabilityParams,
    /// The model each arm decodes with.
    pub active_model: BTreeMap<Arm, ModelId>,
    /// Live trials switch modes automatically unless the clinician chooses otherwise (from
    /// the profile; schema v2).
    pub auto_mode_switching: bool,
}

impl User {
    /// A new user configured from a template (no MVC reference, no model yet).
    pub fn from_template(
        id: &str,
        display_name: &str,
        t: &ProfileTemplate,
        created_utc: String,
    ) -> Result<User, StoreError> {
        validate_user_id(id)?;
        Ok(User {
            id: id.to_string(),
            display_name: display_name.to_string(),
            template: t.name.clone(),
            created_utc,
            arms: t.arms.clone(),
            vocabulary: t.vocabulary.clone(),
            mvc_reference_uv: BTreeMap::new(),
            mapping: t.mapping.clone(),
            stability: t.stability,
            active_model: BTreeMap::new(),
            auto_mode_switching: t.auto_mode_switching,
        })
    }
}

/// Study phase of a day: exploratory (symmetric vocabulary) or standardized (the paper's 5 + 3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Phase {
    Exploratory,
    Standardized,
}

/// One calendar day of a user's study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Day {
    pub date: NaiveDate,
    pub phase: Phase,
    pub notes: String,
}

/// What a collection session records.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SessionKind {
    /// Cued training data, in an effort band.
    Collection,
    /// One maximum voluntary contraction per gesture.
    Mvc,
    /// Extra data for the gestures with the lowest online accuracy.
    TargetedRecollection,
    /// Every catalog gesture on every arm, to choose a vocabulary from. Last, so records
    /// encoded before it existed keep their variant numbers.
    Screening,
}

impl SessionKind {
    /// Kebab-case name, as in files.
    pub fn name(self) -> &'static str {
        match self {
            SessionKind::Collection => "collection",
            SessionKind::Mvc => "mvc",
            SessionKind::TargetedRecollection => "targeted-recollection",
            SessionKind::Screening => "screening",
        }
    }
}

/// Where a session stands. Only an in-progress session accepts trials.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SessionStatus {
    InProgress,
    Completed,
    Aborted,
}

impl SessionStatus {
    /// Kebab-case name, as in files.
    pub fn name(self) -> &'static str {
        match self {
            SessionStatus::InProgress => "in-progress",
            SessionStatus::Completed => "completed",
            SessionStatus::Aborted => "aborted",
        }
    }
}

impl fmt::Display for SessionStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Target effort range, percent of MVC RMS (the paper alternates 15–30 and 20–40).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EffortBand {
    pub low_pct: f32,
    pub high_pct: f32,
}

/// One cue-based collection (or MVC) session.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CollectionSession {
    /// Assigned by [`Store::begin_session`](super::Store::begin_session).
    pub id: SessionId,
    pub user: String,
    pub date: NaiveDate,
    /// 1-based position among the user's sessions that day; assigned by the store.
    pub seq_in_day: u32,
    pub kind: SessionKind,
    /// Protocol name.
    pub protocol: String,
    /// Snapshot of the protocol file, so the session stays interpretable if the file changes.
    pub protocol_toml: String,
    pub effort_band: Option<EffortBand>,
    /// Cued gestures, in protocol order.
    pub gestures: Vec<Gesture>,
    pub planned_trials: u32,
    pub status: SessionStatus,
    pub started_utc: String,
    pub ended_utc: Option<String>,
    /// `.rhd` path relative to the data dir.
    pub recording: Option<String>,
    pub sample_rate_hz: f64,
    pub notes: String,
}

/// One cued trial, committed when its hold ends.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trial {
    /// 0-based within the session, in commit order.
    pub index: u32,
    pub set: u32,
    pub rep: u32,
    /// The cued gesture.
    pub gesture: Gesture,
    /// Per arm: the cued gesture if in that arm's vocabulary, else rest.
    pub labels: BTreeMap<Arm, Gesture>,
    pub cue_start_ms: u64,
    pub hold_start_ms: u64,
    pub hold_end_ms: u64,
    /// Session-relative start of the kept (trained-on) part of the hold.
    pub kept_start_ms: u64,
    /// Start of the kept part, in samples of the session recording.
    pub kept_start_sample: u64,
    pub effort_pct_mvc: BTreeMap<Arm, f32>,
    pub in_band: bool,
    /// This trial repeats trial N.
    pub redo_of: Option<u32>,
    pub marked_for_redo: bool,
}

/// One 40 ms window: 256 RMS values in µV, left arm channels 0..128 then right arm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Heatmap(pub Vec<f32>);

impl Heatmap {
    /// Values in one heatmap (both arms).
    pub const LEN: usize = 2 * CHANNELS_PER_ARM;

    /// One arm's 128 values (empty if the heatmap is short).
    pub fn arm(&self, arm: Arm) -> &[f32] {
        self.0.get(arm.channels()).unwrap_or(&[])
    }
}

/// Why the sleeves were re-calibrated mid-day.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RecalibrationReason {
    SleeveShift,
    Impedance,
    Fatigue,
    Other,
}

/// The outcome of one donning check: what was confirmed, how every electrode was judged, and
/// whether collection was allowed — by a passed check or by an override with its reason.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DonningRecord {
    pub user: String,
    pub date: NaiveDate,
    pub at_utc: String,
    pub checklist: Vec<crate::protocol::donning::ChecklistItem>,
    /// One verdict per channel (256), left arm first.
    pub verdicts: Vec<crate::signal::quality::ContactVerdict>,
    pub bad_per_arm: Vec<usize>,
    pub passed: bool,
    /// Set when the clinician let collection start despite a failed check.
    pub override_reason: Option<String>,
}

/// A recalibration, logged so accuracy drops can be explained later.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecalibrationEvent {
    pub user: String,
    pub date: NaiveDate,
    pub at_utc: String,
    pub reason: RecalibrationReason,
    pub note: String,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn user_ids_are_plain_pseudonyms() {
        for ok in ["a", "P01", "a-b_c", &"x".repeat(32)] {
            assert!(validate_user_id(ok).is_ok(), "{ok}");
        }
        for bad in ["", "a b", "a\0b", "é", "a/b", &"x".repeat(33)] {
            let e = validate_user_id(bad).unwrap_err();
            assert!(e.to_string().contains("invalid user id"), "{e}");
        }
    }

    #[test]
    fn from_template_copies_the_configuration_and_checks_the_id() {
        let t = ProfileTemplate::builtin("study-participant").unwrap();
        let u = User::from_template("p01", "P 01", &t, "2025-01-01T00:00:00Z".into()).unwrap();
        assert_eq!(u.template, t.name);
        assert_eq!(u.vocabulary, t.vocabulary);
        assert_eq!(u.arms, t.arms);
        assert!(u.active_model.is_empty() && u.mvc_reference_uv.is_empty());
        assert!(User::from_template("p 01", "x", &t, String::new()).is_err());
    }

    #[test]
    fn enums_use_the_file_names() {
        let j = serde_json::to_string(&(
            Phase::Standardized,
            SessionKind::TargetedRecollection,
            SessionStatus::InProgress,
            RecalibrationReason::SleeveShift,
        ))
        .unwrap();
        assert_eq!(
            j,
            r#"["standardized","targeted-recollection","in-progress","sleeve-shift"]"#
        );
    }

    #[test]
    fn session_kinds_keep_their_postcard_numbers() {
        // records written before Screening existed must decode unchanged
        for (k, n) in [
            (SessionKind::Collection, 0u8),
            (SessionKind::Mvc, 1),
            (SessionKind::TargetedRecollection, 2),
            (SessionKind::Screening, 3),
        ] {
            assert_eq!(postcard::to_stdvec(&k).unwrap(), vec![n], "{}", k.name());
        }
    }

    #[test]
    fn heatmap_arms_split_the_channels() {
        let h = Heatmap((0..256).map(|i| i as f32).collect());
        assert_eq!(h.arm(Arm::Left)[127], 127.0);
        assert_eq!(h.arm(Arm::Right)[0], 128.0);
        assert!(Heatmap(vec![1.0]).arm(Arm::Right).is_empty());
    }
}
