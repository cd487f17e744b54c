//! The calibration screens through the TUI's public API: users, today's dashboard, donning and
//! the session screen, driven with events and checked on a `TestBackend`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use chrono::NaiveDate;
use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use myoteleop::gesture::Gesture;
use myoteleop::profile::ProfileTemplate;
use myoteleop::protocol::donning::Gate;
use myoteleop::protocol::plan::PlannedTrial;
use myoteleop::protocol::runner::RunnerUpdate;
use myoteleop::protocol::{CueEvent, Protocol};
use myoteleop::signal::StreamInfo;
use myoteleop::signal::acquisition::AcquisitionEvent;
use myoteleop::signal::layout::Arm;
use myoteleop::signal::quality::ContactVerdict;
use myoteleop::store::{
    CollectionSession, EffortBand, SessionKind, SessionStatus, Store, Trial, User,
};
use myoteleop::tui::screens::ScreenId;
use myoteleop::tui::screens::session::Stage;
use myoteleop::tui::{App, AppEvent, CalibSetup, SourceSpec};
use ratatui::Terminal;
use ratatui::backend::TestBackend;

fn day() -> NaiveDate {
    NaiveDate::from_ymd_opt(2026, 12, 14).unwrap()
}

fn db(dir: &Path) -> PathBuf {
    dir.join("data").join("myoteleop.db")
}

fn info() -> StreamInfo {
    StreamInfo {
        sample_rate_hz: 4000.0,
        n_channels: 256,
        label: "sim (seed 7)".into(),
    }
}

fn app(dir: &Path) -> App {
    App::new(info(), None, "demo", "2026-12-14").with_calibration(CalibSetup::new(
        Some(db(dir)),
        None,
        day(),
    ))
}

/// Creates users through the store, then closes it so the app can open it.
fn seed_users(dir: &Path, users: &[(&str, &str)]) {
    let store = Store::open(&db(dir)).unwrap();
    let t = ProfileTemplate::builtin("study-participant").unwrap();
    for (id, name) in users {
        let u = User::from_template(id, name, &t, "2026-12-14T08:00:00Z".into()).unwrap();
        store.create_user(&u).unwrap();
    }
}

fn press(a: &mut App, code: KeyCode) {
    a.update(AppEvent::Key(KeyEvent::new(code, KeyModifiers::NONE)));
}

fn key(a: &mut App, c: char) {
    press(a, KeyCode::Char(c));
}

fn typed(a: &mut App, s: &str) {
    for c in s.chars() {
        key(a, c);
    }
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

/// Opens the users screen and selects `id` (the list is sorted by id).
fn select(a: &mut App, id: &str) {
    key(a, 'u');
    let i = a.users().rows().iter().position(|r| r.id == id).unwrap();
    for _ in 0..i {
        press(a, KeyCode::Down);
    }
    press(a, KeyCode::Enter);
    assert_eq!(a.active(), ScreenId::Dashboard);
}

#[test]
fn the_user_list_shows_the_database_users_and_enter_selects_one() {
    let dir = tempfile::tempdir().unwrap();
    seed_users(dir.path(), &[("P01", "First"), ("P02", "Second")]);
    let mut a = app(dir.path());
    key(&mut a, 'u');
    assert_eq!(a.active(), ScreenId::Users);
    let s = screen(&a);
    for want in ["P01", "First", "P02", "Second", "study-participant"] {
        assert!(s.contains(want), "{want} missing:\n{s}");
    }
    select(&mut a, "P02");
    assert_eq!(a.user(), "P02");
    let s = screen(&a);
    assert!(s.lines().next().unwrap().contains("P02"), "{s}");
}

#[test]
fn the_form_creates_a_user_and_shows_a_bad_id_inline() {
    let dir = tempfile::tempdir().unwrap();
    let mut a = app(dir.path());
    key(&mut a, 'u');
    key(&mut a, 'n');
    typed(&mut a, "bad id?");
    press(&mut a, KeyCode::Enter);
    let s = screen(&a);
    assert!(s.contains("invalid user id"), "{s}");
    assert!(a.users().form().is_some(), "the form stays open");
    for _ in 0..7 {
        press(&mut a, KeyCode::Backspace);
    }
    // `q` types into the field instead of quitting
    typed(&mut a, "q01");
    press(&mut a, KeyCode::Tab);
    typed(&mut a, "Quinn");
    press(&mut a, KeyCode::Enter);
    assert!(!a.should_quit());
    assert!(a.users().form().is_none(), "{}", screen(&a));
    assert!(
        a.users()
            .rows()
            .iter()
            .any(|r| r.id == "q01" && r.name == "Quinn")
    );
    assert!(a.store().unwrap().user("q01").unwrap().is_some());
    // a second time: the id exists
    key(&mut a, 'n');
    typed(&mut a, "q01");
    press(&mut a, KeyCode::Enter);
    assert!(screen(&a).contains("already exists"));
}

#[test]
fn a_database_that_cannot_be_opened_is_a_line_on_screen_not_a_crash() {
    let dir = tempfile::tempdir().unwrap();
    let _held = Store::open(&db(dir.path())).unwrap();
    let mut a = app(dir.path());
    key(&mut a, 'u');
    let s = screen(&a);
    assert!(s.contains("in use"), "{s}");
}

#[test]
fn the_dashboard_shows_mvc_missing_until_the_user_has_references() {
    let dir = tempfile::tempdir().unwrap();
    seed_users(dir.path(), &[("P01", "First")]);
    let mut a = app(dir.path());
    select(&mut a, "P01");
    let t = a.dashboard().today().unwrap().clone();
    assert!(!t.mvc_done() && !t.donning_done);
    let s = screen(&a);
    assert!(
        s.contains("2026-12-14") && s.contains("MVC") && s.contains("not done"),
        "{s}"
    );
    assert!(s.contains("Training") && s.contains("Live control"), "{s}");

    let store = a.store().unwrap().clone();
    let mut u = store.user("P01").unwrap().unwrap();
    for (arm, v) in u.vocabulary.clone() {
        let refs: BTreeMap<Gesture, f32> = v
            .into_iter()
            .filter(|g| *g != Gesture::Rest)
            .map(|g| (g, 100.0))
            .collect();
        u.mvc_reference_uv.insert(arm, refs);
    }
    store.update_user(&u).unwrap();
    press(&mut a, KeyCode::Esc);
    key(&mut a, 'd');
    assert!(a.dashboard().today().unwrap().mvc_done());
    assert!(screen(&a).contains("references for every gesture"));
}

fn quality(a: &App, bad_per_arm: usize) -> AppEvent {
    let mut v = vec![ContactVerdict::Ok; 256];
    for i in 0..bad_per_arm {
        v[i] = ContactVerdict::Dead;
        v[128 + i] = ContactVerdict::Noisy;
    }
    AppEvent::Donning(a.donning().generation(), AcquisitionEvent::Quality(v))
}

#[test]
fn donning_moves_the_gate_and_an_override_is_saved_with_its_reason() {
    let dir = tempfile::tempdir().unwrap();
    seed_users(dir.path(), &[("P01", "First")]);
    let mut a = app(dir.path());
    select(&mut a, "P01");
    key(&mut a, 'o');
    assert_eq!(a.active(), ScreenId::Donning);
    assert_eq!(a.donning().check().gate(), &Gate::ChecklistIncomplete);
    a.update(quality(&a, 0));
    assert_eq!(a.donning().check().gate(), &Gate::ChecklistIncomplete);
    for c in ['1', '2', '3', '4', '5'] {
        key(&mut a, c);
    }
    assert!(matches!(
        a.donning().check().gate(),
        Gate::Checking { have: 0, .. }
    ));
    // verdicts still queued from an earlier, stopped stream are not counted
    let stale = match quality(&a, 10) {
        AppEvent::Donning(g, ev) => AppEvent::Donning(g + 1, ev),
        other => other,
    };
    a.update(stale);
    assert!(matches!(
        a.donning().check().gate(),
        Gate::Checking { have: 0, .. }
    ));
    a.update(quality(&a, 10));
    assert!(
        screen(&a).contains("checking contacts 1/6"),
        "{}",
        screen(&a)
    );
    // not allowed yet: nothing saved
    key(&mut a, 's');
    for _ in 0..5 {
        a.update(quality(&a, 10));
    }
    assert!(matches!(a.donning().check().gate(), Gate::Failed { .. }));
    let s = screen(&a);
    assert!(s.contains("FAILED") && s.contains("10 / 10"), "{s}");
    assert!(s.contains("D"), "dead marks on the grid");
    key(&mut a, 'o');
    typed(&mut a, "skin irritation, quick session");
    press(&mut a, KeyCode::Enter);
    assert!(matches!(
        a.donning().check().gate(),
        Gate::Overridden { .. }
    ));
    key(&mut a, 's');
    let store = a.store().unwrap().clone();
    let recs = store.donnings("P01", Some(day())).unwrap();
    assert_eq!(recs.len(), 1, "{}", screen(&a));
    assert!(!recs[0].passed);
    assert_eq!(
        recs[0].override_reason.as_deref(),
        Some("skin irritation, quick session")
    );
    assert_eq!(recs[0].bad_per_arm, vec![10, 10]);
    assert_eq!(recs[0].checklist.len(), 5);
    press(&mut a, KeyCode::Esc);
    assert!(a.dashboard().today().unwrap().donning_done);
}

#[test]
fn a_passed_check_is_saved_and_r_restarts_it() {
    let dir = tempfile::tempdir().unwrap();
    seed_users(dir.path(), &[("P01", "First")]);
    let mut a = app(dir.path());
    select(&mut a, "P01");
    key(&mut a, 'o');
    for c in ['1', '2', '3', '4', '5'] {
        key(&mut a, c);
    }
    for _ in 0..6 {
        a.update(quality(&a, 2));
    }
    assert_eq!(a.donning().check().gate(), &Gate::Passed);
    assert!(screen(&a).contains("PASSED"));
    key(&mut a, 'r');
    assert!(matches!(
        a.donning().check().gate(),
        Gate::Checking { have: 0, .. }
    ));
    for _ in 0..6 {
        a.update(quality(&a, 2));
    }
    key(&mut a, 's');
    let recs = a.store().unwrap().donnings("P01", Some(day())).unwrap();
    assert!(recs.len() == 1 && recs[0].passed);
}

fn session_record() -> CollectionSession {
    CollectionSession {
        id: 4,
        user: "P01".into(),
        date: day(),
        seq_in_day: 2,
        kind: SessionKind::Collection,
        protocol: "daily-calibration".into(),
        protocol_toml: String::new(),
        effort_band: Some(EffortBand {
            low_pct: 15.0,
            high_pct: 30.0,
        }),
        gestures: vec![Gesture::Rest, Gesture::WristFlexion],
        planned_trials: 30,
        status: SessionStatus::InProgress,
        started_utc: "2026-12-14T09:00:00Z".into(),
        ended_utc: None,
        recording: None,
        sample_rate_hz: 4000.0,
        notes: String::new(),
    }
}

fn planned() -> PlannedTrial {
    PlannedTrial {
        set: 0,
        rep: 1,
        gesture: Gesture::WristFlexion,
        labels: BTreeMap::from([
            (Arm::Left, Gesture::WristFlexion),
            (Arm::Right, Gesture::WristFlexion),
        ]),
    }
}

fn engine(event: CueEvent, now_s: f64) -> AppEvent {
    AppEvent::Runner(RunnerUpdate::Engine { event, now_s })
}

fn live(now_s: f64, pct: f32) -> AppEvent {
    AppEvent::Runner(RunnerUpdate::Live {
        now_s,
        rms_uv: vec![5.0; 256],
        effort_uv: [40.0, 42.0],
        effort_pct: [Some(pct), Some(pct)],
    })
}

#[test]
fn the_session_screen_follows_the_runner_updates_to_the_summary() {
    let dir = tempfile::tempdir().unwrap();
    seed_users(dir.path(), &[("P01", "First")]);
    let mut a = app(dir.path());
    select(&mut a, "P01");
    key(&mut a, 'c');
    assert_eq!(a.active(), ScreenId::Session);
    // no stream in this app: the screen says so instead of starting
    assert!(matches!(a.session().stage(), Stage::Failed(_)));
    assert!(screen(&a).contains("cannot run"));

    a.update(AppEvent::Runner(RunnerUpdate::Started {
        session: session_record(),
        planned: 30,
        done: 0,
    }));
    a.update(engine(
        CueEvent::CueStarted {
            index: 2,
            trial: planned(),
            redo_of: None,
            hold_at_s: 13.0,
        },
        10.0,
    ));
    a.update(live(10.6, 5.0));
    let s = screen(&a);
    for want in [
        "WRIST FLEXION",
        "GET READY  2.4 s",
        "trial 3/30",
        "set 1 rep 2",
        "15-30 % MVC",
    ] {
        assert!(s.contains(want), "{want:?} missing:\n{s}");
    }
    a.update(engine(
        CueEvent::HoldStarted {
            index: 2,
            at_s: 13.0,
            until_s: 18.0,
        },
        13.0,
    ));
    a.update(live(14.0, 22.5));
    let s = screen(&a);
    assert!(s.contains("HOLD  4.0 s") && s.contains("22.5 %"), "{s}");
    let trial = Trial {
        index: 2,
        set: 0,
        rep: 1,
        gesture: Gesture::WristFlexion,
        labels: planned().labels,
        cue_start_ms: 10_000,
        hold_start_ms: 13_000,
        hold_end_ms: 18_000,
        kept_start_ms: 14_000,
        kept_start_sample: 56_000,
        effort_pct_mvc: BTreeMap::from([(Arm::Left, 22.0), (Arm::Right, 24.0)]),
        in_band: true,
        redo_of: None,
        marked_for_redo: false,
    };
    a.update(engine(
        CueEvent::TrialCompleted {
            trial,
            windows: Vec::new(),
            effort_uv: BTreeMap::new(),
        },
        18.0,
    ));
    let s = screen(&a);
    assert!(s.contains("in band") && s.contains("22.0 %"), "{s}");
    // abort asks first
    key(&mut a, 'a');
    assert!(screen(&a).contains("Abort the session?"));
    key(&mut a, 'n');
    assert!(!screen(&a).contains("Abort the session?"));

    let mut ended = session_record();
    ended.status = SessionStatus::Completed;
    a.update(AppEvent::Runner(RunnerUpdate::Ended {
        session: ended,
        trials: 30,
    }));
    let s = screen(&a);
    assert!(
        s.contains("completed") && s.contains("30 trials stored") && s.contains("1 in band"),
        "{s}"
    );
    press(&mut a, KeyCode::Esc);
    assert_eq!(a.active(), ScreenId::Dashboard);
}

#[test]
fn help_lists_each_screens_keys() {
    let dir = tempfile::tempdir().unwrap();
    seed_users(dir.path(), &[("P01", "First")]);
    let mut a = app(dir.path());
    key(&mut a, '?');
    assert!(screen(&a).contains("today's dashboard"));
    key(&mut a, '?');
    select(&mut a, "P01");
    key(&mut a, 'o');
    key(&mut a, '?');
    let s = screen(&a);
    assert!(s.contains("Help: Donning") && s.contains("override"), "{s}");
}

/// A shipped protocol with short phases (cue 0.5 s, hold 1.5 s keeping 1 s, rest 0.5 s).
fn quick(path: &str) -> Protocol {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
    let text = std::fs::read_to_string(&p)
        .unwrap()
        .replace("cue_s = 3.0", "cue_s = 0.5")
        .replace("hold_s = 5.0", "hold_s = 1.5")
        .replace("keep_s = 4.0", "keep_s = 1.0")
        .replace("rest_s = 2.0", "rest_s = 0.5")
        .replace("rest_s = 3.0", "rest_s = 0.5");
    Protocol::parse(&p, &text).unwrap()
}

#[test]
fn a_real_mvc_session_runs_on_the_simulated_sleeves_to_its_end() {
    let dir = tempfile::tempdir().unwrap();
    seed_users(dir.path(), &[("P01", "First")]);
    let mut setup = CalibSetup::new(
        Some(db(dir.path())),
        Some(SourceSpec::Sim {
            seed: 7,
            faults: false,
            mains_hz: 60.0,
        }),
        day(),
    );
    setup.mvc = quick("sessions/mvc.toml");
    setup.speed = Some(200.0);
    let (tx, rx) = myoteleop::tui::event::channel();
    let mut a = App::new(info(), None, "demo", "2026-12-14")
        .with_calibration(setup)
        .with_events(tx);
    select(&mut a, "P01");
    key(&mut a, 'm');
    let deadline = Instant::now() + Duration::from_secs(10);
    while !matches!(a.session().stage(), Stage::Ended { .. } | Stage::Failed(_)) {
        assert!(
            Instant::now() < deadline,
            "no end within 10 s: {:?}",
            a.session().stage()
        );
        if let Ok(ev) = rx.recv_timeout(Duration::from_millis(100)) {
            a.update(ev);
        }
    }
    let Stage::Ended { session, .. } = a.session().stage().clone() else {
        panic!("{:?}", a.session().stage());
    };
    assert_eq!(session.status, SessionStatus::Completed);
    assert!(!a.session().results().is_empty());
    assert!(screen(&a).contains("MVC references stored"));
    press(&mut a, KeyCode::Esc);
    assert!(a.dashboard().today().unwrap().mvc_done(), "{}", screen(&a));
}
