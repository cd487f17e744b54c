//! What a simulated study produced, as `myoteleop study` prints it, and the paper's summary
//! statistics over it (§7: the cup task's trend and Spearman correlations, Table 1, accuracy
//! per hand per phase).

use std::collections::BTreeMap;

use chrono::NaiveDate;
use serde::Serialize;

use crate::autonomy::Condition;
use statrs::statistics::{Data, Median};

use crate::review::report::reason_name;
use crate::review::statistics::{Correlation, MeanSd, least_squares, spearman};
use crate::store::{Phase, RecalibrationReason};

/// One task trial of the study.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TaskOutcome {
    /// Task id (`drink-from-cup`, …).
    pub name: String,
    pub condition: Condition,
    pub time_s: f64,
    pub completed: bool,
    pub mode_switches: u32,
    pub collisions: u32,
    /// SUS score and TLX median when the participant answered after it.
    pub sus: Option<f64>,
    pub tlx_median: Option<f64>,
}

/// Where a day's computing time went, s (wall clock).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct DayTiming {
    pub collection_s: f64,
    pub training_s: f64,
    pub motion_tests_s: f64,
    pub tasks_s: f64,
    pub total_s: f64,
}

/// One study day.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DayOutcome {
    pub day: u32,
    pub date: NaiveDate,
    pub phase: Phase,
    /// Held-out accuracy (0–1) of the model each arm decoded with at the end of the day: the
    /// last retrain (on all of the day's sessions, re-collections included) unless the
    /// researcher rejected it. What the review shows as the day's, from the activation log.
    pub left_test_accuracy: Option<f64>,
    pub right_test_accuracy: Option<f64>,
    pub left_vocabulary_size: usize,
    pub right_vocabulary_size: usize,
    pub recalibrations: u32,
    pub recalibration_reasons: Vec<RecalibrationReason>,
    /// Retrained models the researcher did not accept (held-out accuracy more than
    /// [`super::deployment::REJECT_RETRAINED_BELOW`] below the model they would replace).
    pub rejected_retrainings: u32,
    /// Collection sessions (daily and targeted), MVC not counted.
    pub collection_sessions: u32,
    /// Windows per arm the day's last model was trained, validated and tested on.
    pub windows_per_arm: usize,
    /// Mean real-time accuracy of each Motion Test of the day, in order.
    pub motion_test_accuracy: Vec<f64>,
    pub tasks: Vec<TaskOutcome>,
    pub timing: DayTiming,
}

/// Spearman's ρ with its p and n, as the paper reports them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Rank {
    pub rho: Option<f64>,
    pub p: Option<f64>,
    pub n: usize,
}

impl Rank {
    fn of(x: &[f64], y: &[f64]) -> Rank {
        match spearman(x, y) {
            Some(Correlation { rho, p, n }) => Rank {
                rho: Some(rho),
                p,
                n,
            },
            None => Rank {
                rho: None,
                p: None,
                n: x.len(),
            },
        }
    }
}

/// Accuracy of one hand in the two phases.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PhaseAccuracy {
    pub exploratory: Option<MeanSd>,
    pub standardized: Option<MeanSd>,
}

/// The study's summary (§7).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Least-squares slope of completed cup-task times over standardized days, s/day, per
    /// condition (`null` with fewer than two trials).
    pub cup_trend_s_per_day: BTreeMap<String, Option<f64>>,
    /// Study day vs the completed teleoperated cup trials of the standardized phase.
    pub spearman_day_vs_cup_time: Rank,
    /// The day's left-hand accuracy vs those cup times.
    pub spearman_accuracy_vs_cup_time: Rank,
    /// Energy Drink Kitchen completion time per condition (Table 1).
    pub energy_drink_kitchen: BTreeMap<String, Option<MeanSd>>,
    /// Energy Drink Kitchen trials per condition, completed or not.
    pub energy_drink_kitchen_trials: BTreeMap<String, usize>,
    pub accuracy_left: PhaseAccuracy,
    pub accuracy_right: PhaseAccuracy,
    /// Median recalibrations per day (the paper: about two).
    pub median_recalibrations_per_day: Option<f64>,
    /// Recalibrations by reason over the study.
    pub recalibration_reasons: BTreeMap<String, u32>,
    /// Where the time went over the whole study, s.
    pub timing: DayTiming,
}

impl Summary {
    /// The summary of these days.
    pub fn of(days: &[DayOutcome]) -> Summary {
        let standardized: Vec<&DayOutcome> = days
            .iter()
            .filter(|d| d.phase == Phase::Standardized)
            .collect();
        let cup = |c: Condition| -> Vec<(f64, f64, Option<f64>)> {
            standardized
                .iter()
                .flat_map(|d| {
                    d.tasks
                        .iter()
                        .filter(move |t| {
                            t.name == "drink-from-cup" && t.condition == c && t.completed
                        })
                        .map(move |t| (d.day as f64, t.time_s, d.left_test_accuracy))
                })
                .collect()
        };
        let mut cup_trend = BTreeMap::new();
        for c in Condition::ALL {
            let pts = cup(c);
            if pts.is_empty() {
                continue;
            }
            let (x, y): (Vec<f64>, Vec<f64>) = pts.iter().map(|p| (p.0, p.1)).unzip();
            cup_trend.insert(c.name().to_string(), least_squares(&x, &y).map(|t| t.slope));
        }
        let teleop = cup(Condition::Teleop);
        let (days_x, times): (Vec<f64>, Vec<f64>) = teleop.iter().map(|p| (p.0, p.1)).unzip();
        let (acc, acc_times): (Vec<f64>, Vec<f64>) =
            teleop.iter().filter_map(|p| p.2.map(|a| (a, p.1))).unzip();
        let mut edk = BTreeMap::new();
        let mut edk_n = BTreeMap::new();
        for c in Condition::ALL {
            let trials: Vec<&TaskOutcome> = days
                .iter()
                .flat_map(|d| d.tasks.iter())
                .filter(|t| t.name == "energy-drink-kitchen" && t.condition == c)
                .collect();
            if trials.is_empty() {
                continue;
            }
            let done: Vec<f64> = trials
                .iter()
                .filter(|t| t.completed)
                .map(|t| t.time_s)
                .collect();
            edk.insert(c.name().to_string(), MeanSd::of(&done));
            edk_n.insert(c.name().to_string(), trials.len());
        }
        let phase_acc = |f: fn(&DayOutcome) -> Option<f64>| {
            let of = |p: Phase| {
                let v: Vec<f64> = days.iter().filter(|d| d.phase == p).filter_map(f).collect();
                MeanSd::of(&v)
            };
            PhaseAccuracy {
                exploratory: of(Phase::Exploratory),
                standardized: of(Phase::Standardized),
            }
        };
        let recal: Vec<f64> = days.iter().map(|d| d.recalibrations as f64).collect();
        let median = (!recal.is_empty()).then(|| Data::new(recal).median());
        let mut reasons = BTreeMap::new();
        for &r in days.iter().flat_map(|d| &d.recalibration_reasons) {
            *reasons.entry(reason_name(r).to_string()).or_insert(0) += 1;
        }
        let mut timing = DayTiming::default();
        for d in days {
            timing.collection_s += d.timing.collection_s;
            timing.training_s += d.timing.training_s;
            timing.motion_tests_s += d.timing.motion_tests_s;
            timing.tasks_s += d.timing.tasks_s;
            timing.total_s += d.timing.total_s;
        }
        Summary {
            cup_trend_s_per_day: cup_trend,
            spearman_day_vs_cup_time: Rank::of(&days_x, &times),
            spearman_accuracy_vs_cup_time: Rank::of(&acc, &acc_times),
            energy_drink_kitchen: edk,
            energy_drink_kitchen_trials: edk_n,
            accuracy_left: phase_acc(|d| d.left_test_accuracy),
            accuracy_right: phase_acc(|d| d.right_test_accuracy),
            median_recalibrations_per_day: median,
            recalibration_reasons: reasons,
            timing,
        }
    }
}

/// The whole study.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StudyOutcome {
    pub user: String,
    pub seed: u64,
    /// Study day 1. Each day's donning is drawn from the seed and the date, so `seed` and
    /// `start` together repeat a run (on a CPU with the same SIMD instructions: the AVX-512
    /// and AVX2 kernels round differently).
    pub start: NaiveDate,
    pub days: Vec<DayOutcome>,
    pub summary: Summary,
}
