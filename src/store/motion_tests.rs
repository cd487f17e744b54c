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
