//! The training screen through the TUI's public API: from the dashboard, train on stored
//! windows with a real background job, see progress and then accuracy and confusion matrices,
//! accept the models; leaving mid-training cancels.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

use chrono::NaiveDate;
use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use myoteleop::gesture::Gesture;
use myoteleop::profile::ProfileTemplate;
use myoteleop::signal::StreamInfo;
use myoteleop::signal::layout::Arm;
use myoteleop::store::{
    CollectionSession, EffortBand, Heatmap, SessionKind, SessionStatus, Store, Trial, User,
};
use myoteleop::tui::screens::ScreenId;
use myoteleop::tui::screens::training::Phase;
use myoteleop::tui::{App, AppEvent, CalibSetup};
use rand::{Rng, SeedableRng};
use ratatui::Terminal;
use ratatui::backend::TestBackend;

fn day() -> NaiveDate {
    NaiveDate::from_ymd_opt(2026, 12, 14).unwrap()
}

fn db(dir: &Path) -> PathBuf {
    dir.join("data").join("myoteleop.db")
}

/// A study participant with one collection session of `reps` trials per left gesture whose
/// heatmaps carry a gesture-specific bump (plus noise): learnable, but not by rote.
fn seed(dir: &Path, reps: u32) {
    let store = Store::open(&db(dir)).unwrap();
    let t = ProfileTemplate::builtin("study-participant").unwrap();
    let u = User::from_template("P01", "First", &t, "2026-12-14T08:00:00Z".into()).unwrap();
    store.create_user(&u).unwrap();
    let left = u.vocabulary[&Arm::Left].clone();
    let right = u.vocabulary[&Arm::Right].clone();
    let s = store
        .begin_session(CollectionSession {
            id: 0,
            user: "P01".into(),
            date: day(),
            seq_in_day: 0,
            kind: SessionKind::Collection,
            protocol: "test".into(),
            protocol_toml: String::new(),
            effort_band: Some(EffortBand {
                low_pct: 15.0,
                high_pct: 30.0,
            }),
            gestures: left.clone(),
            planned_trials: reps * left.len() as u32,
            status: SessionStatus::InProgress,
            started_utc: "2026-12-14T09:00:00Z".into(),
            ended_utc: None,
            recording: None,
            sample_rate_hz: 4000.0,
            notes: String::new(),
        })
        .unwrap();
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
    let mut index = 0;
    for rep in 0..reps {
        for (gi, &g) in left.iter().enumerate() {
            let r = if right.contains(&g) { g } else { Gesture::Rest };
            let labels = BTreeMap::from([(Arm::Left, g), (Arm::Right, r)]);
            let ri = right.iter().position(|x| *x == r).unwrap();
            let windows: Vec<Heatmap> = (0..25)
                .map(|_| {
                    Heatmap(
                        (0..256)
                            .map(|c| {
                                let (k, col) = if c < 128 { (gi, c % 16) } else { (ri, c % 16) };
                                let bump = if k > 0 && col / 3 == k { 30.0 } else { 0.0 };
                                5.0 + bump + rng.random_range(0.0..4.0f32)
                            })
                            .collect(),
                    )
                })
                .collect();
            let cue = u64::from(index) * 10_000;
            let trial = Trial {
                index,
                set: rep,
                rep: 0,
                gesture: g,
                labels,
                cue_start_ms: cue,
                hold_start_ms: cue + 3000,
                hold_end_ms: cue + 8000,
                kept_start_ms: cue + 4000,
                kept_start_sample: (cue + 4000) * 4,
                effort_pct_mvc: BTreeMap::new(),
                in_band: true,
                redo_of: None,
                marked_for_redo: false,
            };
            store.commit_trial(s.id, &trial, &windows).unwrap();
            index += 1;
        }
    }
}

fn press(a: &mut App, code: KeyCode) {
    a.update(AppEvent::Key(KeyEvent::new(code, KeyModifiers::NONE)));
}

fn screen(a: &App) -> String {
    let mut t = Terminal::new(TestBackend::new(80, 24)).unwrap();
    t.draw(|f| a.draw(f)).unwrap();
    let buf = t.backend().buffer().clone();
    (0..buf.area.height)
        .map(|y| {
            (0..buf.area.width)
                .map(|x| buf[(x, y)].symbol())
                .collect::<String>()
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn app(dir: &Path) -> (App, Receiver<AppEvent>) {
    let (tx, rx) = myoteleop::tui::event::channel();
    let info = StreamInfo {
        sample_rate_hz: 4000.0,
        n_channels: 256,
        label: "sim".into(),
    };
    let mut a = App::new(info, None, "demo", "2026-12-14")
        .with_calibration(CalibSetup::new(Some(db(dir)), None, day()))
        .with_events(tx);
    press(&mut a, KeyCode::Char('u'));
    press(&mut a, KeyCode::Enter);
    assert_eq!(a.active(), ScreenId::Dashboard);
    press(&mut a, KeyCode::Char('t'));
    assert_eq!(a.active(), ScreenId::Training);
    (a, rx)
}

/// Feeds the job's events to the app until `until` holds (or 120 s pass).
fn pump(a: &mut App, rx: &Receiver<AppEvent>, until: impl Fn(&App) -> bool) {
    let deadline = Instant::now() + Duration::from_secs(120);
    while !until(a) {
        assert!(Instant::now() < deadline, "timed out:\n{}", screen(a));
        if let Ok(ev) = rx.recv_timeout(Duration::from_millis(200)) {
            a.update(ev);
        }
    }
}

#[test]
fn training_shows_progress_then_accuracy_and_accepting_activates_the_models() {
    let dir = tempfile::tempdir().unwrap();
    seed(dir.path(), 6);
    let (mut a, rx) = app(dir.path());
    let s = screen(&a);
    assert!(s.contains("1 collection session(s)"), "{s}");
    assert!(s.contains("Enter trains"), "{s}");
    press(&mut a, KeyCode::Enter);
    assert_eq!(a.training().phase(), &Phase::Running);
    pump(&mut a, &rx, |a| a.training().progress().is_some());
    let s = screen(&a);
    assert!(s.contains("epoch 1/3"), "{s}");
    pump(&mut a, &rx, |a| a.training().phase() != &Phase::Running);
    assert_eq!(a.training().phase(), &Phase::Done, "{}", screen(&a));
    let s = screen(&a);
    for want in ["left arm", "right arm", "held-out", "a accepts", "w-flex"] {
        assert!(s.contains(want), "{want} missing:\n{s}");
    }
    let stored = a.training().stored().to_vec();
    assert_eq!(stored.len(), 2);
    // stored but not active until accepted
    let store = a.store().unwrap().clone();
    assert!(store.user("P01").unwrap().unwrap().active_model.is_empty());
    press(&mut a, KeyCode::Char('a'));
    assert_eq!(a.training().phase(), &Phase::Accepted);
    let active = store.user("P01").unwrap().unwrap().active_model;
    for r in &stored {
        assert_eq!(active[&r.arm], r.model_id);
    }
    // f fine-tunes the models just accepted, for one epoch
    press(&mut a, KeyCode::Char('f'));
    pump(&mut a, &rx, |a| a.training().progress().is_some());
    assert!(screen(&a).contains("epoch 1/1"), "{}", screen(&a));
    pump(&mut a, &rx, |a| a.training().phase() != &Phase::Running);
    assert_eq!(a.training().phase(), &Phase::Done, "{}", screen(&a));
    let tuned = a.training().stored().to_vec();
    assert_eq!(tuned.len(), 2);
    for r in &tuned {
        assert_eq!(r.fine_tuned_from, Some(active[&r.arm]), "{r:?}");
    }
    let s = screen(&a);
    assert!(
        s.contains(&format!("fine-tuned from model {}", active[&Arm::Left])),
        "{s}"
    );
}

#[test]
fn leaving_while_training_cancels_and_keeps_nothing_active() {
    let dir = tempfile::tempdir().unwrap();
    seed(dir.path(), 40);
    let (mut a, rx) = app(dir.path());
    press(&mut a, KeyCode::Enter);
    pump(&mut a, &rx, |a| a.training().progress().is_some());
    press(&mut a, KeyCode::Esc);
    assert_eq!(a.active(), ScreenId::Dashboard);
    // the job ends promptly after the cancel
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        match rx.recv_timeout(Duration::from_millis(500)) {
            Ok(AppEvent::Training(myoteleop::learn::job::JobEvent::Finished(r))) => {
                assert!(r.unwrap_err().contains("cancelled"));
                break;
            }
            Ok(_) => {}
            Err(_) => assert!(Instant::now() < deadline, "no end after cancel"),
        }
    }
    let store = a.store().unwrap().clone();
    assert!(store.user("P01").unwrap().unwrap().active_model.is_empty());
}
