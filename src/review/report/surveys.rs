//! Questionnaires: each scored (SUS 0–100 with its adjective grade, the 7-point NASA-TLX
//! median), then summarised per day and condition as Fig. 10 plots them.

use std::collections::BTreeMap;

use chrono::NaiveDate;
use serde::Serialize;
use statrs::statistics::{Data, Median};

use super::Calendar;
use crate::autonomy::Condition;
use crate::review::questionnaire::sus_grade;
use crate::store::{QuestionnaireRecord, Respondent};

/// One questionnaire, scored.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct QuestionnaireRow {
    pub day: u32,
    pub date: NaiveDate,
    pub at_utc: String,
    pub task: String,
    pub condition: Condition,
    pub respondent: Respondent,
    pub task_trial_seq: Option<u32>,
    pub sus_score: Option<f64>,
    pub sus_grade: Option<&'static str>,
    pub tlx_median: Option<f64>,
    pub tlx_raw_mean: Option<f64>,
}

/// The questionnaires of one day under one condition. SUS is averaged (it is an interval
/// score); the TLX summary is the median of the questionnaires' medians, since its answers
/// are ordinal.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SurveyDay {
    pub day: u32,
    pub date: NaiveDate,
    pub condition: Condition,
    /// Questionnaires that day under the condition.
    pub n: usize,
    pub sus_mean: Option<f64>,
    /// The grade of the mean SUS.
    pub sus_grade: Option<&'static str>,
    pub tlx_median: Option<f64>,
    /// The tasks answered about.
    pub tasks: Vec<String>,
}

pub(super) fn questionnaire_rows(
    cal: &Calendar,
    qs: &[QuestionnaireRecord],
) -> Vec<QuestionnaireRow> {
    qs.iter()
        .map(|q| {
            let sus = q.sus.map(|s| s.score());
            QuestionnaireRow {
                day: cal.index(q.date),
                date: q.date,
                at_utc: q.at_utc.clone(),
                task: q.task.clone(),
                condition: q.autonomy,
                respondent: q.respondent,
                task_trial_seq: q.task_trial_seq,
                sus_score: sus,
                sus_grade: sus.map(sus_grade),
                tlx_median: q.tlx.map(|t| t.median()),
                tlx_raw_mean: q.tlx.map(|t| t.raw_mean()),
            }
        })
        .collect()
}

pub(super) fn survey_days(rows: &[QuestionnaireRow]) -> Vec<SurveyDay> {
    let mut groups: BTreeMap<(u32, Condition), Vec<&QuestionnaireRow>> = BTreeMap::new();
    for q in rows {
        groups.entry((q.day, q.condition)).or_default().push(q);
    }
    groups
        .into_iter()
        .map(|((day, condition), qs)| {
            let sus: Vec<f64> = qs.iter().filter_map(|q| q.sus_score).collect();
            let tlx: Vec<f64> = qs.iter().filter_map(|q| q.tlx_median).collect();
            let sus_mean = (!sus.is_empty()).then(|| sus.iter().sum::<f64>() / sus.len() as f64);
            let mut tasks: Vec<String> = qs.iter().map(|q| q.task.clone()).collect();
            tasks.sort();
            tasks.dedup();
            SurveyDay {
                day,
                date: qs[0].date,
                condition,
                n: qs.len(),
                sus_mean,
                sus_grade: sus_mean.map(sus_grade),
                tlx_median: (!tlx.is_empty()).then(|| Data::new(tlx).median()),
                tasks,
            }
        })
        .collect()
}
