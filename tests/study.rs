//! The simulated study end to end, on shortened protocols so it runs in CI: days 5–6 through
//! the library (the exploratory → standardized change: the right hand's vocabulary reduced by
//! a stored decision, questionnaires after the cup trial), and one day through the binary
//! (the JSON the issue names, and a second run refused without losing the first).

use std::path::{Path, PathBuf};

use assert_cmd::Command;
use chrono::NaiveDate;
use myoteleop::gesture::Gesture;
use myoteleop::paths::DataPaths;
use myoteleop::protocol::{Protocol, builtin};
use myoteleop::review::Review;
use myoteleop::signal::Arm;
use myoteleop::store::{Phase, Store};
use myoteleop::study::{StudyConfig, StudyOutcome, StudyProtocols, run_study};
use serde_json::Value;

/// A shipped protocol's text with fewer sets and short phases (cue 0.5 s, hold 1.5 s keeping 1 s).
fn shorten(text: &str) -> String {
    text.replace("cue_s = 3.0", "cue_s = 0.5")
        .replace("hold_s = 5.0", "hold_s = 1.5")
        .replace("keep_s = 4.0", "keep_s = 1.0")
        .replace("rest_s = 2.0", "rest_s = 0.5")
        .replace("rest_s = 3.0", "rest_s = 0.5")
        .replace("sets = 5", "sets = 2")
        .replace("sets = 3", "sets = 1")
}

fn quick(name: &str, text: &str) -> Protocol {
    Protocol::parse(Path::new(name), &shorten(text)).unwrap()
}

fn protocols() -> StudyProtocols {
    StudyProtocols {
        mvc: quick("mvc.toml", builtin::MVC_TOML),
        collection: quick("daily-calibration.toml", builtin::COLLECTION_TOML),
        targeted: quick("targeted-recollection.toml", builtin::TARGETED_TOML),
    }
}

fn paths(dir: &Path) -> DataPaths {
    DataPaths::resolve(Some(&dir.join("data").join("myoteleop.db"))).unwrap()
}

/// The review, reading only the store, headlines each day with the model the study says the
/// arm decoded with (from the activation log the study's training and rejections wrote).
fn assert_review_matches(store: &Store, user: &str, out: &StudyOutcome) {
    let review = Review::load(store, user).unwrap();
    for d in &out.days {
        let day = review.days.iter().find(|r| r.date == d.date).unwrap();
        for (arm, want) in [
            (Arm::Left, d.left_test_accuracy),
            (Arm::Right, d.right_test_accuracy),
        ] {
            let got = day.arm(arm).unwrap();
            assert_eq!(
                got.headline,
                myoteleop::review::report::Headline::Activated,
                "day {} {}",
                d.day,
                arm.name()
            );
            assert_eq!(
                got.test_accuracy_pct,
                want.map(|a| 100.0 * a),
                "day {} {}",
                d.day,
                arm.name()
            );
        }
        assert!(
            !store
                .model_activations(user, Some(d.date))
                .unwrap()
                .is_empty()
        );
    }
}

#[test]
fn days_five_and_six_reduce_the_right_vocabulary_and_store_everything() {
    let dir = tempfile::tempdir().unwrap();
    let paths = paths(dir.path());
    let store = Store::open(&paths.db).unwrap();
    let start: NaiveDate = "2026-03-02".parse().unwrap();
    let mut cfg = StudyConfig::paper("p-sim", 11, start);
    cfg.first_day = 5;
    cfg.days = 6;
    cfg.collection_sessions = 1;
    cfg.task_time_limit_s = 120.0;
    cfg.protocols = protocols();
    let mut events = 0;
    let out = run_study(&store, &paths, &cfg, &mut |_| events += 1).unwrap();
    assert!(events > 10);
    assert_eq!(out.days.len(), 2);
    let (d5, d6) = (&out.days[0], &out.days[1]);
    assert_eq!((d5.day, d5.phase), (5, Phase::Exploratory));
    assert_eq!((d6.day, d6.phase), (6, Phase::Standardized));
    assert_eq!((d5.right_vocabulary_size, d6.right_vocabulary_size), (5, 3));
    assert_eq!(d6.left_vocabulary_size, 5);
    assert_eq!(d6.date, start + chrono::Days::new(5));

    // the reduction is a stored decision from day 5's data, applied with the standardized mapping
    let user = store.user("p-sim").unwrap().unwrap();
    assert_eq!(user.template, "study-participant");
    assert_eq!(
        user.vocabulary[&Arm::Right],
        vec![
            Gesture::Rest,
            Gesture::WristFlexion,
            Gesture::WristExtension
        ]
    );
    let decisions = store.vocab_decisions("p-sim", None).unwrap();
    assert_eq!(decisions.len(), 1);
    assert_eq!((decisions[0].arm, decisions[0].size), (Arm::Right, 3));
    assert_eq!(decisions[0].date, d5.date);
    assert_eq!(decisions[0].candidates.len(), 5);
    assert_eq!(
        decisions[0].overridden,
        decisions[0].override_reason.is_some()
    );

    // every planned task trial is stored with what the outcome says
    for d in &out.days {
        let stored = store.task_trials("p-sim", Some(d.date)).unwrap();
        assert_eq!(stored.len(), d.tasks.len(), "day {}", d.day);
        for (s, t) in stored.iter().zip(&d.tasks) {
            assert_eq!(
                (&s.task, s.autonomy, s.time_s),
                (&t.name, t.condition, t.time_s)
            );
            assert!(t.time_s > 0.0 && t.time_s <= 120.0 + 1.0);
        }
        let recal = store.recalibrations("p-sim", Some(d.date)).unwrap();
        assert_eq!(recal.len() as u32, d.recalibrations);
        // the morning's contact check, and a re-check before every recalibration, stored as
        // the day's donning checks: fresh simulated donnings have no faulty electrodes
        let donnings = store.donnings("p-sim", Some(d.date)).unwrap();
        assert_eq!(donnings.len() as u32, 1 + d.recalibrations, "day {}", d.day);
        assert!(
            donnings
                .iter()
                .all(|c| c.passed && c.verdicts.len() == 256 && c.checklist.len() == 5)
        );
        assert!(
            recal
                .iter()
                .all(|r| r.note.contains("; contact re-check: rest RMS left "))
        );
        assert_eq!(d.collection_sessions, 1 + d.recalibrations);
        for a in [d.left_test_accuracy, d.right_test_accuracy] {
            let a = a.unwrap();
            assert!(a > 0.0 && a <= 1.0, "{a}");
        }
        // a Motion Test after training and after every trial, one more per recalibration
        assert_eq!(
            d.motion_test_accuracy.len(),
            1 + d.tasks.len() + d.recalibrations as usize
        );
        assert_eq!(
            store.motion_tests("p-sim", Some(d.date)).unwrap().len(),
            d.motion_test_accuracy.len()
        );
    }
    // the standardized cup trial was followed by SUS and TLX, linked to it
    let q = store.questionnaires("p-sim", Some(d6.date)).unwrap();
    assert_eq!(q.len(), 1);
    let trials = store.task_trials("p-sim", Some(d6.date)).unwrap();
    let linked = &trials[q[0].task_trial_seq.unwrap() as usize - 1];
    assert_eq!(linked.task, "drink-from-cup");
    assert_eq!(q[0].task, "drink-from-cup");
    let cup = d6
        .tasks
        .iter()
        .find(|t| t.name == "drink-from-cup")
        .unwrap();
    assert_eq!(cup.sus, Some(q[0].sus.unwrap().score()));
    assert!(d5.tasks.iter().all(|t| t.sus.is_none()));
    // the summary covers the one standardized cup trial
    let n_cup = usize::from(cup.completed);
    assert_eq!(out.summary.spearman_day_vs_cup_time.n, n_cup);
    assert_review_matches(&store, "p-sim", &out);
}

/// One simulated day of `user` (seed 5, one collection session) with at most one
/// recalibration, trials limited to `time_limit_s` and a Motion Test below `recalibrate_below`
/// failing: the store (in the returned directory), the outcome and the steps announced.
fn one_day_one_recalibration(
    user: &str,
    time_limit_s: f64,
    recalibrate_below: f64,
) -> (tempfile::TempDir, Store, StudyOutcome, Vec<String>) {
    let dir = tempfile::tempdir().unwrap();
    let paths = paths(dir.path());
    let store = Store::open(&paths.db).unwrap();
    let mut cfg = StudyConfig::paper(user, 5, "2026-03-02".parse().unwrap());
    cfg.days = 1;
    cfg.collection_sessions = 1;
    cfg.task_time_limit_s = time_limit_s;
    cfg.recalibrate_below = recalibrate_below;
    cfg.max_recalibrations = 1;
    cfg.protocols = protocols();
    let mut steps = Vec::new();
    let out = run_study(&store, &paths, &cfg, &mut |e| {
        if let myoteleop::study::StudyEvent::Step { what, .. } = e {
            steps.push(what);
        }
    })
    .unwrap();
    assert_review_matches(&store, user, &out);
    (dir, store, out, steps)
}

/// A researcher who finds the Motion Test after the day's training below their threshold
/// recalibrates before the first task, as after a trial: here every check counts as failed and
/// one recalibration a day is allowed, so the one there is must be the morning's.
#[test]
fn a_failed_check_after_training_recalibrates_before_the_first_task() {
    let (_dir, store, out, steps) = one_day_one_recalibration("p-morning", 15.0, 1.01);
    let d = &out.days[0];
    assert_eq!(d.recalibrations, 1);
    assert_eq!(d.collection_sessions, 2);
    let recal = store.recalibrations("p-morning", Some(d.date)).unwrap();
    assert_eq!(recal.len(), 1);
    // (a threshold over 100 % fails the resting arms' score too, which the note adds)
    assert!(
        recal[0]
            .note
            .starts_with("Motion Test mean real-time accuracy")
            && recal[0].note.contains("% after the day's training"),
        "{}",
        recal[0].note
    );
    // the researcher re-checked the contacts: the note gives each arm's rest RMS against
    // the morning's
    assert!(recal[0].note.contains("contact re-check: rest RMS left "));
    assert!(recal[0].note.contains("the calibration's), right "));
    assert_eq!(store.donnings("p-morning", Some(d.date)).unwrap().len(), 2);
    // the recalibration comes before the first task, and every check is stored
    let at = |prefix: &str| steps.iter().position(|s| s.starts_with(prefix)).unwrap();
    assert!(at("recalibration") < at("task "), "{steps:?}");
    assert_eq!(d.motion_test_accuracy.len(), 1 + 1 + d.tasks.len());
    assert_eq!(
        store.motion_tests("p-morning", Some(d.date)).unwrap().len(),
        d.motion_test_accuracy.len()
    );
}

/// A trial the participant could not complete makes the researcher recalibrate even when the
/// Motion Test after it passes: here no check can fail (threshold 0) and every trial runs out of
/// time, so the day's one recalibration must follow its first trial.
#[test]
fn a_failed_trial_recalibrates_though_the_motion_test_passes() {
    let (_dir, store, out, steps) = one_day_one_recalibration("p-failed", 3.0, 0.0);
    let d = &out.days[0];
    assert!(!d.tasks.is_empty() && d.tasks.iter().all(|t| !t.completed));
    assert_eq!(d.recalibrations, 1);
    let recal = store.recalibrations("p-failed", Some(d.date)).unwrap();
    assert_eq!(recal.len(), 1);
    let first = d.tasks[0].name.as_str();
    assert!(
        recal[0]
            .note
            .starts_with(&format!("the participant could not complete {first}")),
        "{}",
        recal[0].note
    );
    let at = |prefix: &str| steps.iter().position(|s| s.starts_with(prefix)).unwrap();
    assert!(at("task ") < at("recalibration"), "{steps:?}");
}

fn bin(dir: &Path) -> Command {
    let mut c = Command::cargo_bin("myoteleop").unwrap();
    c.env("MYOTELEOP_DB", paths(dir).db);
    c
}

fn db_path(dir: &Path) -> PathBuf {
    paths(dir).db
}

#[test]
fn the_study_command_prints_the_days_and_refuses_to_overwrite_a_participant() {
    let dir = tempfile::tempdir().unwrap();
    // bad settings are refused before anything runs
    let out = bin(dir.path())
        .args(["study", "--days", "0"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--days") && err.contains('0'), "{err}");
    let out = bin(dir.path())
        .args(["study", "--days", "1", "--user", "a b"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--user"));

    let quick_dir = dir.path().join("protocols");
    std::fs::create_dir_all(&quick_dir).unwrap();
    for (name, text) in [
        ("mvc.toml", builtin::MVC_TOML),
        ("daily-calibration.toml", builtin::COLLECTION_TOML),
        ("targeted-recollection.toml", builtin::TARGETED_TOML),
    ] {
        std::fs::write(quick_dir.join(name), shorten(text)).unwrap();
    }
    let out = bin(dir.path())
        .args([
            "study",
            "--days",
            "1",
            "--sessions",
            "1",
            "--start",
            "2026-03-01",
        ])
        .arg("--protocols")
        .arg(&quick_dir)
        .args(["--format", "json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    // the run says how to repeat it
    assert_eq!(v["start"], "2026-03-01");
    assert_eq!(v["seed"], 7);
    let day = &v["days"][0];
    assert_eq!(day["date"], "2026-03-01");
    for field in [
        "day",
        "phase",
        "left_test_accuracy",
        "right_test_accuracy",
        "right_vocabulary_size",
        "recalibrations",
        "tasks",
    ] {
        assert!(!day[field].is_null(), "days[0].{field} missing: {day}");
    }
    assert_eq!(day["phase"], "exploratory");
    assert_eq!(day["right_vocabulary_size"], 5);
    let tasks = day["tasks"].as_array().unwrap();
    assert_eq!(tasks.len(), 2);
    assert_eq!(tasks[0]["name"], "drink-from-cup");
    assert_eq!(tasks[0]["condition"], "teleop");
    for t in tasks {
        for f in ["time_s", "completed", "mode_switches"] {
            assert!(!t[f].is_null(), "{f} missing: {t}");
        }
    }
    let s = &v["summary"];
    for f in [
        "cup_trend_s_per_day",
        "spearman_day_vs_cup_time",
        "spearman_accuracy_vs_cup_time",
        "energy_drink_kitchen",
        "accuracy_left",
        "accuracy_right",
    ] {
        assert!(!s[f].is_null(), "summary.{f} missing: {s}");
    }
    assert_eq!(s["spearman_day_vs_cup_time"]["n"], 0);

    // a second study for the same participant is refused; the first is untouched
    let out = bin(dir.path())
        .args(["study", "--days", "1", "--sessions", "1"])
        .arg("--protocols")
        .arg(&quick_dir)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("sim-p01") && err.contains("already exists"),
        "{err}"
    );
    let store = Store::open(&db_path(dir.path())).unwrap();
    let day1: NaiveDate = "2026-03-01".parse().unwrap();
    assert_eq!(store.task_trials("sim-p01", Some(day1)).unwrap().len(), 2);
}
