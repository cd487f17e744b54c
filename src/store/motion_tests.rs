//! Motion Test results (online accuracy after training), one record per test, kept per day in
//! the `motion_tests` tree. The latest one picks the gestures of targeted re-collection.

use std::collections::BTreeMap;

use chrono::NaiveDate;
use serde::{Deserialize, Serialize};

use super::Store;
use super::error::StoreError;
use crate::control::StabilityParams;
use crate::gesture::Gesture;
use crate::signal::Arm;

/// One cued gesture of one arm, as the Motion Test measured it (definitions in
/// [`crate::learn::motion_test`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GestureMotionResult {
    pub arm: Arm,
    pub gesture: Gesture,
    /// From the first non-rest decision to the first correct one (plus one window length);
    /// `None`: never decoded correctly.
    pub selection_time_ms: Option<f64>,
    /// From the first non-rest decision to the 20th correct one (plus one window length);
    /// `None`: not completed within the timeout.
    pub completion_time_ms: Option<f64>,
    pub completed: bool,
    /// Correct decisions / decisions from the first non-rest one to completion (or timeout), 0–1.
    pub realtime_accuracy: f64,
    /// Decisions in the accuracy's span.
    pub decisions: u32,
    /// Correct decisions in the motion period.
    pub correct_decisions: u32,
    /// Decisions other than rest of the resting arm during the motion period.
    pub other_arm_active: u32,
    /// Decisions of the resting arm during the motion period (the denominator of
    /// `other_arm_active`); 0 when no other arm was decoded, and in tests stored before schema
    /// v3, which did not count them.
    pub resting_arm_decisions: u32,
}

/// A whole test's totals.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MotionTestTotals {
    pub tested: u32,
    pub completed: u32,
    /// completed / tested, 0–1.
    pub completion_rate: f64,
    /// Mean over the gestures that were selected.
    pub mean_selection_time_ms: Option<f64>,
    /// Mean over the completed gestures.
    pub mean_completion_time_ms: Option<f64>,
    /// Mean over all tested gestures.
    pub mean_realtime_accuracy: f64,
}

impl MotionTestTotals {
    /// The totals of these results.
    pub fn of(results: &[GestureMotionResult]) -> MotionTestTotals {
        let mean = |v: Vec<f64>| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
        let tested = results.len() as u32;
        let completed = results.iter().filter(|r| r.completed).count() as u32;
        MotionTestTotals {
            tested,
            completed,
            completion_rate: if tested == 0 {
                0.0
            } else {
                completed as f64 / tested as f64
            },
            mean_selection_time_ms: mean(
                results.iter().filter_map(|r| r.selection_time_ms).collect(),
            ),
            mean_completion_time_ms: mean(
                results
                    .iter()
                    .filter_map(|r| r.completion_time_ms)
                    .collect(),
            ),
            mean_realtime_accuracy: mean(results.iter().map(|r| r.realtime_accuracy).collect())
                .unwrap_or(0.0),
        }
    }
}

/// One Motion Test as stored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MotionTestRecord {
    pub user: String,
    pub date: NaiveDate,
    /// RFC 3339, when the test ended.
    pub at_utc: String,
    /// What decoded each arm, e.g. `centroid baseline (log-RMS nearest class mean) from 2
    /// sessions of 2026-12-14` or a model id.
    pub classifier: BTreeMap<Arm, String>,
    pub results: Vec<GestureMotionResult>,
    pub totals: MotionTestTotals,
    pub stability: StabilityParams,
    pub prepare_ms: f64,
    pub timeout_ms: f64,
    /// Correct decisions that complete a gesture (20 in BioPatRec).
    pub correct_to_complete: u32,
    /// How long live control's contact gate held each arm at Rest during the test. The test
    /// decodes through the gate, so a hold scores as rest: without this, a test spoiled by
    /// lifted contacts reads as a model or a participant that did not perform. `None`: stored
    /// before schema v5, whose tests did not apply the gate.
    pub contact_rest: Option<ContactRest>,
}

/// Per arm, the seconds of a Motion Test its decisions were held at Rest because the contact
/// gate judged its electrodes bad ([`crate::control::ContactGate`], timed by
/// [`crate::control::RestHold`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactRest {
    /// Left arm first.
    pub held_s: [f64; 2],
    /// The test's length on the stream's clock, s.
    pub test_s: f64,
}

impl MotionTestRecord {
    /// Online accuracy per gesture (the lowest over the arms that perform it), for targeted
    /// re-collection.
    pub fn online_accuracy(&self) -> BTreeMap<Gesture, f64> {
        let mut out: BTreeMap<Gesture, f64> = BTreeMap::new();
        for r in &self.results {
            let a = out.entry(r.gesture).or_insert(r.realtime_accuracy);
            *a = a.min(r.realtime_accuracy);
        }
        out
    }

    /// Per arm, the share of its decisions that were rest while the other arm was tested, 0–1
    /// (the Motion Test's resting-arm score, [`crate::learn::motion_test`]). Arms without
    /// counted resting decisions (one decoded arm, tests from before schema v3) are absent.
    pub fn resting_accuracy(&self) -> BTreeMap<Arm, f64> {
        let mut counts: BTreeMap<Arm, (u32, u32)> = BTreeMap::new();
        for r in &self.results {
            if r.resting_arm_decisions > 0 {
                let c = counts.entry(r.arm.other()).or_default();
                c.0 += r.resting_arm_decisions;
                c.1 += r.other_arm_active.min(r.resting_arm_decisions);
            }
        }
        counts
            .into_iter()
            .map(|(arm, (n, active))| (arm, 1.0 - f64::from(active) / f64::from(n)))
            .collect()
    }
}

/// Schema v2 → v3: each result gained `resting_arm_decisions` at its end. Results sit inside
/// the record, so old records are decoded as v2 and written again, with 0 (v2 did not count
/// them). All of them and a marker in `meta` are written in one transaction, so a crash leaves
/// the tree wholly v2 or wholly v3, and a re-run after the marker does nothing. A record that
/// does not decode as v2 is left as it is, for the reader's corrupt-record error.
pub(super) fn migrate_motion_tests_v2_to_v3(db: &sled::Db) -> sled::Result<()> {
    use sled::Transactional;
    use sled::transaction::TransactionError;
    const MARKER: &[u8] = b"migrated/v3/motion_tests";
    let tree = db.open_tree(super::schema::tree::MOTION_TESTS)?;
    let meta = db.open_tree(super::schema::tree::META)?;
    if meta.get(MARKER)?.is_some() {
        return Ok(());
    }
    let mut rewritten = Vec::new();
    for kv in tree.iter() {
        let (k, v) = kv?;
        let Ok((old, rest)) = postcard::take_from_bytes::<v2::MotionTestRecord>(&v) else {
            continue;
        };
        if !rest.is_empty() {
            continue;
        }
        let new = postcard::to_stdvec(&MotionTestRecord::from(old))
            .map_err(|e| sled::Error::Unsupported(format!("motion test migration: {e}")))?;
        rewritten.push((k, new));
    }
    (&tree, &meta)
        .transaction(|(t, m)| {
            for (k, v) in &rewritten {
                t.insert(k, v.as_slice())?;
            }
            m.insert(MARKER, &[1u8][..])?;
            Ok::<(), sled::transaction::ConflictableTransactionError<()>>(())
        })
        .map_err(|e| match e {
            TransactionError::Storage(e) => e,
            TransactionError::Abort(()) => {
                sled::Error::Unsupported("motion test migration aborted".into())
            }
        })
}

/// The records as schema v2 wrote them.
mod v2 {
    use super::*;

    #[derive(Deserialize)]
    #[cfg_attr(test, derive(Serialize))]
    pub struct GestureMotionResult {
        pub arm: Arm,
        pub gesture: Gesture,
        pub selection_time_ms: Option<f64>,
        pub completion_time_ms: Option<f64>,
        pub completed: bool,
        pub realtime_accuracy: f64,
        pub decisions: u32,
        pub correct_decisions: u32,
        pub other_arm_active: u32,
    }

    #[derive(Deserialize)]
    #[cfg_attr(test, derive(Serialize))]
    pub struct MotionTestRecord {
        pub user: String,
        pub date: NaiveDate,
        pub at_utc: String,
        pub classifier: BTreeMap<Arm, String>,
        pub results: Vec<GestureMotionResult>,
        pub totals: MotionTestTotals,
        pub stability: StabilityParams,
        pub prepare_ms: f64,
        pub timeout_ms: f64,
        pub correct_to_complete: u32,
    }
}

impl From<v2::MotionTestRecord> for MotionTestRecord {
    fn from(r: v2::MotionTestRecord) -> Self {
        MotionTestRecord {
            user: r.user,
            date: r.date,
            at_utc: r.at_utc,
            classifier: r.classifier,
            results: r
                .results
                .into_iter()
                .map(|g| GestureMotionResult {
                    arm: g.arm,
                    gesture: g.gesture,
                    selection_time_ms: g.selection_time_ms,
                    completion_time_ms: g.completion_time_ms,
                    completed: g.completed,
                    realtime_accuracy: g.realtime_accuracy,
                    decisions: g.decisions,
                    correct_decisions: g.correct_decisions,
                    other_arm_active: g.other_arm_active,
                    resting_arm_decisions: 0,
                })
                .collect(),
            totals: r.totals,
            stability: r.stability,
            prepare_ms: r.prepare_ms,
            timeout_ms: r.timeout_ms,
            correct_to_complete: r.correct_to_complete,
            contact_rest: None,
        }
    }
}

/// Schema v4 → v5: Motion Tests gained `contact_rest` at their end; earlier tests did not apply
/// the contact gate, so it is `None` (one zero byte). Idempotent: a record that already
/// decodes as v5 (written by the v2 → v3 migration, or migrated before a crash) is left alone.
pub(super) fn migrate_motion_tests_v4_to_v5(db: &sled::Db) -> sled::Result<()> {
    let tree = db.open_tree(super::schema::tree::MOTION_TESTS)?;
    super::schema::append_fields::<MotionTestRecord>(&tree, &[0])
}

impl Store {
    /// Stores a Motion Test (after the user's others of that day). Durable on return.
    pub fn add_motion_test(&self, t: &MotionTestRecord) -> Result<u32, StoreError> {
        for r in &t.results {
            if !(0.0..=1.0).contains(&r.realtime_accuracy) {
                return Err(StoreError::Invalid(format!(
                    "motion test {} {}: realtime_accuracy {} is outside 0-1",
                    r.arm.name(),
                    r.gesture,
                    r.realtime_accuracy
                )));
            }
            if r.completed != r.completion_time_ms.is_some() {
                return Err(StoreError::Invalid(format!(
                    "motion test {} {}: completed = {} but completion_time_ms = {:?}",
                    r.arm.name(),
                    r.gesture,
                    r.completed,
                    r.completion_time_ms
                )));
            }
        }
        if let Some(c) = &t.contact_rest {
            if !(c.test_s.is_finite() && c.test_s >= 0.0) {
                return Err(StoreError::Invalid(format!(
                    "motion test: contact_rest.test_s = {} must be a finite number ≥ 0",
                    c.test_s
                )));
            }
            if let Some(v) = super::schema::hold_outside(&c.held_s, c.test_s) {
                return Err(StoreError::Invalid(format!(
                    "motion test: contact_rest.held_s = {v} must be between 0 and the test's \
                     test_s ({})",
                    c.test_s
                )));
            }
        }
        self.append_per_day(&self.inner.motion_tests, "motion test", &t.user, t.date, t)
    }

    /// The user's Motion Tests (of one day, or all), in date then test order.
    pub fn motion_tests(
        &self,
        user: &str,
        date: Option<NaiveDate>,
    ) -> Result<Vec<MotionTestRecord>, StoreError> {
        self.scan_per_day(
            &self.inner.motion_tests,
            "motion test",
            "motion_tests",
            user,
            date,
        )
    }

    /// The user's most recent Motion Test (latest day, last of that day).
    pub fn latest_motion_test(&self, user: &str) -> Result<Option<MotionTestRecord>, StoreError> {
        self.require_user(user)?;
        let last = self
            .inner
            .motion_tests
            .scan_prefix(super::schema::user_prefix(user))
            .next_back()
            .transpose()
            .map_err(|e| self.db_err(e))?;
        last.map(|(k, v)| {
            super::schema::decode(
                "motion test",
                || super::users::render_user_key("motion_tests", &k),
                &v,
            )
        })
        .transpose()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::schema::{meta_key, tree};

    /// A Motion Test as schema v2 wrote it, and what it reads as in v3.
    fn v2_and_v3() -> (Vec<u8>, MotionTestRecord) {
        let old = v2::MotionTestRecord {
            user: "p01".into(),
            date: NaiveDate::from_ymd_opt(2026, 12, 3).unwrap(),
            at_utc: "2026-12-03T10:00:00Z".into(),
            classifier: BTreeMap::from([(Arm::Right, "model 4".to_string())]),
            results: vec![v2::GestureMotionResult {
                arm: Arm::Right,
                gesture: Gesture::WristFlexion,
                selection_time_ms: Some(180.0),
                completion_time_ms: None,
                completed: false,
                realtime_accuracy: 0.5,
                decisions: 40,
                correct_decisions: 20,
                other_arm_active: 7,
            }],
            totals: MotionTestTotals::of(&[]),
            stability: StabilityParams::default(),
            prepare_ms: 3000.0,
            timeout_ms: 10_000.0,
            correct_to_complete: 20,
        };
        let bytes = postcard::to_stdvec(&old).unwrap();
        (bytes.clone(), MotionTestRecord::from(old))
    }

    #[test]
    fn a_v2_motion_test_is_rewritten_with_uncounted_resting_decisions_once() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("v2");
        let (bytes, want) = v2_and_v3();
        assert_eq!(want.results[0].resting_arm_decisions, 0);
        assert_eq!(want.results[0].other_arm_active, 7);
        // a v2 database: its trees, version 2 and one v2 Motion Test
        database_at(&path, 2, bytes);
        let s = Store::open(&path).unwrap();
        assert_eq!(read_exact(&s), want);
        // the record has no counted resting decisions: no resting score for it
        assert!(want.resting_accuracy().is_empty());
        // re-running (a crash before the version was recorded) leaves the v3 record alone
        migrate_motion_tests_v2_to_v3(&s.inner.db).unwrap();
        assert_eq!(read_exact(&s), want);
        // and so does v5's (it was written with v5's `contact_rest` already)
        migrate_motion_tests_v4_to_v5(&s.inner.db).unwrap();
        assert_eq!(read_exact(&s), want);
    }

    /// A database at schema `version` (its trees and that version) holding one Motion Test,
    /// `record`, under `p01\0k`.
    fn database_at(path: &std::path::Path, version: u32, record: Vec<u8>) {
        let db = sled::open(path).unwrap();
        for m in &crate::store::schema::MIGRATIONS[..version as usize] {
            (m.apply)(&db).unwrap();
        }
        db.open_tree(tree::META)
            .unwrap()
            .insert(meta_key::SCHEMA_VERSION, &version.to_be_bytes())
            .unwrap();
        db.open_tree(tree::MOTION_TESTS)
            .unwrap()
            .insert("p01\0k", record)
            .unwrap();
        db.flush().unwrap();
    }

    /// The test stored under `p01\0k`, decoded as the current layout with no byte left over.
    fn read_exact(s: &Store) -> MotionTestRecord {
        let v = s.inner.motion_tests.get("p01\0k").unwrap().unwrap();
        let (r, rest) = postcard::take_from_bytes::<MotionTestRecord>(&v).unwrap();
        assert!(rest.is_empty(), "{} bytes left over", rest.len());
        r
    }

    #[test]
    fn a_v4_motion_test_gains_an_uncounted_contact_hold_once() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("v4");
        let (_, want) = v2_and_v3();
        assert_eq!(want.contact_rest, None);
        // v4 wrote everything but the trailing `contact_rest` (`None` is one zero byte)
        let mut v4 = postcard::to_stdvec(&want).unwrap();
        assert_eq!(v4.pop(), Some(0));
        database_at(&path, 4, v4);
        let s = Store::open(&path).unwrap();
        assert_eq!(read_exact(&s), want);
        // a crash before v5 was recorded: the re-run appends nothing
        migrate_motion_tests_v4_to_v5(&s.inner.db).unwrap();
        assert_eq!(read_exact(&s), want);
    }
}
