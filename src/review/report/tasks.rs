//! Task trials: the list, the least-squares trend of completed times over days per task and
//! condition (Fig. 5, §7.1–7.2), and teleoperation against shared autonomy (Table 1, Fig. 7).

use std::collections::BTreeMap;

use chrono::NaiveDate;
use serde::Serialize;

use super::Calendar;
use crate::autonomy::Condition;
use crate::review::statistics::{MeanSd, least_squares, spearman};
use crate::store::{Pilot, TaskTrialRecord};

/// One task trial.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrialRow {
    pub day: u32,
    pub date: NaiveDate,
    /// 1-based within the day, as questionnaires refer to it.
    pub seq: u32,
    pub task: String,
    pub condition: Condition,
    pub pilot: Pilot,
    pub completed: bool,
    pub time_s: f64,
    pub mode_switches: u32,
    pub switching_time_s: f64,
    pub collisions: u32,
    pub monitor_interventions: u32,
    /// Seconds the live contact gate held each arm's decisions at Rest (electrodes bad since
    /// the day's donning check); `None` for trials stored before it was counted.
    pub contact_rest_left_s: Option<f64>,
    pub contact_rest_right_s: Option<f64>,
    pub ended_by: Option<String>,
}

/// The trend of one task under one condition over days, from its completed trials only (an
/// unfinished trial's time says when it was stopped, not how long the task takes).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TaskTrend {
    pub task: String,
    pub condition: Condition,
    /// Completed trials.
    pub n: usize,
    /// Distinct days among them.
    pub days: usize,
    /// Least-squares slope over the day index, s/day (negative: faster over days); `None`
    /// with fewer than two days.
    pub slope_s_per_day: Option<f64>,
    /// The line's value at day index 0, s.
    pub intercept_s: Option<f64>,
    /// Spearman's ρ of time against day, as §7.1 reports it beside the trend.
    pub rho: Option<f64>,
    pub p: Option<f64>,
    pub first_day: u32,
    pub last_day: u32,
    /// `(day, time_s)` of the completed trials, for the figure (the trials list has them).
    #[serde(skip)]
    pub points: Vec<(u32, f64)>,
}

impl TaskTrend {
    /// The trend line's time at `day`.
    pub fn at(&self, day: f64) -> Option<f64> {
        Some(self.intercept_s? + self.slope_s_per_day? * day)
    }
}

/// Completed times of one task under one condition (Table 1's row).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AutonomyRow {
    pub task: String,
    pub condition: Condition,
    /// Trials attempted, completed or not.
    pub attempted: usize,
    /// Completed trials' times, s.
    pub time_s: Option<MeanSd>,
    /// Mean time minus the same task's teleoperation mean, s (negative: the assistance was
    /// faster); `None` for teleoperation itself or without a teleoperation mean.
    pub vs_teleop_s: Option<f64>,
}

pub(super) fn trial_rows(cal: &Calendar, trials: &[TaskTrialRecord]) -> Vec<TrialRow> {
    let mut seq: BTreeMap<NaiveDate, u32> = BTreeMap::new();
    trials
        .iter()
        .map(|t| {
            let s = seq.entry(t.date).or_insert(0);
            *s += 1;
            TrialRow {
                day: cal.index(t.date),
                date: t.date,
                seq: *s,
                task: t.task.clone(),
                condition: t.autonomy,
                pilot: t.pilot,
                completed: t.completed,
                time_s: t.time_s,
                mode_switches: t.mode_switches,
                switching_time_s: t.switching_time_s,
                collisions: t.collisions,
                monitor_interventions: t.assist.monitor_interventions,
                contact_rest_left_s: t.contact_rest_s.map(|h| h[0]),
                contact_rest_right_s: t.contact_rest_s.map(|h| h[1]),
                ended_by: t.ended_by.clone(),
            }
        })
        .collect()
}

/// Completed, finite times grouped by task and condition.
fn completed_by_task(trials: &[TrialRow]) -> BTreeMap<(&str, Condition), Vec<&TrialRow>> {
    let mut groups: BTreeMap<(&str, Condition), Vec<&TrialRow>> = BTreeMap::new();
    for t in trials
        .iter()
        .filter(|t| t.completed && t.time_s.is_finite())
    {
        groups
            .entry((t.task.as_str(), t.condition))
            .or_default()
            .push(t);
    }
    groups
}

pub(super) fn trends(trials: &[TrialRow]) -> Vec<TaskTrend> {
    completed_by_task(trials)
        .into_iter()
        .map(|((task, condition), ts)| {
            let x: Vec<f64> = ts.iter().map(|t| f64::from(t.day)).collect();
            let y: Vec<f64> = ts.iter().map(|t| t.time_s).collect();
            let line = least_squares(&x, &y);
            let corr = spearman(&x, &y);
            let mut days: Vec<u32> = ts.iter().map(|t| t.day).collect();
            days.sort_unstable();
            days.dedup();
            TaskTrend {
                task: task.to_string(),
                condition,
                n: ts.len(),
                days: days.len(),
                slope_s_per_day: line.map(|l| l.slope),
                intercept_s: line.map(|l| l.intercept),
                rho: corr.map(|c| c.rho),
                p: corr.and_then(|c| c.p),
                first_day: days.first().copied().unwrap_or(0),
                last_day: days.last().copied().unwrap_or(0),
                points: ts.iter().map(|t| (t.day, t.time_s)).collect(),
            }
        })
        .collect()
}

pub(super) fn autonomy_comparison(trials: &[TrialRow]) -> Vec<AutonomyRow> {
    let mut attempted: BTreeMap<(&str, Condition), usize> = BTreeMap::new();
    for t in trials {
        *attempted.entry((t.task.as_str(), t.condition)).or_default() += 1;
    }
    let completed = completed_by_task(trials);
    let times = |key: &(&str, Condition)| {
        let v: Vec<f64> = completed
            .get(key)
            .map(|ts| ts.iter().map(|t| t.time_s).collect())
            .unwrap_or_default();
        MeanSd::of(&v)
    };
    attempted
        .iter()
        .map(|(key, &n)| {
            let time_s = times(key);
            let teleop = times(&(key.0, Condition::Teleop));
            AutonomyRow {
                task: key.0.to_string(),
                condition: key.1,
                attempted: n,
                time_s,
                vs_teleop_s: match (key.1, time_s, teleop) {
                    (Condition::Teleop, ..) => None,
                    (_, Some(m), Some(t)) => Some(m.mean - t.mean),
                    _ => None,
                },
            }
        })
        .collect()
}
