//! The keyspace: which sled trees exist, how their keys are built, how values are encoded, and
//! how a database is brought to the current schema version.
//!
//! # Trees (schema v7)
//!
//! `\0` is a literal zero byte; `BE` is big-endian (so byte order = numeric order); `date` is
//! `YYYY-MM-DD` (ten ASCII bytes, years 0000–9999, so byte order = date order). User ids are
//! `[A-Za-z0-9_-]{1,32}` and never contain `\0`, so the prefix `user \0` selects exactly one
//! user: `a\0` matches neither `a-b\0…` nor `ab\0…`.
//!
//! | tree | key | value |
//! | --- | --- | --- |
//! | `meta` | `schema_version` | u32 BE |
//! | | `next_session_id`, `next_model_id` | u64 BE, next id to hand out (starts at 1) |
//! | | `tree/<name>` | UTF-8 description of the tree's key and value (one per tree below) |
//! | `users` | user id | postcard `User` |
//! | `days` | user `\0` date | postcard `Day` |
//! | `sessions` | SessionId u64 BE | postcard `CollectionSession` |
//! | `sessions_by_user_day` | user `\0` date `\0` seq_in_day u32 BE | SessionId u64 BE (index for range scans by user/day) |
//! | `trials` | SessionId u64 BE, trial index u32 BE | postcard `Trial` |
//! | `windows` | SessionId u64 BE, trial index u32 BE, window u32 BE | heatmap: 256 × f32 little-endian (1024 bytes), left arm 0..128 then right |
//! | `recalibrations` | user `\0` date `\0` seq u32 BE | postcard `RecalibrationEvent` |
//! | `donnings` | user `\0` date `\0` seq u32 BE | postcard `DonningRecord` (checklist, contact verdicts, gate, override reason) |
//! | `vocab_decisions` | user `\0` date `\0` seq u32 BE | postcard `VocabDecision` (arm, candidates, cosine-similarity matrix, average heatmaps, automatic and chosen sets, override reason, source sessions) |
//! | `models` | user `\0` arm (`left`/`right`) `\0` ModelId u64 BE | u32 BE n, postcard `ModelRecord` (n bytes: classes, normalisation, scope, day, metrics), then the safetensors weights |
//! | `motion_tests` | user `\0` date `\0` seq u32 BE | postcard `MotionTestRecord` (per arm and gesture: selection / completion time, completed, real-time accuracy; totals; classifier, stability parameters, timeout) |
//! | `task_trials` | user `\0` date `\0` seq u32 BE | postcard `TaskTrialRecord` (task, pilot, completed, time, mode switches and switching time, collisions, every command, mode change and stop, autonomy and its interventions, *(v4)* each arm's time held at rest by the contact gate) |
//! | `demonstrations` *(v2)* | user `\0` task `\0` index u32 BE | postcard `Demonstration` (paper 000: end-effector and goal poses over time, the user's mode class) |
//! | `questionnaires` | user `\0` date `\0` seq u32 BE | postcard `QuestionnaireRecord` (SUS / NASA-TLX after a task trial) |
//! | `model_activations` *(v6)* | user `\0` date `\0` seq u32 BE | postcard `ModelActivation` (arm, model, the model it replaced, when, the clinician's reason (v7); dated by the day the model decodes for) |
//!
//! Reserved trees are created empty at v1 (with their `meta` entry) so later issues add
//! records without a migration; their value formats are fixed by those issues.
//!
//! Range scans: a user's days, sessions and recalibrations are the prefix `user \0`; one day's
//! are `user \0 date \0`; a session's trials are `SessionId BE`; one trial's windows are
//! `SessionId BE, trial BE`. Every write the store makes is serialised in-process and the
//! database file is locked against other processes, so "next seq" is read-then-write safely.
//!
//! # Value encoding
//!
//! Records are [postcard](https://docs.rs/postcard): compact (varints, no field names; a
//! `Trial` is 39 bytes against 318 as JSON) and fast, which matters for the per-trial commit
//! and for reading ~3,600 trials back for training. Postcard is not self-describing, so any
//! change of a record's fields is a schema version bump with a migration below; exports are
//! JSON/CSV for humans and other tools. Heatmaps skip serde: 256 raw little-endian f32s are
//! lossless and need no decoding beyond a copy (a 4-second hold is 100 windows = 100 KiB; a
//! 75-trial session = 7.3 MiB of windows, ~12.8 MiB on disk with sled's log overhead, within
//! the 20 MB budget). f16 would halve that at ≤ 2^-11 (0.05 %) relative error; not adopted,
//! since f32 meets the size and open-time targets losslessly (benches/store.rs).
//!
//! # Versions and migrations
//!
//! `meta/schema_version` absent means v0 = an empty database. Opening runs every migration in
//! [`MIGRATIONS`] from the stored version up to [`SCHEMA_VERSION`], recording the new version
//! after each; migrations are idempotent so a crash mid-way is safe to re-run. A stored version
//! newer than [`SCHEMA_VERSION`] is refused.
//!
//! | from | to | what |
//! | --- | --- | --- |
//! | 0 | 1 | create the v1 trees and id counters |
//! | 1 | 2 | create `demonstrations` (and its `meta` description); users gain `auto_mode_switching` (false), task trials `autonomy` (teleop) and `assist` (zero counts) |
//! | 2 | 3 | Motion Test results gain `resting_arm_decisions` (0: not counted); rewritten in one transaction with the marker `meta/migrated/v3/motion_tests` |
//! | 3 | 4 | task trials gain `contact_rest_s` (`None`: not counted) |
//! | 4 | 5 | Motion Tests gain `contact_rest` (`None`: the test did not apply the contact gate) |
//! | 5 | 6 | create `model_activations` (empty: activations before v6 were not logged, so the review keeps its earlier rule for the days before an arm's first logged activation) |
//! | 6 | 7 | model activations gain `reason` (`None`: none given) |

use std::path::Path;

use chrono::{Datelike, NaiveDate};
use serde::Serialize;
use serde::de::DeserializeOwned;

use super::error::StoreError;
use super::records::{Heatmap, ModelId, SessionId};
use crate::signal::Arm;

/// The schema this build reads and writes.
pub const SCHEMA_VERSION: u32 = 7;

/// Tree names.
pub mod tree {
    pub const META: &str = "meta";
    pub const USERS: &str = "users";
    pub const DAYS: &str = "days";
    pub const SESSIONS: &str = "sessions";
    pub const SESSIONS_BY_USER_DAY: &str = "sessions_by_user_day";
    pub const TRIALS: &str = "trials";
    pub const WINDOWS: &str = "windows";
    pub const RECALIBRATIONS: &str = "recalibrations";
    pub const DONNINGS: &str = "donnings";
    pub const MODELS: &str = "models";
    pub const VOCAB_DECISIONS: &str = "vocab_decisions";
    pub const MOTION_TESTS: &str = "motion_tests";
    pub const TASK_TRIALS: &str = "task_trials";
    pub const QUESTIONNAIRES: &str = "questionnaires";
    pub const DEMONSTRATIONS: &str = "demonstrations";
    pub const MODEL_ACTIVATIONS: &str = "model_activations";
}

/// Keys of the `meta` tree.
pub mod meta_key {
    pub const SCHEMA_VERSION: &[u8] = b"schema_version";
    pub const NEXT_SESSION_ID: &[u8] = b"next_session_id";
    pub const NEXT_MODEL_ID: &[u8] = b"next_model_id";
    /// Followed by a tree name.
    pub const TREE_PREFIX: &[u8] = b"tree/";
}

/// One tree of the keyspace, as recorded in `meta/tree/<name>`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TreeSpec {
    pub name: &'static str,
    pub key: &'static str,
    pub value: &'static str,
    /// Schema version that created the tree.
    pub since: u32,
    /// Created empty for a later issue; nothing writes it yet.
    pub reserved: bool,
}

const fn spec(
    name: &'static str,
    key: &'static str,
    value: &'static str,
    reserved: bool,
) -> TreeSpec {
    spec_since(name, key, value, reserved, 1)
}

const fn spec_since(
    name: &'static str,
    key: &'static str,
    value: &'static str,
    reserved: bool,
    since: u32,
) -> TreeSpec {
    TreeSpec {
        name,
        key,
        value,
        since,
        reserved,
    }
}

/// Every tree of the current schema.
pub const TREES: &[TreeSpec] = &[
    spec(tree::META, "ascii name", "see schema docs", false),
    spec(tree::USERS, "user", "postcard User", false),
    spec(tree::DAYS, "user \\0 YYYY-MM-DD", "postcard Day", false),
    spec(
        tree::SESSIONS,
        "session u64be",
        "postcard CollectionSession",
        false,
    ),
    spec(
        tree::SESSIONS_BY_USER_DAY,
        "user \\0 YYYY-MM-DD \\0 seq u32be",
        "session u64be",
        false,
    ),
    spec(
        tree::TRIALS,
        "session u64be, trial u32be",
        "postcard Trial",
        false,
    ),
    spec(
        tree::WINDOWS,
        "session u64be, trial u32be, window u32be",
        "256 x f32le RMS uV (left 0..128, right)",
        false,
    ),
    spec(
        tree::RECALIBRATIONS,
        "user \\0 YYYY-MM-DD \\0 seq u32be",
        "postcard RecalibrationEvent",
        false,
    ),
    spec(
        tree::DONNINGS,
        "user \\0 YYYY-MM-DD \\0 seq u32be",
        "postcard DonningRecord",
        false,
    ),
    spec(
        tree::MODELS,
        "user \\0 arm \\0 model u64be",
        "u32be n, postcard ModelRecord (n bytes), safetensors weights",
        false,
    ),
    spec(
        tree::VOCAB_DECISIONS,
        "user \\0 YYYY-MM-DD \\0 seq u32be",
        "postcard VocabDecision",
        false,
    ),
    spec(
        tree::MOTION_TESTS,
        "user \\0 YYYY-MM-DD \\0 seq u32be",
        "postcard MotionTestRecord",
        false,
    ),
    spec(
        tree::TASK_TRIALS,
        "user \\0 YYYY-MM-DD \\0 seq u32be",
        "postcard TaskTrialRecord",
        false,
    ),
    spec(
        tree::QUESTIONNAIRES,
        "user \\0 YYYY-MM-DD \\0 seq u32be",
        "postcard QuestionnaireRecord",
        false,
    ),
    spec_since(
        tree::DEMONSTRATIONS,
        "user \\0 task \\0 index u32be",
        "postcard Demonstration",
        false,
        2,
    ),
    spec_since(
        tree::MODEL_ACTIVATIONS,
        "user \\0 YYYY-MM-DD \\0 seq u32be",
        "postcard ModelActivation",
        false,
        6,
    ),
];

// ---- keys -------------------------------------------------------------------------------

const SEP: u8 = 0;

/// The first of a contact hold's per-arm seconds that is not a time within `0..=session_s`
/// (a hold cannot outlast its session).
pub fn hold_outside(held_s: &[f64; 2], session_s: f64) -> Option<f64> {
    held_s
        .iter()
        .copied()
        .find(|v| !(v.is_finite() && (0.0..=session_s).contains(v)))
}

/// Rejects dates whose `YYYY-MM-DD` form would not sort (years outside 0000–9999).
pub fn check_date(date: NaiveDate) -> Result<(), StoreError> {
    if (0..=9999).contains(&date.year()) {
        Ok(())
    } else {
        Err(StoreError::Invalid(format!(
            "date {date} is outside the years 0000-9999 the store accepts"
        )))
    }
}

/// `YYYY-MM-DD`, always ten bytes for a date accepted by [`check_date`].
pub fn date_text(date: NaiveDate) -> String {
    format!("{:04}-{:02}-{:02}", date.year(), date.month(), date.day())
}

/// `users` key.
pub fn user_key(user: &str) -> Vec<u8> {
    user.as_bytes().to_vec()
}

/// `user \0`: everything of one user in `days`, `sessions_by_user_day`, `recalibrations`.
pub fn user_prefix(user: &str) -> Vec<u8> {
    let mut k = Vec::with_capacity(user.len() + 1);
    k.extend_from_slice(user.as_bytes());
    k.push(SEP);
    k
}

/// `days` key: `user \0 date`.
pub fn day_key(user: &str, date: NaiveDate) -> Vec<u8> {
    let mut k = user_prefix(user);
    k.extend_from_slice(date_text(date).as_bytes());
    k
}

/// `user \0 date \0`: one day of one user in the seq-keyed trees.
pub fn user_day_prefix(user: &str, date: NaiveDate) -> Vec<u8> {
    let mut k = day_key(user, date);
    k.push(SEP);
    k
}

/// The scan prefix of one user's records: of one day (`user \0 date \0`) or all (`user \0`).
pub fn user_or_day_prefix(user: &str, date: Option<NaiveDate>) -> Result<Vec<u8>, StoreError> {
    match date {
        Some(d) => {
            check_date(d)?;
            Ok(user_day_prefix(user, d))
        }
        None => Ok(user_prefix(user)),
    }
}

/// `user \0 date \0 seq BE`: `sessions_by_user_day`, `recalibrations` and the reserved per-day trees.
pub fn user_day_seq_key(user: &str, date: NaiveDate, seq: u32) -> Vec<u8> {
    let mut k = user_day_prefix(user, date);
    k.extend_from_slice(&seq.to_be_bytes());
    k
}

/// The seq of a [`user_day_seq_key`] (its last four bytes).
pub fn seq_of_key(key: &[u8]) -> Option<u32> {
    let tail = key.len().checked_sub(4).map(|i| &key[i..])?;
    Some(u32::from_be_bytes(tail.try_into().ok()?))
}

/// `sessions` key; also the prefix of a session's trials and windows.
pub fn session_key(id: SessionId) -> [u8; 8] {
    id.to_be_bytes()
}

/// `trials` key; also the prefix of the trial's windows.
pub fn trial_key(session: SessionId, trial: u32) -> [u8; 12] {
    let mut k = [0u8; 12];
    k[..8].copy_from_slice(&session.to_be_bytes());
    k[8..].copy_from_slice(&trial.to_be_bytes());
    k
}

/// `windows` key.
pub fn window_key(session: SessionId, trial: u32, window: u32) -> [u8; 16] {
    let mut k = [0u8; 16];
    k[..12].copy_from_slice(&trial_key(session, trial));
    k[12..].copy_from_slice(&window.to_be_bytes());
    k
}

/// `models` key (reserved): `user \0 arm \0 ModelId BE`.
pub fn model_key(user: &str, arm: Arm, id: ModelId) -> Vec<u8> {
    let mut k = user_prefix(user);
    k.extend_from_slice(arm.name().as_bytes());
    k.push(SEP);
    k.extend_from_slice(&id.to_be_bytes());
    k
}

/// Decodes a big-endian u64 id value or key.
pub fn be_u64(bytes: &[u8]) -> Option<u64> {
    Some(u64::from_be_bytes(bytes.try_into().ok()?))
}

// ---- values -----------------------------------------------------------------------------

/// Postcard bytes of a record.
pub fn encode<T: Serialize>(what: &'static str, value: &T) -> Result<Vec<u8>, StoreError> {
    postcard::to_stdvec(value)
        .map_err(|e| StoreError::Invalid(format!("cannot encode the {what} record: {e}")))
}

/// A record from postcard bytes; trailing bytes count as corruption too.
pub fn decode<T: DeserializeOwned>(
    what: &'static str,
    key: impl FnOnce() -> String,
    bytes: &[u8],
) -> Result<T, StoreError> {
    match postcard::take_from_bytes::<T>(bytes) {
        Ok((v, [])) => Ok(v),
        _ => Err(StoreError::Corrupt { what, key: key() }),
    }
}

/// Bytes of one stored heatmap.
pub const HEATMAP_BYTES: usize = Heatmap::LEN * 4;

/// 256 little-endian f32s; other lengths are refused.
pub fn encode_heatmap(h: &Heatmap) -> Result<Vec<u8>, StoreError> {
    if h.0.len() != Heatmap::LEN {
        return Err(StoreError::Invalid(format!(
            "a heatmap has {} values, not {} (128 per arm)",
            h.0.len(),
            Heatmap::LEN
        )));
    }
    let mut out = Vec::with_capacity(HEATMAP_BYTES);
    for v in &h.0 {
        out.extend_from_slice(&v.to_le_bytes());
    }
    Ok(out)
}

/// Inverse of [`encode_heatmap`]; `None` for a value of the wrong size.
pub fn decode_heatmap(bytes: &[u8]) -> Option<Heatmap> {
    if bytes.len() != HEATMAP_BYTES {
        return None;
    }
    Some(Heatmap(
        bytes
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect(),
    ))
}

// ---- migrations -------------------------------------------------------------------------

/// One step from schema `from` to `from + 1`.
pub struct Migration {
    pub from: u32,
    pub what: &'static str,
    /// Must be idempotent: it may be re-run after a crash before the version was recorded.
    pub apply: fn(&sled::Db) -> sled::Result<()>,
}

/// Every migration, in order; v0 is the empty database.
pub const MIGRATIONS: &[Migration] = &[
    Migration {
        from: 0,
        what: "create the v1 trees",
        apply: migrate_v0_to_v1,
    },
    Migration {
        from: 1,
        what: "create the demonstrations tree; new user and task-trial fields",
        apply: migrate_v1_to_v2,
    },
    Migration {
        from: 2,
        what: "Motion Test results count the resting arm's decisions",
        apply: super::motion_tests::migrate_motion_tests_v2_to_v3,
    },
    Migration {
        from: 3,
        what: "task trials keep how long the contact gate held each arm at rest",
        apply: super::task_trials::migrate_task_trials_v3_to_v4,
    },
    Migration {
        from: 4,
        what: "Motion Tests apply the contact gate and keep how long it held each arm",
        apply: super::motion_tests::migrate_motion_tests_v4_to_v5,
    },
    Migration {
        from: 5,
        what: "create the model activation log",
        apply: migrate_v5_to_v6,
    },
    Migration {
        from: 6,
        what: "model activations keep the clinician's reason",
        apply: super::models::migrate_model_activations_v6_to_v7,
    },
];

/// Creates the trees `which` selects with their `meta` descriptions (idempotent); the `meta`
/// tree.
fn create_trees(db: &sled::Db, which: impl Fn(&TreeSpec) -> bool) -> sled::Result<sled::Tree> {
    let meta = db.open_tree(tree::META)?;
    for t in TREES.iter().filter(|t| which(t)) {
        db.open_tree(t.name)?;
        let mut k = meta_key::TREE_PREFIX.to_vec();
        k.extend_from_slice(t.name.as_bytes());
        meta.insert(k, tree_description(t).as_bytes())?;
    }
    Ok(meta)
}

fn migrate_v0_to_v1(db: &sled::Db) -> sled::Result<()> {
    let meta = create_trees(db, |t| t.since <= 1)?;
    for k in [meta_key::NEXT_SESSION_ID, meta_key::NEXT_MODEL_ID] {
        if meta.get(k)?.is_none() {
            meta.insert(k, &1u64.to_be_bytes())?;
        }
    }
    Ok(())
}

/// Creates the trees new in v2 (only `demonstrations`) with their descriptions, and gives
/// users and task trials their new trailing fields (below). Idempotent: opening an existing
/// tree keeps its records, and a record that already decodes as v2 is left alone.
fn migrate_v1_to_v2(db: &sled::Db) -> sled::Result<()> {
    create_trees(db, |t| t.since == 2)?;
    // users: `auto_mode_switching` = false (one zero byte)
    append_fields::<super::records::User>(&db.open_tree(tree::USERS)?, &[0])?;
    super::task_trials::migrate_task_trials_v1_to_v2(&db.open_tree(tree::TASK_TRIALS)?)
}

/// Creates the tree new in v6 (`model_activations`, empty) with its description. Idempotent.
fn migrate_v5_to_v6(db: &sled::Db) -> sled::Result<()> {
    create_trees(db, |t| t.since == 6).map(|_| ())
}

/// A record that gained fields at its end: postcard writes fields in order with no names, so
/// an old record plus the new fields' encoding `tail` is the new record. Records that already
/// decode exactly as `T` (migrated before a crash) are skipped.
pub(super) fn append_fields<T: DeserializeOwned>(
    tree: &sled::Tree,
    tail: &[u8],
) -> sled::Result<()> {
    for kv in tree.iter() {
        let (k, v) = kv?;
        let current = postcard::take_from_bytes::<T>(&v).is_ok_and(|(_, rest)| rest.is_empty());
        if !current {
            let mut nv = v.to_vec();
            nv.extend_from_slice(tail);
            tree.insert(k, nv)?;
        }
    }
    Ok(())
}

/// The version stored in `meta` (0 when absent).
pub fn stored_version(db: &sled::Db, path: &Path) -> Result<u32, StoreError> {
    let db_err = |source| StoreError::Db {
        path: path.to_path_buf(),
        source,
    };
    let meta = db.open_tree(tree::META).map_err(db_err)?;
    match meta.get(meta_key::SCHEMA_VERSION).map_err(db_err)? {
        None => Ok(0),
        Some(v) => match <[u8; 4]>::try_from(v.as_ref()) {
            Ok(b) => Ok(u32::from_be_bytes(b)),
            Err(_) => Err(StoreError::Corrupt {
                what: "schema version",
                key: "meta/schema_version".into(),
            }),
        },
    }
}

/// Brings `db` to [`SCHEMA_VERSION`], or refuses a newer or inconsistent database.
pub fn upgrade(db: &sled::Db, path: &Path) -> Result<(), StoreError> {
    let db_err = |source| StoreError::Db {
        path: path.to_path_buf(),
        source,
    };
    let mut version = stored_version(db, path)?;
    if version > SCHEMA_VERSION {
        return Err(StoreError::NewerSchema {
            path: path.to_path_buf(),
            found: version,
            supported: SCHEMA_VERSION,
        });
    }
    if version == 0 {
        // v0 means empty: data without a version is not something we wrote.
        for name in db.tree_names() {
            if name.as_ref() == tree::META.as_bytes() {
                continue;
            }
            let t = db.open_tree(&name).map_err(db_err)?;
            if !t.is_empty() {
                return Err(StoreError::Schema {
                    path: path.to_path_buf(),
                    message: format!(
                        "tree '{}' holds data but the database has no schema version; it was not written by myoteleop",
                        String::from_utf8_lossy(&name)
                    ),
                });
            }
        }
    }
    let meta = db.open_tree(tree::META).map_err(db_err)?;
    while version < SCHEMA_VERSION {
        let m = MIGRATIONS
            .iter()
            .find(|m| m.from == version)
            .ok_or_else(|| StoreError::Schema {
                path: path.to_path_buf(),
                message: format!("no migration from schema v{version}"),
            })?;
        (m.apply)(db).map_err(|source| StoreError::Schema {
            path: path.to_path_buf(),
            message: format!("migration from v{version} ({}) failed: {source}", m.what),
        })?;
        version = m.from + 1;
        meta.insert(meta_key::SCHEMA_VERSION, &version.to_be_bytes())
            .map_err(db_err)?;
        db.flush().map_err(db_err)?;
    }
    // A reserved tree that gains its records (motion_tests) keeps its key and stays empty
    // until written, so no migration is needed; only its description is brought up to date.
    for t in TREES {
        let mut k = meta_key::TREE_PREFIX.to_vec();
        k.extend_from_slice(t.name.as_bytes());
        let desc = tree_description(t);
        if meta.get(&k).map_err(db_err)?.as_deref() != Some(desc.as_bytes()) {
            meta.insert(k, desc.as_bytes()).map_err(db_err)?;
        }
    }
    Ok(())
}

/// What `meta/tree/<name>` says about a tree.
fn tree_description(t: &TreeSpec) -> String {
    format!(
        "key: {}; value: {}{}",
        t.key,
        t.value,
        if t.reserved { "; reserved" } else { "" }
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn date(y: i32, m: u32, d: u32) -> NaiveDate {
        NaiveDate::from_ymd_opt(y, m, d).unwrap()
    }

    #[test]
    fn keys_have_the_documented_layout() {
        assert_eq!(day_key("ab", date(2025, 3, 7)), b"ab\x002025-03-07");
        assert_eq!(
            user_day_seq_key("ab", date(987, 1, 2), 258),
            b"ab\x000987-01-02\x00\x00\x00\x01\x02"
        );
        assert_eq!(
            seq_of_key(&user_day_seq_key("x", date(2025, 1, 1), 7)),
            Some(7)
        );
        assert_eq!(&window_key(1, 2, 3)[..12], &trial_key(1, 2));
        assert_eq!(&trial_key(1, 2)[..8], &session_key(1));
        assert_eq!(
            model_key("u", Arm::Right, 1),
            b"u\x00right\x00\0\0\0\0\0\0\0\x01"
        );
        assert!(check_date(date(10000, 1, 1)).is_err());
        assert!(check_date(date(-1, 1, 1)).is_err());
    }

    #[test]
    fn heatmaps_round_trip_bit_exactly_and_wrong_sizes_are_refused() {
        let h = Heatmap((0..256).map(|i| i as f32 * 0.37 - 3.0).collect());
        let b = encode_heatmap(&h).unwrap();
        assert_eq!(b.len(), HEATMAP_BYTES);
        assert_eq!(decode_heatmap(&b).unwrap(), h);
        assert!(encode_heatmap(&Heatmap(vec![0.0; 128])).is_err());
        assert!(decode_heatmap(&b[1..]).is_none());
    }

    #[test]
    fn decode_reports_garbage_and_trailing_bytes_as_corrupt() {
        let b = encode("number", &(7u32, String::from("x"))).unwrap();
        let ok: (u32, String) = decode("number", || "k".into(), &b).unwrap();
        assert_eq!(ok, (7, "x".into()));
        let mut long = b.clone();
        long.push(0);
        let e = decode::<(u32, String)>("number", || "k".into(), &long).unwrap_err();
        assert!(
            matches!(e, StoreError::Corrupt { what: "number", .. }),
            "{e}"
        );
        assert!(decode::<(u32, String)>("number", || "k".into(), &[0xff]).is_err());
    }

    #[test]
    fn every_tree_has_one_spec_and_migrations_chain_to_the_current_version() {
        let mut names: Vec<_> = TREES.iter().map(|t| t.name).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), TREES.len());
        for v in 0..SCHEMA_VERSION {
            assert!(
                MIGRATIONS.iter().any(|m| m.from == v),
                "no migration from v{v}"
            );
        }
    }

    #[test]
    fn postcard_records_are_several_times_smaller_than_json() {
        use crate::gesture::Gesture;
        use crate::store::records::Trial;
        let t = Trial {
            index: 74,
            set: 4,
            rep: 2,
            gesture: Gesture::WristFlexion,
            labels: [
                (Arm::Left, Gesture::WristFlexion),
                (Arm::Right, Gesture::Rest),
            ]
            .into(),
            cue_start_ms: 592_000,
            hold_start_ms: 595_000,
            hold_end_ms: 600_000,
            kept_start_ms: 596_000,
            kept_start_sample: 2_384_000,
            effort_pct_mvc: [(Arm::Left, 22.5), (Arm::Right, 3.25)].into(),
            in_band: true,
            redo_of: None,
            marked_for_redo: false,
        };
        let p = encode("trial", &t).unwrap();
        let j = serde_json::to_vec(&t).unwrap();
        assert!(
            p.len() * 5 < j.len(),
            "postcard {} bytes, json {}",
            p.len(),
            j.len()
        );
        assert_eq!(decode::<Trial>("trial", String::new, &p).unwrap(), t);
    }

    fn user_id() -> impl Strategy<Value = String> {
        // a tiny alphabet makes prefix relations ("a", "a-b", "ab", "a_") frequent
        "[ab_-]{1,4}"
    }

    fn any_date() -> impl Strategy<Value = NaiveDate> {
        (0i32..=9999, 1u32..=12, 1u32..=28).prop_map(|(y, m, d)| date(y, m, d))
    }

    proptest! {
        #[test]
        fn prefixes_select_exactly_one_user_and_day_and_keys_sort_by_date_then_seq(
            (u1, d1, s1) in (user_id(), any_date(), any::<u32>()),
            (u2, d2, s2) in (user_id(), any_date(), any::<u32>()),
        ) {
            let k1 = user_day_seq_key(&u1, d1, s1);
            let k2 = user_day_seq_key(&u2, d2, s2);
            prop_assert_eq!(k1.starts_with(&user_prefix(&u2)), u1 == u2);
            prop_assert_eq!(k1.starts_with(&user_day_prefix(&u2, d2)), u1 == u2 && d1 == d2);
            prop_assert_eq!(day_key(&u1, d1).starts_with(&user_prefix(&u2)), u1 == u2);
            if u1 == u2 {
                prop_assert_eq!(k1.cmp(&k2), (d1, s1).cmp(&(d2, s2)));
                prop_assert_eq!(day_key(&u1, d1).cmp(&day_key(&u2, d2)), d1.cmp(&d2));
            }
            prop_assert_eq!(seq_of_key(&k1), Some(s1));
        }

        #[test]
        fn numeric_keys_sort_numerically(a in any::<(u64, u32, u32)>(), b in any::<(u64, u32, u32)>()) {
            prop_assert_eq!(window_key(a.0, a.1, a.2).cmp(&window_key(b.0, b.1, b.2)), a.cmp(&b));
        }
    }
}
