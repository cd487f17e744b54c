//! Shared helpers for the TUI screen tests that drive the app from the dashboard to the live
//! screen (included with `#[path]`; kept in `tests/common/`, so cargo builds no empty test target of it).
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use chrono::NaiveDate;
use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use myoteleop::profile::ProfileTemplate;
use myoteleop::robot::tasks::TaskId;
use myoteleop::signal::StreamInfo;
use myoteleop::store::{Store, User};
use myoteleop::tui::screens::ScreenId;
use myoteleop::tui::{App, AppEvent, CalibSetup};
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use ratatui::buffer::Buffer;

pub const DAY: &str = "2026-12-14";

pub fn day() -> NaiveDate {
    NaiveDate::parse_from_str(DAY, "%Y-%m-%d").unwrap()
}

pub fn db(dir: &Path) -> PathBuf {
    dir.join("data").join("myoteleop.db")
}

pub fn info() -> StreamInfo {
    StreamInfo {
        sample_rate_hz: 4000.0,
        n_channels: 256,
        label: "sim (seed 7)".into(),
    }
}

/// An app on a database holding one demo user, without background threads.
pub fn app(dir: &Path) -> App {
    {
        let store = Store::open(&db(dir)).unwrap();
        let t = ProfileTemplate::builtin("demo").unwrap();
        let u = User::from_template("P01", "First", &t, "2026-12-14T08:00:00Z".into()).unwrap();
        store.create_user(&u).unwrap();
    }
    App::new(info(), None, "demo", DAY).with_calibration(CalibSetup::new(
        Some(db(dir)),
        None,
        day(),
    ))
}

pub fn key(code: KeyCode) -> AppEvent {
    AppEvent::Key(KeyEvent::new(code, KeyModifiers::NONE))
}

pub fn draw(a: &App, w: u16, h: u16) -> Buffer {
    let mut t = Terminal::new(TestBackend::new(w, h)).unwrap();
    t.draw(|f| a.draw(f)).unwrap();
    t.backend().buffer().clone()
}

pub fn text(buf: &Buffer) -> String {
    (0..buf.area.height)
        .map(|y| {
            (0..buf.area.width)
                .map(|x| buf[(x, y)].symbol())
                .collect::<String>()
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// Opens the dashboard, the task picker, and starts `open-door` (the last task).
pub fn start_open_door(a: &mut App) {
    start_open_door_with(a, 0);
}

/// The same, pressing `a` in the picker `autonomy_presses` times first.
pub fn start_open_door_with(a: &mut App, autonomy_presses: usize) {
    a.update(key(KeyCode::Char('u')));
    a.update(key(KeyCode::Enter));
    assert_eq!(a.active(), ScreenId::Dashboard);
    a.update(key(KeyCode::Char('l')));
    let s = text(&draw(a, 120, 40));
    for t in TaskId::ALL {
        assert!(
            s.contains(t.name()),
            "{} missing from the picker:\n{s}",
            t.name()
        );
    }
    a.update(key(KeyCode::Up)); // wraps to the last task
    assert_eq!(a.dashboard().picker(), Some(TaskId::OpenDoor));
    for _ in 0..autonomy_presses {
        a.update(key(KeyCode::Char('a')));
    }
    a.update(key(KeyCode::Enter));
    assert_eq!(a.active(), ScreenId::Live);
}
