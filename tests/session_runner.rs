//! The session runner through the library API: a UI that goes away mid-session loses no trial
//! and leaves the session resumable, not falsely "completed".

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use myoteleop::clock::ScaledClock;
use myoteleop::paths::DataPaths;
use myoteleop::profile::ProfileTemplate;
use myoteleop::protocol::runner::{RunnerSetup, RunnerUpdate, SessionRunner};
use myoteleop::protocol::{CueEvent, Protocol};
use myoteleop::signal::acquisition::AcquisitionConfig;
use myoteleop::signal::sim::{SimulatedSleeves, SleevesConfig};
use myoteleop::store::{SessionStatus, Store, User};
use myoteleop::study::FollowerConfig;

fn quick_mvc() -> Protocol {
    let text =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/mvc.toml"))
            .unwrap()
            .replace("cue_s = 3.0", "cue_s = 0.5")
            .replace("hold_s = 5.0", "hold_s = 1.5")
            .replace("keep_s = 4.0", "keep_s = 1.0")
            .replace("rest_s = 3.0", "rest_s = 0.5");
    Protocol::parse(Path::new("mvc.toml"), &text).unwrap()
}

/// User P1's quick MVC session on `date` with the simulated sleeves at 100× (`resume`: continue
/// the day's unfinished one).
fn quick_mvc_session(
    store: &Store,
    paths: &DataPaths,
    date: chrono::NaiveDate,
    resume: bool,
) -> RunnerSetup {
    let sleeves = SimulatedSleeves::new(SleevesConfig::demo(3)).unwrap();
    let control = sleeves.control();
    RunnerSetup {
        store: store.clone(),
        paths: paths.clone(),
        user: "P1".into(),
        protocol: quick_mvc(),
        date,
        resume,
        source: Box::new(sleeves),
        sim: Some((control, FollowerConfig::default())),
        clock: Arc::new(ScaledClock::new(100.0)),
        acquisition: AcquisitionConfig {
            drop_backlog: false,
            ..AcquisitionConfig::default()
        },
        auto_redo: false,
        online_accuracy: Default::default(),
        record_raw: !resume,
    }
}

#[test]
fn a_ui_that_goes_away_leaves_the_session_in_progress_with_its_trials() {
    let dir = tempfile::tempdir().unwrap();
    let paths = DataPaths::resolve(Some(&dir.path().join("myoteleop.db"))).unwrap();
    let store = Store::open(&paths.db).unwrap();
    let t = ProfileTemplate::builtin("study-participant").unwrap();
    store
        .create_user(&User::from_template("P1", "P1", &t, "2026-12-14T00:00:00Z".into()).unwrap())
        .unwrap();
    let date = chrono::NaiveDate::from_ymd_opt(2026, 12, 14).unwrap();
    let completed = Arc::new(AtomicUsize::new(0));
    let seen = completed.clone();
    let runner = SessionRunner::start(
        quick_mvc_session(&store, &paths, date, false),
        // the "UI" stops listening right after the first stored trial
        move |u| {
            if let RunnerUpdate::Engine {
                event: CueEvent::TrialCompleted { .. },
                ..
            } = u
            {
                seen.fetch_add(1, Ordering::SeqCst);
                return false;
            }
            true
        },
    )
    .unwrap();
    runner.join();
    assert_eq!(completed.load(Ordering::SeqCst), 1);
    let sessions = store.sessions("P1", Some(date)).unwrap();
    assert_eq!(sessions.len(), 1);
    assert_eq!(
        sessions[0].status,
        SessionStatus::InProgress,
        "not falsely completed"
    );
    let trials = store.trials(sessions[0].id).unwrap();
    assert_eq!(trials.len(), 1);
    assert_eq!(
        store.trial_windows(sessions[0].id, 0).unwrap().len(),
        24,
        "1 s kept = 24 windows"
    );
    // the MVC reference of the stored trial reached the user record
    let mut u = store.user("P1").unwrap().unwrap();
    assert!(u.mvc_reference_uv.values().any(|m| !m.is_empty()));

    // the vocabulary changes before the session is resumed: its plan would not be the
    // session's, so it is refused and the stored trial stays as it was
    let started_with = sessions[0].gestures.clone();
    u.vocabulary.insert(
        myoteleop::signal::Arm::Left,
        vec![
            myoteleop::gesture::Gesture::Rest,
            myoteleop::gesture::Gesture::Fist,
        ],
    );
    store.update_user(&u).unwrap();
    let e = SessionRunner::start(quick_mvc_session(&store, &paths, date, true), |_| true)
        .err()
        .expect("refused");
    let msg = e.to_string();
    assert!(
        msg.contains(&format!(
            "session {} was started with the gestures",
            sessions[0].id
        )) && msg.contains("cannot be resumed: start a new session"),
        "{msg}"
    );
    let after = store.sessions("P1", Some(date)).unwrap();
    assert_eq!(after.len(), 1);
    assert_eq!(after[0].gestures, started_with);
    assert_eq!(after[0].status, SessionStatus::InProgress);
    assert_eq!(store.trials(after[0].id).unwrap().len(), 1);
}
