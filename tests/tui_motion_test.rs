//! The Motion Test screen through the TUI's public API: opened from the dashboard, driven with
//! the runner's updates, checked on a `TestBackend`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use chrono::NaiveDate;
use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use myoteleop::control::{ContactReference, StabilityParams};
use myoteleop::gesture::Gesture;
use myoteleop::learn::motion_test::{
    MotionEvent, MotionItem, MotionPhase, MotionTestConfig, Tally,
};
use myoteleop::profile::ProfileTemplate;
use myoteleop::protocol::motion_runner::{ArmLive, MotionUpdate};
use myoteleop::signal::StreamInfo;
use myoteleop::signal::layout::Arm;
use myoteleop::store::{
    ContactRest, GestureMotionResult, MotionTestRecord, MotionTestTotals, Store, User,
};
use myoteleop::tui::screens::ScreenId;
use myoteleop::tui::screens::motion_test::Stage;
use myoteleop::tui::{App, AppEvent, CalibSetup};
use ratatui::Terminal;
use ratatui::backend::TestBackend;

fn day() -> NaiveDate {
    NaiveDate::from_ymd_opt(2026, 12, 14).unwrap()
}

fn db(dir: &Path) -> PathBuf {
    dir.join("data").join("myoteleop.db")
}

fn app(dir: &Path) -> App {
    {
        let store = Store::open(&db(dir)).unwrap();
        let t = ProfileTemplate::builtin("study-participant").unwrap();
        let u = User::from_template("P01", "First", &t, "2026-12-14T08:00:00Z".into()).unwrap();
        store.create_user(&u).unwrap();
    }
    let info = StreamInfo {
        sample_rate_hz: 4000.0,
        n_channels: 256,
        label: "sim (seed 7)".into(),
    };
    App::new(info, None, "demo", "2026-12-14").with_calibration(CalibSetup::new(
        Some(db(dir)),
        None,
        day(),
    ))
}

fn press(a: &mut App, code: KeyCode) {
    a.update(AppEvent::Key(KeyEvent::new(code, KeyModifiers::NONE)));
}

fn screen(a: &App) -> String {
    let mut t = Terminal::new(TestBackend::new(100, 30)).unwrap();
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

fn open_motion_test(a: &mut App) {
    press(a, KeyCode::Char('u'));
    press(a, KeyCode::Enter);
    assert_eq!(a.active(), ScreenId::Dashboard);
    assert!(screen(a).contains("Motion Test"));
    press(a, KeyCode::Char('e'));
    assert_eq!(a.active(), ScreenId::MotionTest);
}

const FLEX: MotionItem = MotionItem {
    arm: Arm::Left,
    gesture: Gesture::WristFlexion,
};

fn result(completed: bool) -> GestureMotionResult {
    GestureMotionResult {
        arm: Arm::Left,
        gesture: Gesture::WristFlexion,
        selection_time_ms: Some(120.0),
        completion_time_ms: completed.then_some(940.0),
        completed,
        realtime_accuracy: 0.9,
        decisions: 22,
        correct_decisions: 20,
        other_arm_active: 0,
        resting_arm_decisions: 0,
    }
}

#[test]
fn the_screen_shows_the_cue_live_decisions_progress_and_the_results() {
    let dir = tempfile::tempdir().unwrap();
    let mut a = app(dir.path());
    open_motion_test(&mut a);
    // no collection data today: the reason, not a panic
    let s = screen(&a);
    assert!(s.contains("no collection data on 2026-12-14"), "{s}");

    a.update(AppEvent::Motion(MotionUpdate::Started {
        items: vec![FLEX],
        config: MotionTestConfig::default(),
        classifier: BTreeMap::new(),
        // no donning check today: the screen must not speak of one
        contact_reference: ContactReference::NoCheck,
    }));
    a.update(AppEvent::Motion(MotionUpdate::Engine {
        event: MotionEvent::MotionStarted {
            index: 0,
            item: FLEX,
            at_ms: 3000.0,
            until_ms: 13_000.0,
        },
        now_ms: 3000.0,
    }));
    let live = MotionUpdate::Live {
        now_ms: 5000.0,
        arms: vec![
            ArmLive {
                arm: Arm::Left,
                decision: Gesture::WristFlexion,
                new_bad: 1,
                classes: vec![Gesture::Rest, Gesture::WristFlexion],
                smoothed: vec![0.1, 0.9],
            },
            ArmLive {
                arm: Arm::Right,
                decision: Gesture::Rest,
                // its contacts went bad: the gate holds it, and the screen says why
                new_bad: 3,
                classes: vec![Gesture::Rest, Gesture::WristExtension],
                smoothed: vec![0.95, 0.05],
            },
        ],
        phase: MotionPhase::Motion {
            index: 0,
            started_ms: 3000.0,
            until_ms: 13_000.0,
        },
        tally: Tally {
            onset_ms: Some(3400.0),
            selection_time_ms: Some(80.0),
            correct: 12,
            decisions: 13,
            other_arm_active: 0,
            resting_arm_decisions: 0,
        },
    };
    assert!(a.update(AppEvent::Motion(live)));
    assert_eq!(a.motion_test().stage(), &Stage::Running);
    let s = screen(&a);
    for want in [
        "WRIST-FLEXION now",
        "left arm",
        "correct 12 / 20",
        "time left 8.0 s",
        "(tested)",
        "(rests)",
        "0.90",
        "0.95",
        // (wrapped in the panel's width)
        "held at rest: 3 electrodes bad (no donning",
        "check today) (check the sleeve, or run a donning",
    ] {
        assert!(s.contains(want), "{want} missing:\n{s}");
    }
    assert_eq!(
        s.matches("held at rest").count(),
        1,
        "one flickering electrode on the left is tolerated:\n{s}"
    );
    press(&mut a, KeyCode::Char('?'));
    assert!(screen(&a).contains("cancel the test"));
    press(&mut a, KeyCode::Esc);

    // the right arm rested through the left's motion but decoded a motion in 16 of its 40
    // decisions: 60 % rest, which the screen flags
    let mut restless = result(true);
    (restless.resting_arm_decisions, restless.other_arm_active) = (40, 16);
    let results = vec![restless];
    a.update(AppEvent::Motion(MotionUpdate::Ended {
        record: MotionTestRecord {
            user: "P01".into(),
            date: day(),
            at_utc: "2026-12-14T10:00:00Z".into(),
            classifier: BTreeMap::new(),
            totals: MotionTestTotals::of(&results),
            results,
            stability: StabilityParams::default(),
            prepare_ms: 3000.0,
            timeout_ms: 10_000.0,
            correct_to_complete: 20,
            contact_rest: Some(ContactRest {
                held_s: [0.0, 12.4],
                test_s: 96.0,
            }),
        },
    }));
    let s = screen(&a);
    for want in [
        "results stored",
        "wrist-flexion",
        "0.94s",
        "yes",
        "90.0%",
        "totals: 1/1",
        "resting arms held rest: right 60.0 %",
        "would move the robot at rest",
        "the right arm for 12.4 s of the 96.0 s test",
    ] {
        assert!(s.contains(want), "{want} missing:\n{s}");
    }
    press(&mut a, KeyCode::Esc);
    assert_eq!(a.active(), ScreenId::Dashboard);
}

#[test]
fn esc_cancels_a_running_test_and_a_second_esc_goes_back() {
    let dir = tempfile::tempdir().unwrap();
    let mut a = app(dir.path());
    open_motion_test(&mut a);
    a.update(AppEvent::Motion(MotionUpdate::Started {
        items: vec![FLEX],
        config: MotionTestConfig::default(),
        classifier: BTreeMap::new(),
        contact_reference: ContactReference::DonningCheck,
    }));
    a.update(AppEvent::Motion(MotionUpdate::Engine {
        event: MotionEvent::Prepare {
            index: 0,
            item: FLEX,
            motion_at_ms: 3000.0,
        },
        now_ms: 1000.0,
    }));
    let s = screen(&a);
    assert!(
        s.contains("Relax") && s.contains("next: wrist-flexion (left arm) in 2.0 s"),
        "{s}"
    );
    press(&mut a, KeyCode::Esc);
    assert_eq!(a.motion_test().stage(), &Stage::Cancelled);
    assert!(screen(&a).contains("nothing stored"));
    press(&mut a, KeyCode::Esc);
    assert_eq!(a.active(), ScreenId::Dashboard);
}
