//! Per study day: each arm's held-out accuracy and confusion, the models behind them,
//! vocabulary decisions, recalibrations and Motion Tests; accuracy per phase.

use chrono::NaiveDate;
use serde::Serialize;

use super::{Calendar, Records};
use crate::gesture::Gesture;
use crate::review::statistics::MeanSd;
use crate::signal::Arm;
use crate::store::{
    ModelActivation, ModelId, ModelRecord, Phase, RecalibrationReason, TrainingScope,
};

/// One study day.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DayReview {
    /// 1-based, over the user's days in date order.
    pub index: u32,
    pub date: NaiveDate,
    /// `None`: a date with records but no declared study day.
    pub phase: Option<Phase>,
    pub notes: String,
    /// One entry per arm of the user, in arm order.
    pub arms: Vec<ArmDay>,
    pub recalibrations: Vec<RecalibrationRow>,
    pub motion_tests: Vec<MotionTestRow>,
    pub vocab_decisions: Vec<VocabRow>,
    /// Task trials recorded that day.
    pub task_trials: usize,
}

impl DayReview {
    /// This day's entry for `arm`.
    pub fn arm(&self, arm: Arm) -> Option<&ArmDay> {
        self.arms.iter().find(|a| a.arm == arm)
    }
}

/// How an arm-day's headline model was chosen. The paper reports each day's model: the one the
/// arm decoded with at the end of the day (a retrain after a recalibration replaces the
/// morning's model; a retrain the researcher rejects does not).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Headline {
    /// The day's last activation chose a model trained for the day: that model.
    Activated,
    /// The day's last activation chose an earlier day's model (a rollback): the day has no
    /// accuracy of its own.
    EarlierDaysModel,
    /// The arm's activations are logged, but none on this day: an earlier day's model went on
    /// decoding, and the day's models (if any) were never used.
    NoneActivated,
    /// No activation of the arm is logged up to this day (recorded before schema v6): the
    /// day's last model trained on the day's own data (scope today), the best guess without
    /// the log.
    LastTrained,
}

/// One arm on one day, headlined by the model it decoded with (see [`Headline`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ArmDay {
    pub arm: Arm,
    pub headline: Headline,
    pub model_id: Option<ModelId>,
    /// Held-out accuracy of that model, 0–100.
    pub test_accuracy_pct: Option<f64>,
    /// The model's classes, rest included.
    pub vocabulary_size: Option<usize>,
    pub classes: Vec<Gesture>,
    /// `confusion[true][predicted]` over the held-out windows, in `classes` order.
    pub confusion: Vec<Vec<u32>>,
    /// Every model trained for this day on this arm (both scopes), in training order.
    pub models: Vec<ModelRow>,
}

/// One stored model, as the review lists it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelRow {
    pub id: ModelId,
    pub scope: TrainingScope,
    pub test_accuracy_pct: Option<f64>,
    pub classes: usize,
    pub test_windows: u32,
    pub created_utc: String,
    /// What became of it that day (`None`: activations not logged, before schema v6).
    pub fate: Option<ModelFate>,
}

/// What became of one of a day's models, from the day's activation log.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ModelFate {
    /// Activated, and still decoding when the day's log ends: the day's headline.
    Decoded,
    /// Activated, then a newer model took over (a retrain after a recalibration).
    Replaced,
    /// Activated, then an older model took over again (a retrain rejected, a rollback).
    RolledBack,
    /// Never activated that day: stored, never used.
    NotActivated,
}

impl ModelFate {
    pub fn name(self) -> &'static str {
        match self {
            ModelFate::Decoded => "decoded",
            ModelFate::Replaced => "replaced",
            ModelFate::RolledBack => "rolled back",
            ModelFate::NotActivated => "not activated",
        }
    }
}

/// The fate of model `id` in one arm's activations of one day (in write order).
fn fate(id: ModelId, day_log: &[&ModelActivation]) -> ModelFate {
    let Some(last) = day_log.iter().rposition(|e| e.model_id == id) else {
        return ModelFate::NotActivated;
    };
    match day_log.get(last + 1) {
        None => ModelFate::Decoded,
        Some(next) if next.model_id < id => ModelFate::RolledBack,
        Some(_) => ModelFate::Replaced,
    }
}

/// One recalibration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RecalibrationRow {
    pub day: u32,
    pub date: NaiveDate,
    pub at_utc: String,
    pub reason: RecalibrationReason,
    pub note: String,
}

/// One Motion Test's totals.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MotionTestRow {
    pub day: u32,
    pub date: NaiveDate,
    pub at_utc: String,
    pub tested: u32,
    pub completed: u32,
    pub completion_rate_pct: f64,
    pub mean_selection_time_ms: Option<f64>,
    pub mean_completion_time_ms: Option<f64>,
    pub mean_realtime_accuracy_pct: f64,
    /// Share of the left arm's decisions that were rest while the right was tested; `None`
    /// when not counted (tests before schema v3).
    pub left_resting_rest_pct: Option<f64>,
    /// The same for the right arm while the left was tested.
    pub right_resting_rest_pct: Option<f64>,
    /// Seconds the contact gate held the left arm at Rest during the test; `None` for tests
    /// before schema v5, which did not apply the gate.
    pub contact_rest_left_s: Option<f64>,
    pub contact_rest_right_s: Option<f64>,
    /// The test's length, s (`None` before schema v5).
    pub test_s: Option<f64>,
}

/// One vocabulary decision (dated by its screening day).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VocabRow {
    pub arm: Arm,
    /// Rest included.
    pub size: usize,
    pub chosen: Vec<Gesture>,
    pub overridden: bool,
    pub override_reason: Option<String>,
}

/// Held-out accuracy of one arm over one phase's days (the paper's 90.9 % ± 5.3 %).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PhaseAccuracy {
    pub phase: Phase,
    pub arm: Arm,
    /// Over the phase's days that have an accuracy; `None` when none has.
    pub accuracy_pct: Option<MeanSd>,
    /// Days of the phase (with or without a model).
    pub days: usize,
}

/// A 0–1 accuracy as a percentage; `None` for a value that is not a fraction.
fn pct(fraction: f64) -> Option<f64> {
    (fraction.is_finite() && (0.0..=1.0).contains(&fraction)).then_some(100.0 * fraction)
}

fn model_row(m: &ModelRecord, fate: Option<ModelFate>) -> ModelRow {
    ModelRow {
        id: m.id,
        scope: m.scope,
        test_accuracy_pct: pct(f64::from(m.metrics.test_accuracy)),
        classes: m.classes.len(),
        test_windows: m.metrics.test_windows,
        created_utc: m.created_utc.clone(),
        fate,
    }
}

/// The day's models of one arm and the headline among them, by the rules of [`Headline`].
fn arm_day(arm: Arm, date: NaiveDate, r: &Records) -> ArmDay {
    let mut mine: Vec<&ModelRecord> = r
        .models
        .iter()
        .filter(|m| m.arm == arm && m.date == date)
        .collect();
    mine.sort_by_key(|m| m.id);
    let arm_log = || r.activations.iter().filter(|e| e.arm == arm);
    let today: Vec<&ModelActivation> = arm_log().filter(|e| e.date == date).collect();
    let logged = arm_log().any(|e| e.date <= date);
    let (headline, head) = if !logged {
        let head = mine.iter().rev().find(|m| m.scope == TrainingScope::Today);
        (Headline::LastTrained, head.copied())
    } else {
        match today.last() {
            None => (Headline::NoneActivated, None),
            Some(last) => match mine.iter().find(|m| m.id == last.model_id) {
                Some(m) => (Headline::Activated, Some(*m)),
                None => (Headline::EarlierDaysModel, None),
            },
        }
    };
    ArmDay {
        arm,
        headline,
        model_id: head.map(|m| m.id),
        test_accuracy_pct: head.and_then(|m| pct(f64::from(m.metrics.test_accuracy))),
        vocabulary_size: head.map(|m| m.classes.len()),
        classes: head.map(|m| m.classes.clone()).unwrap_or_default(),
        confusion: head
            .map(|m| m.metrics.confusion.clone())
            .unwrap_or_default(),
        models: mine
            .into_iter()
            .map(|m| model_row(m, logged.then(|| fate(m.id, &today))))
            .collect(),
    }
}

pub(super) fn day_reviews(cal: &Calendar, arms: &[Arm], r: &Records) -> Vec<DayReview> {
    cal.days
        .iter()
        .map(|(&date, (index, phase, notes))| DayReview {
            index: *index,
            date,
            phase: *phase,
            notes: notes.clone(),
            arms: arms.iter().map(|&a| arm_day(a, date, r)).collect(),
            recalibrations: r
                .recalibrations
                .iter()
                .filter(|e| e.date == date)
                .map(|e| RecalibrationRow {
                    day: *index,
                    date,
                    at_utc: e.at_utc.clone(),
                    reason: e.reason,
                    note: e.note.clone(),
                })
                .collect(),
            motion_tests: r
                .motion_tests
                .iter()
                .filter(|t| t.date == date)
                .map(|t| {
                    let resting = t.resting_accuracy();
                    MotionTestRow {
                        day: *index,
                        date,
                        at_utc: t.at_utc.clone(),
                        tested: t.totals.tested,
                        completed: t.totals.completed,
                        completion_rate_pct: 100.0 * t.totals.completion_rate,
                        mean_selection_time_ms: t.totals.mean_selection_time_ms,
                        mean_completion_time_ms: t.totals.mean_completion_time_ms,
                        mean_realtime_accuracy_pct: 100.0 * t.totals.mean_realtime_accuracy,
                        left_resting_rest_pct: resting.get(&Arm::Left).map(|a| 100.0 * a),
                        right_resting_rest_pct: resting.get(&Arm::Right).map(|a| 100.0 * a),
                        contact_rest_left_s: t.contact_rest.map(|c| c.held_s[0]),
                        contact_rest_right_s: t.contact_rest.map(|c| c.held_s[1]),
                        test_s: t.contact_rest.map(|c| c.test_s),
                    }
                })
                .collect(),
            vocab_decisions: r
                .vocab_decisions
                .iter()
                .filter(|v| v.date == date)
                .map(|v| VocabRow {
                    arm: v.arm,
                    size: v.chosen.len(),
                    chosen: v.chosen.clone(),
                    overridden: v.overridden,
                    override_reason: v.override_reason.clone(),
                })
                .collect(),
            task_trials: r.task_trials.iter().filter(|t| t.date == date).count(),
        })
        .collect()
}

pub(super) fn accuracy_by_phase(days: &[DayReview], arms: &[Arm]) -> Vec<PhaseAccuracy> {
    let mut out = Vec::new();
    for phase in [Phase::Exploratory, Phase::Standardized] {
        let of_phase: Vec<&DayReview> = days.iter().filter(|d| d.phase == Some(phase)).collect();
        if of_phase.is_empty() {
            continue;
        }
        for &arm in arms {
            let values: Vec<f64> = of_phase
                .iter()
                .filter_map(|d| d.arm(arm).and_then(|a| a.test_accuracy_pct))
                .collect();
            out.push(PhaseAccuracy {
                phase,
                arm,
                accuracy_pct: MeanSd::of(&values),
                days: of_phase.len(),
            });
        }
    }
    out
}
