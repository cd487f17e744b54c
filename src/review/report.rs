//! The clinician's review of one user's records, as the paper's §7 and Supplementary A.3–A.5
//! report them: per study day the held-out accuracy and confusion of each arm (Fig. 8, Fig. 9),
//! recalibrations and Motion Tests; the task trials with their trend over days (Fig. 5);
//! teleoperation against shared autonomy (Fig. 7, Table 1); and the questionnaires (Fig. 10).
//!
//! [`Review::load`] reads the store once; [`Review::from_records`] turns records into tables
//! without I/O, so every number here is tested on hand-made records. Missing data is `None`
//! (a day without a model has no accuracy), never a panic or a made-up value.

mod days;
mod surveys;
mod tasks;
#[cfg(test)]
pub(crate) mod tests;

use std::collections::BTreeMap;

use chrono::NaiveDate;
use serde::Serialize;

pub use days::{
    ArmDay, DayReview, Headline, ModelFate, ModelRow, MotionTestRow, PhaseAccuracy,
    RecalibrationRow, VocabRow,
};
pub use surveys::{QuestionnaireRow, SurveyDay};
pub use tasks::{AutonomyRow, TaskTrend, TrialRow};

use crate::signal::Arm;
use crate::store::{
    Day, ModelActivation, ModelRecord, MotionTestRecord, Phase, QuestionnaireRecord,
    RecalibrationEvent, RecalibrationReason, Store, StoreError, TaskTrialRecord, VocabDecision,
};

/// Everything the review reads about one user, as the store returns it (each list in the
/// store's date-then-logging order).
#[derive(Debug, Clone, Default)]
pub struct Records {
    pub user: String,
    /// The arms the user's profile uses.
    pub arms: Vec<Arm>,
    pub days: Vec<Day>,
    pub models: Vec<ModelRecord>,
    pub motion_tests: Vec<MotionTestRecord>,
    pub task_trials: Vec<TaskTrialRecord>,
    pub recalibrations: Vec<RecalibrationEvent>,
    pub questionnaires: Vec<QuestionnaireRecord>,
    pub vocab_decisions: Vec<VocabDecision>,
    /// Which model each arm decoded with on which day (empty before schema v6).
    pub activations: Vec<ModelActivation>,
}

/// Why a review cannot be made; each one line that says what to do.
#[derive(Debug, thiserror::Error)]
pub enum ReviewError {
    #[error("no user '{id}' in the database")]
    UnknownUser { id: String },
    #[error(
        "user '{id}' has no study days yet: record one with `myoteleop day --user {id} --phase exploratory` (or standardized), then review"
    )]
    NoDays { id: String },
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// One user's review: every table of the paper's results over the user's study days.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Review {
    pub user: String,
    pub arms: Vec<Arm>,
    /// Study days in date order; `index` is 1-based.
    pub days: Vec<DayReview>,
    /// Dates that have records but no study day (their phase is unknown): listed so nothing
    /// is silently left out; `myoteleop day --date D --phase …` declares one.
    pub undeclared_dates: Vec<NaiveDate>,
    /// Every task trial, in date then trial order.
    pub trials: Vec<TrialRow>,
    /// Per task and condition: the least-squares trend of completed trials' time over days.
    pub trends: Vec<TaskTrend>,
    /// Per task and condition: completed times, mean ± sd (Table 1).
    pub autonomy: Vec<AutonomyRow>,
    /// Every questionnaire, scored.
    pub questionnaires: Vec<QuestionnaireRow>,
    /// Per day and condition: mean SUS and median TLX (Fig. 10).
    pub survey_days: Vec<SurveyDay>,
    /// Per phase and arm: held-out accuracy over the phase's days (§7.3).
    pub accuracy_by_phase: Vec<PhaseAccuracy>,
}

/// The study's days: declared days and dates with records, each with its 1-based index.
#[derive(Debug, Clone, Default)]
pub(crate) struct Calendar {
    /// date → (index, phase, notes); `None` phase for an undeclared date.
    days: BTreeMap<NaiveDate, (u32, Option<Phase>, String)>,
}

impl Calendar {
    fn new(declared: &[Day], record_dates: impl IntoIterator<Item = NaiveDate>) -> Calendar {
        let mut days: BTreeMap<NaiveDate, (u32, Option<Phase>, String)> = declared
            .iter()
            .map(|d| (d.date, (0, Some(d.phase), d.notes.clone())))
            .collect();
        for date in record_dates {
            days.entry(date).or_insert((0, None, String::new()));
        }
        for (i, v) in days.values_mut().enumerate() {
            v.0 = i as u32 + 1;
        }
        Calendar { days }
    }

    /// The 1-based day index of a date (every record's date is in the calendar).
    pub(crate) fn index(&self, date: NaiveDate) -> u32 {
        self.days.get(&date).map_or(0, |d| d.0)
    }
}

impl Review {
    /// Reads the user's records from the store and builds the review. The reads are a few
    /// prefix scans, fast enough to run when a screen opens.
    pub fn load(store: &Store, user: &str) -> Result<Review, ReviewError> {
        let Some(u) = store.user(user)? else {
            return Err(ReviewError::UnknownUser { id: user.into() });
        };
        let records = Records {
            user: u.id.clone(),
            arms: u.arms.clone(),
            days: store.days(user)?,
            models: store.models(user, None)?,
            motion_tests: store.motion_tests(user, None)?,
            task_trials: store.task_trials(user, None)?,
            recalibrations: store.recalibrations(user, None)?,
            questionnaires: store.questionnaires(user, None)?,
            vocab_decisions: store.vocab_decisions(user, None)?,
            activations: store.model_activations(user, None)?,
        };
        Review::from_records(records)
    }

    /// The review of these records; refuses a user without any declared study day.
    pub fn from_records(r: Records) -> Result<Review, ReviewError> {
        if r.days.is_empty() {
            return Err(ReviewError::NoDays { id: r.user });
        }
        let record_dates = r
            .models
            .iter()
            .map(|m| m.date)
            .chain(r.motion_tests.iter().map(|m| m.date))
            .chain(r.task_trials.iter().map(|t| t.date))
            .chain(r.recalibrations.iter().map(|e| e.date))
            .chain(r.questionnaires.iter().map(|q| q.date))
            .chain(r.vocab_decisions.iter().map(|v| v.date));
        let calendar = Calendar::new(&r.days, record_dates);
        let mut arms = r.arms.clone();
        for m in &r.models {
            if !arms.contains(&m.arm) {
                arms.push(m.arm);
            }
        }
        arms.sort();
        let days = days::day_reviews(&calendar, &arms, &r);
        let trials = tasks::trial_rows(&calendar, &r.task_trials);
        let questionnaires = surveys::questionnaire_rows(&calendar, &r.questionnaires);
        Ok(Review {
            undeclared_dates: calendar
                .days
                .iter()
                .filter(|(_, d)| d.1.is_none())
                .map(|(date, _)| *date)
                .collect(),
            trends: tasks::trends(&trials),
            autonomy: tasks::autonomy_comparison(&trials),
            survey_days: surveys::survey_days(&questionnaires),
            accuracy_by_phase: days::accuracy_by_phase(&days, &arms),
            questionnaires,
            trials,
            days,
            arms,
            user: r.user,
        })
    }

    /// The day with this 1-based index.
    pub fn day(&self, index: u32) -> Option<&DayReview> {
        self.days.iter().find(|d| d.index == index)
    }

    /// The index of the first standardized day that follows an exploratory one: where Fig. 8
    /// draws its phase boundary.
    pub fn phase_boundary(&self) -> Option<u32> {
        self.days
            .windows(2)
            .find(|w| {
                w[0].phase == Some(Phase::Exploratory) && w[1].phase == Some(Phase::Standardized)
            })
            .map(|w| w[1].index)
    }
}

/// A phase's name, or "—" for an undeclared date.
pub fn phase_name(p: Option<Phase>) -> &'static str {
    match p {
        Some(Phase::Exploratory) => "exploratory",
        Some(Phase::Standardized) => "standardized",
        None => "—",
    }
}

/// A recalibration reason as the command line spells it.
pub fn reason_name(r: RecalibrationReason) -> &'static str {
    match r {
        RecalibrationReason::SleeveShift => "sleeve-shift",
        RecalibrationReason::Impedance => "impedance",
        RecalibrationReason::Fatigue => "fatigue",
        RecalibrationReason::Other => "other",
    }
}

/// `v` with `decimals` decimals, or "—" when there is no value.
pub fn dash(v: Option<f64>, decimals: usize) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:.decimals$}"),
        _ => "—".into(),
    }
}
