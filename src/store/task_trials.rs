//! Robot task trials: one attempt at a task with live gesture control — whether and how fast it
//! was completed, the mode switches and the time they cost, collisions, and every command and
//! mode change the controller issued (the study's review reads these per day).

use std::collections::BTreeMap;

use chrono::NaiveDate;
use serde::{Deserialize, Serialize};

use super::Store;
use super::error::StoreError;
use crate::autonomy::{AssistStats, Condition};
use crate::control::{CommandSlot, Mode, StabilityParams, StopReason, SwitchSource};
use crate::signal::Arm;

/// A mode change during a trial.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ModeChangeLog {
    pub at_ms: f64,
    pub from: Mode,
    pub to: Mode,
    pub by: SwitchSource,
}

/// A stop during a trial.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StopLog {
    pub at_ms: f64,
    pub reason: StopReason,
}

/// Who drove the robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Pilot {
    /// The simulated participant following the task's plan (`--pilot scripted`).
    Scripted,
    /// A person (with real sleeves, or the clinician steering the simulated participant).
    Participant,
}

/// One task trial.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskTrialRecord {
    pub user: String,
    pub date: NaiveDate,
    pub at_utc: String,
    /// Task id (kebab case, `robot::tasks`).
    pub task: String,
    pub pilot: Pilot,
    pub completed: bool,
    /// From the start of the trial to completion, or to when it ended.
    pub time_s: f64,
    pub time_limit_s: f64,
    pub mode_switches: u32,
    pub switching_time_s: f64,
    pub collisions: u32,
    /// How the trial ended when not completed (time limit, clinician, stream failure).
    pub ended_by: Option<String>,
    /// Every command, in order.
    pub commands: Vec<CommandSlot>,
    pub mode_changes: Vec<ModeChangeLog>,
    pub stops: Vec<StopLog>,
    pub classifier: BTreeMap<Arm, String>,
    pub stability: StabilityParams,
    /// The shared autonomy the trial ran with (the collision monitor is always on).
    pub autonomy: Condition,
    /// What the assistance did (collision monitor interventions).
    pub assist: AssistStats,
    /// Seconds each arm (left, right) had its decisions forced to Rest by the live contact
    /// gate: more electrodes bad than at the day's donning check. A trial slowed by lifted
    /// contacts looks like a slow participant unless this is kept. `None`: stored before
    /// schema v4, which did not count it.
    pub contact_rest_s: Option<[f64; 2]>,
}

impl Store {
    /// Appends a task trial to its day; returns its seq within the day (questionnaires refer
    /// to it).
    pub fn add_task_trial(&self, t: &TaskTrialRecord) -> Result<u32, StoreError> {
        for (field, v) in [
            ("time_s", t.time_s),
            ("switching_time_s", t.switching_time_s),
            ("time_limit_s", t.time_limit_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(StoreError::Invalid(format!(
                    "task trial {}: {field} = {v} must be a finite number ≥ 0",
                    t.task
                )));
            }
        }
        if let Some(held) = t.contact_rest_s
            && let Some(v) = super::schema::hold_outside(&held, t.time_s)
        {
            return Err(StoreError::Invalid(format!(
                "task trial {}: contact_rest_s = {v} must be between 0 and the trial's time_s ({})",
                t.task, t.time_s
            )));
        }
        if t.completed && t.ended_by.is_some() {
            return Err(StoreError::Invalid(format!(
                "task trial {}: completed but ended by {:?}",
                t.task, t.ended_by
            )));
        }
        self.append_per_day(&self.inner.task_trials, "task trial", &t.user, t.date, t)
    }

    /// [`Store::task_trials`] with each trial's seq within its day (what questionnaires refer to).
    pub fn task_trials_with_seq(
        &self,
        user: &str,
        date: Option<NaiveDate>,
    ) -> Result<Vec<(u32, TaskTrialRecord)>, StoreError> {
        self.scan_per_day_with_seq(
            &self.inner.task_trials,
            "task trial",
            super::schema::tree::TASK_TRIALS,
            user,
            date,
        )
    }

    /// A user's task trials, of one day or all days, in order.
    pub fn task_trials(
        &self,
        user: &str,
        date: Option<NaiveDate>,
    ) -> Result<Vec<TaskTrialRecord>, StoreError> {
        self.scan_per_day(
            &self.inner.task_trials,
            "task trial",
            super::schema::tree::TASK_TRIALS,
            user,
            date,
        )
    }
}

/// Schema v1 → v2: task trials gained `autonomy` and `assist` at their end. A v1 record is a
/// v2 record without those bytes, so appending the encoding of (teleop, no interventions) —
/// what every v1 trial ran with — migrates it. Idempotent: a record that already decodes as
/// v2 (= v3) is left alone.
pub(super) fn migrate_task_trials_v1_to_v2(tree: &sled::Tree) -> sled::Result<()> {
    // (teleop = variant 0, three zero counters): four zero varints
    super::schema::append_fields::<v3::TaskTrialRecord>(tree, &[0, 0, 0, 0])
}

/// Schema v3 → v4: task trials gained `contact_rest_s` at their end; v3 did not count it, so
/// it is `None` (one zero byte). Idempotent: a record that already decodes as v4 is left alone.
pub(super) fn migrate_task_trials_v3_to_v4(db: &sled::Db) -> sled::Result<()> {
    let tree = db.open_tree(super::schema::tree::TASK_TRIALS)?;
    super::schema::append_fields::<TaskTrialRecord>(&tree, &[0])
}

/// Task trials as schemas v2 and v3 wrote them (the v1 → v2 migration's target), frozen so
/// that later fields do not change what that migration recognises as done.
mod v3 {
    use super::*;

    #[derive(Deserialize)]
    #[allow(dead_code)] // only decoded, to recognise the layout
    pub struct TaskTrialRecord {
        user: String,
        date: NaiveDate,
        at_utc: String,
        task: String,
        pilot: Pilot,
        completed: bool,
        time_s: f64,
        time_limit_s: f64,
        mode_switches: u32,
        switching_time_s: f64,
        collisions: u32,
        ended_by: Option<String>,
        commands: Vec<CommandSlot>,
        mode_changes: Vec<ModeChangeLog>,
        stops: Vec<StopLog>,
        classifier: BTreeMap<Arm, String>,
        stability: StabilityParams,
        autonomy: Condition,
        assist: AssistStats,
    }
}
