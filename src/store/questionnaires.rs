//! Questionnaires answered after a task trial: SUS and the 7-point NASA-TLX (paper §7.4,
//! Fig. 10), one record per answering, linked to the trial by its seq in the day's log.

use chrono::NaiveDate;
use serde::{Deserialize, Serialize};

use super::Store;
use super::error::StoreError;
use crate::autonomy::Condition;
use crate::review::questionnaire::{SusAnswers, TlxAnswers};

/// Who answered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Respondent {
    /// The participant, entered by the clinician.
    Participant,
    /// The simulated participant of `myoteleop study` (answers from its workload model).
    Simulated,
}

impl Respondent {
    /// The name exports and listings use (as serialised).
    pub fn name(self) -> &'static str {
        match self {
            Respondent::Participant => "participant",
            Respondent::Simulated => "simulated",
        }
    }
}

/// One answering of the questionnaires after a task trial.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct QuestionnaireRecord {
    pub user: String,
    pub date: NaiveDate,
    pub at_utc: String,
    /// The task trial answered about: its seq in the day's task-trial log.
    pub task_trial_seq: Option<u32>,
    /// Task id of that trial (kept here so the review needs no join).
    pub task: String,
    pub autonomy: Condition,
    pub respondent: Respondent,
    pub sus: Option<SusAnswers>,
    pub tlx: Option<TlxAnswers>,
}

impl Store {
    /// Appends a questionnaire to its day. Refuses one with no answers, answers out of range,
    /// or a trial seq the day does not have.
    pub fn add_questionnaire(&self, q: &QuestionnaireRecord) -> Result<u32, StoreError> {
        let what = |m: String| {
            StoreError::Invalid(format!(
                "questionnaire for {} on {} ({}): {m}",
                q.user, q.date, q.task
            ))
        };
        if q.sus.is_none() && q.tlx.is_none() {
            return Err(what("neither SUS nor NASA-TLX answers".into()));
        }
        if let Some(s) = q.sus {
            SusAnswers::new(s.0).map_err(what)?;
        }
        if let Some(t) = q.tlx {
            TlxAnswers::new(t.values()).map_err(what)?;
        }
        if let Some(seq) = q.task_trial_seq {
            // a key lookup: the trials themselves (every command of the trial) are not decoded
            let trials = &self.inner.task_trials;
            let key = super::schema::user_day_seq_key(&q.user, q.date, seq);
            if !trials.contains_key(key).map_err(|e| self.db_err(e))? {
                let n = trials
                    .scan_prefix(super::schema::user_day_prefix(&q.user, q.date))
                    .count();
                return Err(what(format!(
                    "task trial {seq} does not exist (the day has {n})"
                )));
            }
        }
        self.append_per_day(
            &self.inner.questionnaires,
            "questionnaire",
            &q.user,
            q.date,
            q,
        )
    }

    /// A user's questionnaires, of one day or all days, in order.
    pub fn questionnaires(
        &self,
        user: &str,
        date: Option<NaiveDate>,
    ) -> Result<Vec<QuestionnaireRecord>, StoreError> {
        self.scan_per_day(
            &self.inner.questionnaires,
            "questionnaire",
            super::schema::tree::QUESTIONNAIRES,
            user,
            date,
        )
    }

    /// [`Self::questionnaires`] with each one's seq in its day's log (the export's and the
    /// CLI listing's `seq`).
    pub fn questionnaires_with_seq(
        &self,
        user: &str,
        date: Option<NaiveDate>,
    ) -> Result<Vec<(u32, QuestionnaireRecord)>, StoreError> {
        self.scan_per_day_with_seq(
            &self.inner.questionnaires,
            "questionnaire",
            super::schema::tree::QUESTIONNAIRES,
            user,
            date,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::{Pilot, TaskTrialRecord, User};

    #[test]
    fn questionnaires_link_to_a_stored_trial_and_bad_answers_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::open(&dir.path().join("db")).unwrap();
        let t = crate::profile::ProfileTemplate::builtin("study-participant").unwrap();
        let user = User::from_template("p01", "P", &t, "2026-01-01T00:00:00Z".into()).unwrap();
        store.create_user(&user).unwrap();
        let date = NaiveDate::from_ymd_opt(2026, 1, 2).unwrap();
        let trial = TaskTrialRecord {
            user: "p01".into(),
            date,
            at_utc: "2026-01-02T10:00:00Z".into(),
            task: "drink-from-cup".into(),
            pilot: Pilot::Participant,
            completed: true,
            time_s: 120.0,
            time_limit_s: 600.0,
            mode_switches: 4,
            switching_time_s: 3.0,
            collisions: 0,
            ended_by: None,
            commands: Vec::new(),
            mode_changes: Vec::new(),
            stops: Vec::new(),
            classifier: Default::default(),
            stability: user.stability,
            autonomy: Condition::Align,
            assist: Default::default(),
            contact_rest_s: None,
        };
        assert_eq!(store.add_task_trial(&trial).unwrap(), 1);
        assert_eq!(store.add_task_trial(&trial).unwrap(), 2);
        let q = QuestionnaireRecord {
            user: "p01".into(),
            date,
            at_utc: "2026-01-02T10:05:00Z".into(),
            task_trial_seq: Some(2),
            task: "drink-from-cup".into(),
            autonomy: Condition::Align,
            respondent: Respondent::Participant,
            sus: Some(SusAnswers::new([4, 2, 4, 2, 4, 2, 4, 2, 4, 2]).unwrap()),
            tlx: Some(TlxAnswers::new([3, 2, 2, 2, 3, 1]).unwrap()),
        };
        assert_eq!(store.add_questionnaire(&q).unwrap(), 1);
        // a trial the day does not have, no answers, an answer out of range
        let e = store
            .add_questionnaire(&QuestionnaireRecord {
                task_trial_seq: Some(3),
                ..q.clone()
            })
            .unwrap_err()
            .to_string();
        assert!(e.contains("task trial 3") && e.contains("has 2"), "{e}");
        let e = store
            .add_questionnaire(&QuestionnaireRecord {
                sus: None,
                tlx: None,
                ..q.clone()
            })
            .unwrap_err()
            .to_string();
        assert!(e.contains("neither"), "{e}");
        let e = store
            .add_questionnaire(&QuestionnaireRecord {
                sus: Some(SusAnswers([9; 10])),
                ..q.clone()
            })
            .unwrap_err()
            .to_string();
        assert!(e.contains("SUS item 1") && e.contains('9'), "{e}");
        // nothing but the valid one was stored, and it reads back
        let back = store.questionnaires("p01", None).unwrap();
        assert_eq!(back, vec![q.clone()]);
        assert_eq!(back[0].sus.unwrap().score(), 75.0);
        drop(store);
        let store = Store::open(&dir.path().join("db")).unwrap();
        assert_eq!(store.questionnaires("p01", Some(date)).unwrap().len(), 1);
        assert_eq!(
            store.questionnaires_with_seq("p01", None).unwrap(),
            vec![(1, q)]
        );
    }
}
