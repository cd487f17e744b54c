//! The review's tables on hand-made records; every expected value is worked out by hand in the
//! comments (the statistics themselves are checked against scipy in `statistics`).

use std::collections::BTreeMap;

use chrono::NaiveDate;

use super::*;
use crate::autonomy::{AssistStats, Condition};
use crate::control::StabilityParams;
use crate::gesture::Gesture;
use crate::review::questionnaire::{SusAnswers, TlxAnswers};
use crate::store::{
    ContactRest, ModelMetrics, MotionTestTotals, Normalisation, NormalisationSource, Pilot,
    RecalibrationReason, Respondent, TrainingScope,
};

fn date(d: u32) -> NaiveDate {
    NaiveDate::from_ymd_opt(2026, 1, d).unwrap()
}

fn day(d: u32, phase: Phase) -> Day {
    Day {
        date: date(d),
        phase,
        notes: format!("day of the {d}th"),
    }
}

fn model(id: u64, arm: Arm, d: u32, scope: TrainingScope, acc: f32, k: usize) -> ModelRecord {
    let classes = Gesture::ALL[..k].to_vec();
    let confusion = (0..k)
        .map(|i| (0..k).map(|j| if i == j { 9 } else { id as u32 }).collect())
        .collect();
    ModelRecord {
        id,
        user: "p01".into(),
        arm,
        date: date(d),
        created_utc: format!("2026-01-{d:02}T1{id}:00:00Z"),
        classes,
        normalisation: Normalisation {
            scale_uv: 40.0,
            source: NormalisationSource::MvcReference,
        },
        scope,
        sessions: vec![1],
        seed: 1,
        architecture: "cnn2x128-fc128".into(),
        metrics: ModelMetrics {
            test_accuracy: acc,
            confusion,
            train_loss: vec![1.0],
            val_loss: vec![1.0],
            best_epoch: 0,
            train_windows: 100,
            val_windows: 30,
            test_windows: 40,
            train_seconds: 1.0,
        },
    }
}

fn trial(d: u32, task: &str, c: Condition, completed: bool, time_s: f64) -> TaskTrialRecord {
    TaskTrialRecord {
        user: "p01".into(),
        date: date(d),
        at_utc: format!("2026-01-{d:02}T12:00:00Z"),
        task: task.into(),
        pilot: Pilot::Participant,
        completed,
        time_s,
        time_limit_s: 600.0,
        mode_switches: 7,
        switching_time_s: 4.5,
        collisions: 0,
        ended_by: (!completed).then(|| "time limit".into()),
        commands: Vec::new(),
        mode_changes: Vec::new(),
        stops: Vec::new(),
        classifier: BTreeMap::new(),
        stability: StabilityParams::default(),
        autonomy: c,
        assist: AssistStats {
            monitor_interventions: 2,
            ..AssistStats::default()
        },
        contact_rest_s: Some([0.0, if completed { 0.0 } else { 12.4 }]),
    }
}

fn questionnaire(
    d: u32,
    c: Condition,
    sus: Option<[u8; 10]>,
    tlx: Option<[u8; 6]>,
) -> QuestionnaireRecord {
    QuestionnaireRecord {
        user: "p01".into(),
        date: date(d),
        at_utc: format!("2026-01-{d:02}T13:00:00Z"),
        task_trial_seq: Some(1),
        task: "drink-from-cup".into(),
        autonomy: c,
        respondent: Respondent::Participant,
        sus: sus.map(|a| SusAnswers::new(a).unwrap()),
        tlx: tlx.map(|a| TlxAnswers::new(a).unwrap()),
    }
}

/// Two exploratory days (5 and 6 January), two standardized (7, 8), and records on the 9th,
/// which is not a declared day. Accuracies are binary fractions, exact in f32.
pub(crate) fn records() -> Records {
    use Arm::{Left, Right};
    use Condition::{Align, AlignRoom, Teleop};
    use TrainingScope::{Cumulative, Today};
    let cup = "drink-from-cup";
    let kitchen = "energy-drink-kitchen";
    Records {
        user: "p01".into(),
        arms: vec![Left, Right],
        days: vec![
            day(5, Phase::Exploratory),
            day(6, Phase::Exploratory),
            day(7, Phase::Standardized),
            day(8, Phase::Standardized),
        ],
        models: vec![
            model(1, Left, 5, Today, 0.75, 5),
            model(2, Right, 5, Today, 0.5, 5),
            model(3, Left, 6, Today, 0.875, 5),
            // retrained after the recalibration: this one is the day's
            model(5, Left, 6, Today, 0.625, 5),
            // cumulative: listed, not reported
            model(6, Left, 6, Cumulative, 0.9375, 5),
            model(7, Left, 7, Today, 0.8125, 5),
            model(8, Right, 7, Today, 1.0, 3),
            model(9, Left, 8, Today, 0.9375, 5),
            model(10, Right, 8, Today, 0.96875, 3),
        ],
        motion_tests: vec![MotionTestRecord {
            user: "p01".into(),
            date: date(7),
            at_utc: "2026-01-07T11:00:00Z".into(),
            classifier: BTreeMap::new(),
            results: Vec::new(),
            totals: MotionTestTotals {
                tested: 4,
                completed: 3,
                completion_rate: 0.75,
                mean_selection_time_ms: Some(500.0),
                mean_completion_time_ms: Some(2500.0),
                mean_realtime_accuracy: 0.85,
            },
            stability: StabilityParams::default(),
            prepare_ms: 3000.0,
            timeout_ms: 10000.0,
            correct_to_complete: 20,
            contact_rest: Some(ContactRest {
                held_s: [0.0, 7.5],
                test_s: 96.0,
            }),
        }],
        task_trials: vec![
            trial(5, cup, Teleop, true, 300.0),
            trial(6, cup, Teleop, true, 260.0),
            trial(7, cup, Teleop, true, 250.0),
            trial(7, cup, Teleop, false, 600.0),
            trial(7, cup, Align, true, 200.0),
            trial(8, cup, Teleop, true, 190.0),
            trial(8, cup, Align, true, 150.0),
            trial(8, kitchen, Teleop, true, 738.0),
            trial(8, kitchen, AlignRoom, true, 473.0),
            trial(8, kitchen, AlignRoom, true, 561.0),
            trial(9, "open-door", Teleop, true, 100.0),
        ],
        recalibrations: vec![RecalibrationEvent {
            user: "p01".into(),
            date: date(6),
            at_utc: "2026-01-06T10:30:00Z".into(),
            reason: RecalibrationReason::SleeveShift,
            note: "slid distally".into(),
        }],
        questionnaires: vec![
            questionnaire(
                7,
                Teleop,
                Some([4, 2, 4, 2, 4, 2, 4, 2, 4, 2]),
                Some([2, 6, 3, 1, 4, 7]),
            ),
            questionnaire(7, Align, Some([3; 10]), Some([3, 2, 2, 2, 3, 1])),
            questionnaire(8, Align, Some([5, 1, 5, 1, 5, 1, 5, 1, 5, 1]), Some([1; 6])),
            questionnaire(8, Align, Some([4, 2, 4, 2, 4, 2, 4, 2, 4, 2]), Some([2; 6])),
            questionnaire(8, Teleop, None, Some([4; 6])),
        ],
        vocab_decisions: Vec::new(),
        activations: Vec::new(),
    }
}

fn activation(d: u32, arm: Arm, model_id: u64, previous: Option<u64>) -> ModelActivation {
    ModelActivation {
        user: "p01".into(),
        date: date(d),
        arm,
        model_id,
        previous,
        at_utc: format!("2026-01-{d:02}T10:00:00Z"),
        reason: None,
    }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9 * b.abs().max(1.0)
}

#[test]
fn days_are_indexed_in_date_order_with_undeclared_dates_kept() {
    let r = Review::from_records(records()).unwrap();
    let idx: Vec<(u32, NaiveDate, Option<Phase>)> =
        r.days.iter().map(|d| (d.index, d.date, d.phase)).collect();
    assert_eq!(
        idx,
        vec![
            (1, date(5), Some(Phase::Exploratory)),
            (2, date(6), Some(Phase::Exploratory)),
            (3, date(7), Some(Phase::Standardized)),
            (4, date(8), Some(Phase::Standardized)),
            (5, date(9), None),
        ]
    );
    assert_eq!(r.undeclared_dates, vec![date(9)]);
    assert_eq!(r.phase_boundary(), Some(3));
    assert_eq!(r.day(2).unwrap().notes, "day of the 6th");
    assert_eq!(r.day(4).unwrap().task_trials, 5);
}

#[test]
fn each_day_reports_its_last_model_trained_on_its_own_data_without_an_activation_log() {
    let r = Review::from_records(records()).unwrap();
    let d2 = r.day(2).unwrap();
    let left = d2.arm(Arm::Left).unwrap();
    // models 3 and 5 are scope today: 5 came last (0.625); 6 is cumulative
    assert_eq!(left.model_id, Some(5));
    assert_eq!(left.test_accuracy_pct, Some(62.5));
    assert_eq!(
        left.models.iter().map(|m| m.id).collect::<Vec<_>>(),
        vec![3, 5, 6]
    );
    assert_eq!(left.models[2].scope, TrainingScope::Cumulative);
    assert_eq!(left.models[2].test_accuracy_pct, Some(93.75));
    assert_eq!(left.confusion[0], vec![9, 5, 5, 5, 5]);
    // no right model that day: no accuracy, no vocabulary, no matrix
    let right = d2.arm(Arm::Right).unwrap();
    assert_eq!(
        (
            right.model_id,
            right.test_accuracy_pct,
            right.vocabulary_size
        ),
        (None, None, None)
    );
    assert!(right.confusion.is_empty() && right.models.is_empty());
    assert_eq!(dash(right.test_accuracy_pct, 1), "—");
    // the reduced right vocabulary of the standardized phase
    let d3 = r.day(3).unwrap().arm(Arm::Right).unwrap();
    assert_eq!(d3.vocabulary_size, Some(3));
    assert_eq!(
        d3.classes,
        vec![
            Gesture::Rest,
            Gesture::WristFlexion,
            Gesture::WristExtension
        ]
    );
    assert_eq!(r.day(2).unwrap().recalibrations[0].note, "slid distally");
    assert_eq!(r.day(2).unwrap().recalibrations[0].day, 2);
    let mt = &r.day(3).unwrap().motion_tests[0];
    assert_eq!((mt.tested, mt.completed), (4, 3));
    assert!(close(mt.completion_rate_pct, 75.0) && close(mt.mean_realtime_accuracy_pct, 85.0));
    assert_eq!(
        (mt.contact_rest_left_s, mt.contact_rest_right_s, mt.test_s),
        (Some(0.0), Some(7.5), Some(96.0))
    );
    assert!(r.day(5).unwrap().arm(Arm::Left).unwrap().model_id.is_none());
}

#[test]
fn with_an_activation_log_each_day_reports_the_model_it_last_activated() {
    use Arm::{Left, Right};
    let mut rec = records();
    rec.activations = vec![
        // day 2 (the 6th): the morning's 3, the retrain 5 after the recalibration, the
        // cumulative 6 tried, then the researcher goes back to 3
        activation(6, Left, 3, Some(1)),
        activation(6, Left, 5, Some(3)),
        activation(6, Left, 6, Some(5)),
        activation(6, Left, 3, Some(6)),
        // day 3: the left arm goes back to day 1's model; the right takes its day's model
        activation(7, Left, 1, Some(3)),
        activation(7, Right, 8, None),
        // day 4: nothing activated, so models 9 and 10 never decoded
    ];
    let r = Review::from_records(rec).unwrap();
    let arm = |day: u32, a: Arm| r.day(day).unwrap().arm(a).unwrap().clone();
    // day 1 comes before either arm's first logged activation: the earlier rule (model 1, 2)
    for (a, id) in [(Left, 1), (Right, 2)] {
        let d1 = arm(1, a);
        assert_eq!(
            (d1.headline, d1.model_id),
            (Headline::LastTrained, Some(id))
        );
        assert!(d1.models.iter().all(|m| m.fate.is_none()));
    }
    // day 2: model 3 (87.5 %), not the rejected 5 (62.5 %) that the earlier rule would pick
    let d2 = arm(2, Left);
    assert_eq!(d2.headline, Headline::Activated);
    assert_eq!((d2.model_id, d2.test_accuracy_pct), (Some(3), Some(87.5)));
    assert_eq!(d2.confusion[0], vec![9, 3, 3, 3, 3]);
    // 5 gave way to a newer model, 6 to an older one
    use ModelFate::{Decoded, NotActivated, Replaced, RolledBack};
    let fates: Vec<_> = d2.models.iter().map(|m| (m.id, m.fate)).collect();
    assert_eq!(
        fates,
        vec![
            (3, Some(Decoded)),
            (5, Some(Replaced)),
            (6, Some(RolledBack))
        ]
    );
    // the right arm's log starts on day 3, so day 2 (no right model) keeps the earlier rule
    assert_eq!(arm(2, Right).headline, Headline::LastTrained);
    // day 3: the left arm decoded with day 1's model, so the day has no accuracy of its own
    let d3 = arm(3, Left);
    assert_eq!(d3.headline, Headline::EarlierDaysModel);
    assert_eq!((d3.model_id, d3.test_accuracy_pct), (None, None));
    assert!(d3.confusion.is_empty() && d3.classes.is_empty());
    assert_eq!(d3.models[0].fate, Some(NotActivated));
    let r3 = arm(3, Right);
    assert_eq!((r3.headline, r3.model_id), (Headline::Activated, Some(8)));
    // day 4: models were trained but none activated; day 5 has none at all
    for a in [Left, Right] {
        let d4 = arm(4, a);
        assert_eq!((d4.headline, d4.model_id), (Headline::NoneActivated, None));
        assert_eq!(d4.models.len(), 1);
        assert_eq!(d4.models[0].fate, Some(NotActivated));
        assert_eq!(arm(5, a).headline, Headline::NoneActivated);
    }
    // the phase means follow the headlines: left exploratory = (75 + 87.5) / 2 over 2 days
    let left_expl = r
        .accuracy_by_phase
        .iter()
        .find(|p| p.phase == Phase::Exploratory && p.arm == Left)
        .unwrap();
    let m = left_expl.accuracy_pct.unwrap();
    assert!(close(m.mean, 81.25) && m.n == 2, "{m:?}");
    let left_std = r
        .accuracy_by_phase
        .iter()
        .find(|p| p.phase == Phase::Standardized && p.arm == Left)
        .unwrap();
    assert_eq!(left_std.accuracy_pct, None);
    assert_eq!(
        serde_json::to_value(Headline::EarlierDaysModel).unwrap(),
        "earlier-days-model"
    );
}

#[test]
fn accuracy_per_phase_is_mean_and_sample_sd_over_the_phases_days() {
    let r = Review::from_records(records()).unwrap();
    let get = |p: Phase, a: Arm| {
        r.accuracy_by_phase
            .iter()
            .find(|x| x.phase == p && x.arm == a)
            .unwrap()
            .clone()
    };
    // exploratory left: 75 and 62.5 → mean 68.75, sd |75 − 62.5| / √2
    let e = get(Phase::Exploratory, Arm::Left).accuracy_pct.unwrap();
    assert!(close(e.mean, 68.75) && close(e.sd.unwrap(), 12.5 / 2f64.sqrt()));
    // exploratory right: one day with a model of two → 50, no sd
    let er = get(Phase::Exploratory, Arm::Right);
    assert_eq!(er.days, 2);
    assert_eq!(
        er.accuracy_pct.map(|m| (m.mean, m.sd, m.n)),
        Some((50.0, None, 1))
    );
    // standardized right: 100 and 96.875 → 98.4375 ± 3.125 / √2
    let s = get(Phase::Standardized, Arm::Right).accuracy_pct.unwrap();
    assert!(close(s.mean, 98.4375) && close(s.sd.unwrap(), 3.125 / 2f64.sqrt()));
    // the undeclared day belongs to no phase
    assert_eq!(r.accuracy_by_phase.len(), 4);
}

#[test]
fn trends_use_completed_trials_over_the_day_index() {
    let r = Review::from_records(records()).unwrap();
    let t = |task: &str, c: Condition| {
        r.trends
            .iter()
            .find(|t| t.task == task && t.condition == c)
            .unwrap()
            .clone()
    };
    // teleop cup: days 1–4, 300 260 250 190 (the unfinished 600 s left out).
    // x̄ 2.5, ȳ 250, Sxx 5, Sxy −1.5·50 − 0.5·10 + 0.5·0 − 1.5·60 = −170 → −34 s/day, 335 s;
    // times fall every day: ρ −1
    let tele = t("drink-from-cup", Condition::Teleop);
    assert_eq!(
        (tele.n, tele.days, tele.first_day, tele.last_day),
        (4, 4, 1, 4)
    );
    assert!(close(tele.slope_s_per_day.unwrap(), -34.0));
    assert!(close(tele.intercept_s.unwrap(), 335.0));
    assert!(close(tele.at(4.0).unwrap(), 199.0));
    assert_eq!(tele.rho, Some(-1.0));
    assert_eq!(tele.p, Some(0.0));
    // align cup: days 3, 4 at 200, 150 → −50 s/day through (3, 200): intercept 350; ρ needs
    // three pairs for a p-value
    let al = t("drink-from-cup", Condition::Align);
    assert!(close(al.slope_s_per_day.unwrap(), -50.0) && close(al.intercept_s.unwrap(), 350.0));
    assert_eq!(al.p, None);
    // one day of a task: no line
    let door = t("open-door", Condition::Teleop);
    assert_eq!((door.n, door.slope_s_per_day, door.first_day), (1, None, 5));
    assert_eq!(door.at(1.0), None);
}

#[test]
fn autonomy_comparison_is_table_1() {
    let r = Review::from_records(records()).unwrap();
    let keys: Vec<(&str, Condition)> = r
        .autonomy
        .iter()
        .map(|a| (a.task.as_str(), a.condition))
        .collect();
    assert_eq!(
        keys,
        vec![
            ("drink-from-cup", Condition::Teleop),
            ("drink-from-cup", Condition::Align),
            ("energy-drink-kitchen", Condition::Teleop),
            ("energy-drink-kitchen", Condition::AlignRoom),
            ("open-door", Condition::Teleop),
        ]
    );
    // teleop cup: 5 attempted, completed 300 260 250 190: mean 250, deviations 50 10 0 −60,
    // Σd² 6200 / 3
    let tele = &r.autonomy[0];
    let m = tele.time_s.unwrap();
    assert_eq!((tele.attempted, m.n), (5, 4));
    assert!(close(m.mean, 250.0) && close(m.sd.unwrap(), (6200.0f64 / 3.0).sqrt()));
    assert_eq!(tele.vs_teleop_s, None);
    // the paper's Table 1: teleop 738 (n 1), align + room 517 ± 62 (n 2)
    let kt = r.autonomy[2].time_s.unwrap();
    assert_eq!((kt.mean, kt.sd, kt.n), (738.0, None, 1));
    let ar = &r.autonomy[3];
    let m = ar.time_s.unwrap();
    assert!(close(m.mean, 517.0) && close(m.sd.unwrap(), 88.0 / 2f64.sqrt()));
    assert_eq!(m.sd.map(|s| s.round()), Some(62.0));
    assert!(close(ar.vs_teleop_s.unwrap(), -221.0));
    // align cup: 200, 150 → 175, 75 s faster than teleop's 250
    assert!(close(r.autonomy[1].vs_teleop_s.unwrap(), -75.0));
}

#[test]
fn trials_are_numbered_within_their_day() {
    let r = Review::from_records(records()).unwrap();
    let d3: Vec<(u32, u32, bool)> = r
        .trials
        .iter()
        .filter(|t| t.day == 3)
        .map(|t| (t.day, t.seq, t.completed))
        .collect();
    assert_eq!(d3, vec![(3, 1, true), (3, 2, false), (3, 3, true)]);
    assert_eq!(r.trials[3].ended_by.as_deref(), Some("time limit"));
    assert_eq!(r.trials[0].monitor_interventions, 2);
    // the contact gate's hold, per arm, as the trial kept it
    assert_eq!(r.trials[3].contact_rest_left_s, Some(0.0));
    assert_eq!(r.trials[3].contact_rest_right_s, Some(12.4));
    assert_eq!(r.trials.last().unwrap().day, 5);
}

#[test]
fn questionnaires_are_scored_and_summarised_per_day_and_condition() {
    let r = Review::from_records(records()).unwrap();
    let q = &r.questionnaires[0];
    // Brooke's 4,2,… form → 75, "good"; TLX sorted 1 2 3 4 6 7 → (3 + 4) / 2
    assert_eq!(
        (q.day, q.sus_score, q.sus_grade, q.tlx_median),
        (3, Some(75.0), Some("good"), Some(3.5))
    );
    assert!(close(q.tlx_raw_mean.unwrap(), 23.0 / 6.0));
    type Summary<'a> = (
        u32,
        Condition,
        usize,
        Option<f64>,
        Option<&'a str>,
        Option<f64>,
    );
    let s: Vec<Summary> = r
        .survey_days
        .iter()
        .map(|s| {
            (
                s.day,
                s.condition,
                s.n,
                s.sus_mean,
                s.sus_grade,
                s.tlx_median,
            )
        })
        .collect();
    assert_eq!(
        s,
        vec![
            // all-neutral SUS → 50 (below "OK"); TLX 1 2 2 2 3 3 → 2
            (3, Condition::Teleop, 1, Some(75.0), Some("good"), Some(3.5)),
            (3, Condition::Align, 1, Some(50.0), Some("poor"), Some(2.0)),
            // TLX only: no SUS that day
            (4, Condition::Teleop, 1, None, None, Some(4.0)),
            // SUS 100 and 75 → 87.5; TLX medians 1 and 2 → 1.5
            (
                4,
                Condition::Align,
                2,
                Some(87.5),
                Some("excellent"),
                Some(1.5)
            ),
        ]
    );
    assert_eq!(r.survey_days[3].tasks, vec!["drink-from-cup".to_string()]);
}

#[test]
fn bad_and_missing_data_give_dashes_not_panics() {
    let mut rec = records();
    rec.models
        .push(model(11, Arm::Left, 8, TrainingScope::Today, f32::NAN, 5));
    // a ragged matrix is copied as it is; drawing code must cope
    rec.models[0].metrics.confusion = vec![vec![1]];
    rec.task_trials
        .push(trial(8, "drink-from-cup", Condition::Room, true, f64::NAN));
    let r = Review::from_records(rec).unwrap();
    let d4 = r.day(4).unwrap().arm(Arm::Left).unwrap();
    assert_eq!((d4.model_id, d4.test_accuracy_pct), (Some(11), None));
    // the NaN time is listed but enters no mean or trend
    let room = r
        .autonomy
        .iter()
        .find(|a| a.condition == Condition::Room)
        .unwrap();
    assert_eq!((room.attempted, room.time_s), (1, None));
    assert!(r.trends.iter().all(|t| t.condition != Condition::Room));
    // without days: one line saying what to run
    let mut none = records();
    none.days.clear();
    let e = Review::from_records(none).unwrap_err().to_string();
    assert!(e.contains("'p01' has no study days") && e.contains("myoteleop day --user p01"));
    // nothing at all but a day
    let bare = Records {
        user: "p02".into(),
        arms: vec![Arm::Left],
        days: vec![day(5, Phase::Standardized)],
        ..Records::default()
    };
    let r = Review::from_records(bare).unwrap();
    assert_eq!(r.days.len(), 1);
    assert!(r.trials.is_empty() && r.trends.is_empty() && r.survey_days.is_empty());
    assert_eq!(r.phase_boundary(), None);
    assert_eq!(r.accuracy_by_phase[0].accuracy_pct, None);
}
