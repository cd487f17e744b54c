//! A user's study filled through the public Store API, for the review's binary and screen tests
//! (included with `#[path]`; kept in `tests/common/`, so cargo builds no empty test target of it).
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use chrono::NaiveDate;
use myoteleop::autonomy::Condition;
use myoteleop::gesture::Gesture;
use myoteleop::profile::ProfileTemplate;
use myoteleop::review::questionnaire::{SusAnswers, TlxAnswers};
use myoteleop::signal::Arm;
use myoteleop::store::{
    Day, ModelMetrics, ModelRecord, MotionTestRecord, MotionTestTotals, Normalisation,
    NormalisationSource, Phase, Pilot, QuestionnaireRecord, RecalibrationEvent,
    RecalibrationReason, Respondent, Store, TaskTrialRecord, TrainingScope, User,
};

pub fn db(dir: &Path) -> PathBuf {
    dir.join("data").join("myoteleop.db")
}

/// 10–13 December 2026: two exploratory days, then two standardized.
pub fn date(i: u32) -> NaiveDate {
    NaiveDate::from_ymd_opt(2026, 12, 9 + i).unwrap()
}

fn model(user: &User, arm: Arm, day: u32, acc: f32, k: usize) -> ModelRecord {
    ModelRecord {
        id: 0,
        user: user.id.clone(),
        arm,
        date: date(day),
        created_utc: format!("{}T12:00:00Z", date(day)),
        classes: Gesture::ALL[..k].to_vec(),
        normalisation: Normalisation {
            scale_uv: 40.0,
            source: NormalisationSource::MvcReference,
        },
        scope: TrainingScope::Today,
        sessions: vec![],
        seed: 1,
        architecture: "cnn2x128-fc128".into(),
        metrics: ModelMetrics {
            test_accuracy: acc,
            confusion: (0..k)
                .map(|i| (0..k).map(|j| if i == j { 18 } else { 1 }).collect())
                .collect(),
            train_loss: vec![1.0, 0.5, 0.4],
            val_loss: vec![1.1, 0.6, 0.5],
            best_epoch: 2,
            train_windows: 900,
            val_windows: 300,
            test_windows: 120,
            train_seconds: 20.0,
        },
    }
}

fn trial(user: &User, day: u32, task: &str, c: Condition, time_s: f64) -> TaskTrialRecord {
    TaskTrialRecord {
        user: user.id.clone(),
        date: date(day),
        at_utc: format!("{}T14:00:00Z", date(day)),
        task: task.into(),
        pilot: Pilot::Scripted,
        completed: true,
        time_s,
        time_limit_s: 900.0,
        mode_switches: 6,
        switching_time_s: 3.0,
        collisions: 0,
        ended_by: None,
        commands: Vec::new(),
        mode_changes: Vec::new(),
        stops: Vec::new(),
        classifier: BTreeMap::new(),
        stability: user.stability,
        autonomy: c,
        assist: Default::default(),
        contact_rest_s: Some([0.0, 0.0]),
    }
}

/// User P01 with four study days of models, a recalibration, a Motion Test, cup-task trials
/// under teleoperation (300, 260, 250, 190 s: −34 s/day) and alignment (days 3–4), and
/// questionnaires; user P02 with no study day.
pub fn seed(dir: &Path) {
    let store = Store::open(&db(dir)).unwrap();
    let t = ProfileTemplate::builtin("study-participant").unwrap();
    let u = User::from_template("P01", "First", &t, "2026-12-01T08:00:00Z".into()).unwrap();
    store.create_user(&u).unwrap();
    let p2 = User::from_template("P02", "Second", &t, "2026-12-01T08:00:00Z".into()).unwrap();
    store.create_user(&p2).unwrap();
    for (i, phase) in [
        Phase::Exploratory,
        Phase::Exploratory,
        Phase::Standardized,
        Phase::Standardized,
    ]
    .into_iter()
    .enumerate()
    {
        let day = Day {
            date: date(i as u32 + 1),
            phase,
            notes: String::new(),
        };
        store.put_day("P01", &day).unwrap();
    }
    let models = [
        (Arm::Left, 1, 0.75, 5),
        (Arm::Right, 1, 0.5, 5),
        (Arm::Left, 2, 0.875, 5),
        // retrained after the recalibration
        (Arm::Left, 2, 0.625, 5),
        (Arm::Left, 3, 0.8125, 5),
        (Arm::Right, 3, 1.0, 3),
        (Arm::Left, 4, 0.9375, 5),
        (Arm::Right, 4, 0.96875, 3),
    ];
    for (arm, day, acc, k) in models {
        store
            .add_model(model(&u, arm, day, acc, k), b"weights")
            .unwrap();
    }
    store
        .add_recalibration(&RecalibrationEvent {
            user: "P01".into(),
            date: date(2),
            at_utc: "2026-12-11T10:30:00Z".into(),
            reason: RecalibrationReason::SleeveShift,
            note: "slid distally".into(),
        })
        .unwrap();
    store
        .add_motion_test(&MotionTestRecord {
            user: "P01".into(),
            date: date(3),
            at_utc: "2026-12-12T11:00:00Z".into(),
            classifier: BTreeMap::new(),
            results: Vec::new(),
            totals: MotionTestTotals {
                tested: 6,
                completed: 5,
                completion_rate: 5.0 / 6.0,
                mean_selection_time_ms: Some(480.0),
                mean_completion_time_ms: Some(2600.0),
                mean_realtime_accuracy: 0.9,
            },
            stability: u.stability,
            prepare_ms: 3000.0,
            timeout_ms: 10000.0,
            correct_to_complete: 20,
            contact_rest: Some(myoteleop::store::ContactRest {
                held_s: [0.0, 0.0],
                test_s: 95.0,
            }),
        })
        .unwrap();
    let cup = "drink-from-cup";
    for (day, time) in [(1, 300.0), (2, 260.0), (3, 250.0), (4, 190.0)] {
        store
            .add_task_trial(&trial(&u, day, cup, Condition::Teleop, time))
            .unwrap();
    }
    for (day, time) in [(3, 200.0), (4, 150.0)] {
        let seq = store
            .add_task_trial(&trial(&u, day, cup, Condition::Align, time))
            .unwrap();
        store
            .add_questionnaire(&QuestionnaireRecord {
                user: "P01".into(),
                date: date(day),
                at_utc: format!("{}T15:00:00Z", date(day)),
                task_trial_seq: Some(seq),
                task: cup.into(),
                autonomy: Condition::Align,
                respondent: Respondent::Participant,
                sus: Some(SusAnswers::new([5, 1, 5, 1, 5, 1, 5, 2, 5, 1]).unwrap()),
                tlx: Some(TlxAnswers::new([2, 1, 2, 2, 3, 1]).unwrap()),
            })
            .unwrap();
    }
}
