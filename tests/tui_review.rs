//! The review screen through the TUI's public API at 80×24: opened from the dashboard with
//! `r`, its six tabs on a database filled through the Store API, the day chosen with ↑/↓,
//! help, and a user without study days told what to run.

#[path = "common/review_fixtures.rs"]
mod fixtures;

use std::path::Path;

use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use myoteleop::signal::StreamInfo;
use myoteleop::tui::screens::ScreenId;
use myoteleop::tui::screens::review::Tab;
use myoteleop::tui::{App, AppEvent, CalibSetup};
use ratatui::Terminal;
use ratatui::backend::TestBackend;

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

/// The app on the dashboard of the `nth` user (0: P01, 1: P02).
fn dashboard(dir: &Path, nth: usize) -> App {
    let info = StreamInfo {
        sample_rate_hz: 4000.0,
        n_channels: 256,
        label: "sim".into(),
    };
    let today = fixtures::date(4);
    let mut a = App::new(info, None, "demo", today.to_string()).with_calibration(CalibSetup::new(
        Some(fixtures::db(dir)),
        None,
        today,
    ));
    press(&mut a, KeyCode::Char('u'));
    for _ in 0..nth {
        press(&mut a, KeyCode::Down);
    }
    press(&mut a, KeyCode::Enter);
    assert_eq!(a.active(), ScreenId::Dashboard, "{}", screen(&a));
    a
}

#[test]
fn the_review_screen_shows_every_tab_of_the_study() {
    let dir = tempfile::tempdir().unwrap();
    fixtures::seed(dir.path());
    let mut a = dashboard(dir.path(), 0);
    assert!(screen(&a).contains("r review"), "{}", screen(&a));
    press(&mut a, KeyCode::Char('r'));
    assert_eq!(a.active(), ScreenId::Review);
    assert_eq!(a.review().tab(), Tab::Accuracy);

    let s = screen(&a);
    for want in [
        "Review P01",
        "1 Accuracy",
        "6 SUS/TLX",
        "left hand %",
        "standardized phase from day 3",
        "62.5",
        "100.0",
        "exploratory  left 68.8 ± 8.8 % · right 50.0 %",
    ] {
        assert!(s.contains(want), "{want} missing:\n{s}");
    }
    // day 2's right hand has no model
    let day2 = s.lines().find(|l| l.contains("2026-12-11")).unwrap();
    assert!(day2.contains('—'), "{day2}");

    // confusion: the latest day first, ↑ goes back a day
    press(&mut a, KeyCode::Right);
    assert_eq!(a.review().tab(), Tab::Confusion);
    let s = screen(&a);
    assert!(s.contains("day 4 · 2026-12-13"), "{s}");
    assert!(
        s.contains("w-flex") && s.contains("model 7: 93.8 % held-out"),
        "{s}"
    );
    press(&mut a, KeyCode::Up);
    press(&mut a, KeyCode::Up);
    let s = screen(&a);
    assert!(s.contains("day 2 · 2026-12-11"), "{s}");
    assert!(s.contains("also that day: #3 today 87.5 %"), "{s}");
    assert!(s.contains("no model trained on this day's data"), "{s}");
    assert_eq!(a.review().selected_day().unwrap().index, 2);

    press(&mut a, KeyCode::Char('3'));
    let s = screen(&a);
    assert!(s.contains("drink-from-cup") && s.contains("-34.0"), "{s}");
    press(&mut a, KeyCode::Char('4'));
    let s = screen(&a);
    assert!(s.contains("vs teleop") && s.contains("-75"), "{s}");
    press(&mut a, KeyCode::Char('5'));
    let s = screen(&a);
    assert!(s.contains("Motion Tests") && s.contains("5 of 6"), "{s}");
    assert!(
        s.contains("sleeve-shift") && s.contains("slid distally"),
        "{s}"
    );
    press(&mut a, KeyCode::Char('6'));
    let s = screen(&a);
    assert!(s.contains("97.5") && s.contains("excellent"), "{s}");
    // ← wraps from the first tab to the last
    press(&mut a, KeyCode::Char('1'));
    press(&mut a, KeyCode::Left);
    assert_eq!(a.review().tab(), Tab::Questionnaires);

    press(&mut a, KeyCode::Char('?'));
    let s = screen(&a);
    assert!(s.contains("Help: Review") && s.contains("reload"), "{s}");
    press(&mut a, KeyCode::Esc);
    press(&mut a, KeyCode::Esc);
    assert_eq!(a.active(), ScreenId::Dashboard);
}

#[test]
fn a_user_without_study_days_is_told_what_to_run() {
    let dir = tempfile::tempdir().unwrap();
    fixtures::seed(dir.path());
    let mut a = dashboard(dir.path(), 1);
    press(&mut a, KeyCode::Char('r'));
    assert_eq!(a.active(), ScreenId::Review);
    assert!(a.review().review().is_none());
    let s = screen(&a);
    assert!(s.contains("no study days"), "{s}");
    assert!(
        a.review()
            .error()
            .unwrap()
            .contains("myoteleop day --user P02")
    );
    // every key is harmless without a review
    for k in [
        KeyCode::Down,
        KeyCode::Up,
        KeyCode::Right,
        KeyCode::Char('3'),
    ] {
        press(&mut a, k);
    }
    screen(&a);
}

/// With the activation log, a day shows the model its hand decoded with: day 2's retrain
/// (model 4, 62.5 %) activated and rolled back to the morning's model 3 (87.5 %) is listed as
/// rolled back; day 3's model, never activated, and day 4's left hand, rolled back to day 1's
/// model, leave those days without an accuracy of their own.
#[test]
fn the_review_shows_the_model_each_day_decoded_with_not_a_rejected_retrain() {
    use myoteleop::signal::Arm;
    use myoteleop::store::Store;
    let dir = tempfile::tempdir().unwrap();
    fixtures::seed(dir.path());
    {
        let store = Store::open(&fixtures::db(dir.path())).unwrap();
        for (day, arm, id) in [
            (2, Arm::Left, 3),
            (2, Arm::Left, 4),
            (2, Arm::Left, 3),
            (4, Arm::Left, 1),
        ] {
            store
                .set_active_model("P01", arm, id, fixtures::date(day), None)
                .unwrap();
        }
    }
    let mut a = dashboard(dir.path(), 0);
    press(&mut a, KeyCode::Char('r'));
    let s = screen(&a);
    let row = |day: &str| {
        s.lines()
            .find(|l| l.contains(day) && !l.contains("Hz"))
            .unwrap()
            .to_string()
    };
    assert!(row("2026-12-11").contains("87.5"), "{s}");
    assert!(!row("2026-12-11").contains("62.5"), "{s}");
    // days 3 and 4: no model of the day decoded (day 3 went on with model 3, day 4 with 1)
    assert!(row("2026-12-12").contains('—'), "{s}");
    assert!(row("2026-12-13").contains('—'), "{s}");
    // day 1 precedes the left hand's first logged activation: the earlier rule, model 1
    assert!(row("2026-12-10").contains("75.0"), "{s}");
    press(&mut a, KeyCode::Right);
    let s = screen(&a);
    assert!(s.contains("day 4 · 2026-12-13"), "{s}");
    assert!(s.contains("decoded with an earlier day's model"), "{s}");
    assert!(s.contains("trained that day: #7 today 93.8 % (not"), "{s}");
    press(&mut a, KeyCode::Up);
    let s = screen(&a);
    assert!(s.contains("none of this day's models was activated"), "{s}");
    press(&mut a, KeyCode::Up);
    let s = screen(&a);
    assert!(s.contains("model 3: 87.5 % held-out"), "{s}");
    assert!(
        s.contains("also that day: #4 today 62.5 % (rolled back)"),
        "{s}"
    );
}

/// The line of the dashboard that holds `what`.
fn line_with(s: &str, what: &str) -> String {
    s.lines()
        .find(|l| l.contains(what))
        .unwrap_or("")
        .to_string()
}

#[test]
fn the_dashboard_ticks_what_the_day_holds_and_flags_a_model_older_than_a_collection() {
    use myoteleop::store::{CollectionSession, SessionKind, SessionStatus, Store};
    let dir = tempfile::tempdir().unwrap();
    fixtures::seed(dir.path());
    let a = dashboard(dir.path(), 0);
    // Day 4 of the fixture: both arms' models and two cup trials, no donning, MVC or Motion Test.
    let s = screen(&a);
    assert!(line_with(&s, "Donning").contains("[>]"), "{s}");
    assert!(line_with(&s, "Collection").contains("[ ]"), "{s}");
    let training = line_with(&s, "Training");
    assert!(training.contains("[x]"), "{s}");
    assert!(line_with(&s, "Motion Test").contains("[ ]"), "{s}");
    let live = line_with(&s, "Live control");
    assert!(
        live.contains("[x]") && live.contains("2 task trial(s) today, 2 completed"),
        "{s}"
    );
    let t = a.dashboard().today().unwrap().clone();
    assert!(t.training_done() && t.models.len() == 2, "{t:?}");
    assert_eq!(t.next_step(), Some(0));

    // A collection completed after the day's models makes them stale.
    drop(a);
    {
        let store = Store::open(&fixtures::db(dir.path())).unwrap();
        let s = store
            .begin_session(CollectionSession {
                id: 0,
                user: "P01".into(),
                date: fixtures::date(4),
                seq_in_day: 0,
                kind: SessionKind::Collection,
                protocol: "daily-calibration".into(),
                protocol_toml: String::new(),
                effort_band: None,
                gestures: Vec::new(),
                planned_trials: 0,
                status: SessionStatus::InProgress,
                started_utc: "2026-12-13T16:00:00Z".into(),
                ended_utc: None,
                recording: None,
                sample_rate_hz: 4000.0,
                notes: String::new(),
            })
            .unwrap();
        store
            .update_session(&CollectionSession {
                status: SessionStatus::Completed,
                ended_utc: Some("2026-12-13T16:20:00Z".into()),
                ..s
            })
            .unwrap();
    }
    let a = dashboard(dir.path(), 0);
    let t = a.dashboard().today().unwrap().clone();
    assert_eq!(t.collections_completed, 1);
    assert!(!t.training_done(), "{t:?}");
    let s = screen(&a);
    assert!(line_with(&s, "Collection").contains("[x]"), "{s}");
    assert!(line_with(&s, "Training").contains("[ ]"), "{s}");
    assert!(s.contains("t retrains"), "{s}");
}
