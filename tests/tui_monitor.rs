//! The signal monitor through the TUI's public API: build an `App` without a terminal, feed it
//! events and check what a `TestBackend` shows.

use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use myoteleop::gesture::Gesture;
use myoteleop::signal::StreamInfo;
use myoteleop::signal::acquisition::{AcquisitionEvent, MonitorFrame, StreamHealth};
use myoteleop::signal::layout::Arm;
use myoteleop::signal::quality::ContactVerdict;
use myoteleop::signal::sim::{SimControl, SimulatedSleeves, SleevesConfig};
use myoteleop::signal::window::RmsWindow;
use myoteleop::tui::{App, AppEvent, Message};
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;

fn info() -> StreamInfo {
    StreamInfo {
        sample_rate_hz: 4000.0,
        n_channels: 256,
        label: "sim (seed 7)".into(),
    }
}

fn app(sim: Option<SimControl>) -> App {
    App::new(info(), sim, "demo", "2026-12-14").with_sim_seed(7)
}

fn sim_control() -> SimControl {
    SimulatedSleeves::new(SleevesConfig::demo(7))
        .unwrap()
        .control()
}

/// A window with a left-to-right RMS gradient and the given efforts.
fn window(effort: [f32; 2]) -> AppEvent {
    AppEvent::Acquisition(AcquisitionEvent::Window(MonitorFrame {
        window: RmsWindow {
            index: 41,
            start_sample: 41 * 160,
            rms_uv: (0..256).map(|c| 2.0 + (c % 128) as f32 * 0.5).collect(),
        },
        effort_uv: effort.to_vec(),
        health: StreamHealth {
            nominal_rate_hz: 4000.0,
            measured_rate_hz: 3998.6,
            samples: 6720,
            dropped_samples: 17,
            nonfinite_samples: 0,
        },
    }))
}

fn key(c: char) -> AppEvent {
    AppEvent::Key(KeyEvent::new(KeyCode::Char(c), KeyModifiers::NONE))
}

fn render(app: &App, w: u16, h: u16) -> Buffer {
    let mut t = Terminal::new(TestBackend::new(w, h)).unwrap();
    t.draw(|f| app.draw(f)).unwrap();
    t.backend().buffer().clone()
}

fn row(buf: &Buffer, y: u16) -> String {
    (0..buf.area.width).map(|x| buf[(x, y)].symbol()).collect()
}

fn text(buf: &Buffer) -> String {
    (0..buf.area.height)
        .map(|y| row(buf, y))
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn at_80x24_the_status_bar_shows_user_day_source_rate_and_dropped_samples() {
    let mut a = app(None);
    a.update(window([12.5, 30.25]));
    let buf = render(&a, 80, 24);
    let status = row(&buf, 0);
    for want in [
        "demo",
        "2026-12-14",
        "sim (seed 7)",
        "4000 Hz",
        "meas 3999",
        "dropped 17",
    ] {
        assert!(
            status.contains(want),
            "{want:?} not in status bar {status:?}"
        );
    }
    assert!(
        !status.contains("non-finite"),
        "shown only when there are some"
    );
    let all = text(&buf);
    assert!(
        all.contains("Left arm") && all.contains("Right arm"),
        "{all}"
    );
    assert!(all.contains("12.5 µV") && all.contains("30.2 µV"), "{all}");
    assert!(all.contains("proximal") && all.contains("distal"));
    // left arm left, right arm right
    let left = all.find("Left arm").unwrap() % 81;
    let right = all.find("Right arm").unwrap() % 81;
    assert!(left < 40 && right >= 40, "{left} {right}");
}

#[test]
fn non_finite_samples_appear_in_the_status_bar_once_there_are_any() {
    let mut a = app(None);
    let AppEvent::Acquisition(AcquisitionEvent::Window(mut f)) = window([1.0, 1.0]) else {
        unreachable!()
    };
    f.health.nonfinite_samples = 9;
    a.update(AppEvent::Acquisition(AcquisitionEvent::Window(f)));
    let status = row(&render(&a, 80, 24), 0);
    assert!(status.contains("non-finite 9"), "{status}");
}

#[test]
fn contact_verdicts_are_marked_in_their_cells_and_counted_per_arm() {
    let mut a = app(None);
    a.update(window([5.0, 5.0]));
    let mut v = vec![ContactVerdict::Ok; 256];
    let faults = [
        (Arm::Left, 0, ContactVerdict::Dead, "D"),
        (Arm::Left, 37, ContactVerdict::Saturated, "S"),
        (Arm::Left, 127, ContactVerdict::Noisy, "N"),
        (Arm::Right, 64, ContactVerdict::Mains, "M"),
        (Arm::Right, 5, ContactVerdict::Invalid, "?"),
    ];
    for (arm, ch, verdict, _) in faults {
        v[arm.channels().start + ch] = verdict;
    }
    a.update(AppEvent::Acquisition(AcquisitionEvent::Quality(v)));
    for (w, h) in [(80, 24), (200, 60)] {
        let area = Rect::new(0, 0, w, h);
        let buf = render(&a, w, h);
        let mut marked = 0;
        for arm in Arm::BOTH {
            for ch in 0..128 {
                let cell = App::heatmap_cell(area, arm, ch).unwrap();
                let symbols: String = cell
                    .positions()
                    .map(|p| buf[p].symbol().to_string())
                    .collect::<String>()
                    .replace(' ', "");
                let expected = faults
                    .iter()
                    .find(|f| f.0 == arm && f.1 == ch)
                    .map_or("", |f| f.3);
                assert_eq!(symbols, expected, "{arm:?} channel {ch} at {w}x{h}");
                marked += usize::from(!symbols.is_empty());
            }
        }
        assert_eq!(marked, faults.len());
        let all = text(&buf);
        assert!(
            all.contains("3 non-ok") && all.contains("2 non-ok"),
            "{all}"
        );
        assert!(
            all.contains("D dead") && all.contains("M mains"),
            "legend: {all}"
        );
    }
}

#[test]
fn question_mark_shows_the_monitor_keys_and_esc_hides_them() {
    let mut a = app(Some(sim_control()));
    a.update(window([1.0, 1.0]));
    a.update(key('?'));
    let shown = text(&render(&a, 80, 24));
    for want in [
        "Help",
        "colour scale",
        "gesture",
        "re-don",
        "faults",
        "quit",
    ] {
        assert!(shown.contains(want), "{want:?} missing from help:\n{shown}");
    }
    a.update(AppEvent::Key(KeyEvent::new(
        KeyCode::Esc,
        KeyModifiers::NONE,
    )));
    let hidden = text(&render(&a, 80, 24));
    assert!(!hidden.contains("Help:"), "{hidden}");
    a.update(key('?'));
    a.update(key('?'));
    assert!(!a.help_open(), "? toggles");
}

#[test]
fn q_and_ctrl_c_quit() {
    let mut a = app(None);
    assert_eq!(
        a.on_key(KeyEvent::new(KeyCode::Char('q'), KeyModifiers::NONE)),
        Some(Message::Quit)
    );
    assert_eq!(
        a.on_key(KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL)),
        Some(Message::Quit)
    );
    assert!(!a.should_quit());
    a.update(key('q'));
    assert!(a.should_quit());
}

#[test]
fn sim_keys_steer_the_simulated_participant() {
    let control = sim_control();
    let mut a = app(Some(control.clone()));
    assert_eq!(control.get(Arm::Left).gesture, Gesture::Rest);
    a.update(key('g'));
    let c = control.get(Arm::Left);
    assert_eq!(c.gesture, Gesture::ALL[1]);
    assert_eq!(control.get(Arm::Right), c, "both arms");
    assert_eq!(
        c.effort_pct, 30.0,
        "leaving rest at 0 % starts at 30 % so something shows"
    );
    a.update(key('+'));
    assert_eq!(control.get(Arm::Right).effort_pct, 35.0);
    for _ in 0..30 {
        a.update(key('+'));
    }
    assert_eq!(control.get(Arm::Left).effort_pct, 100.0);
    for _ in 0..30 {
        a.update(key('-'));
    }
    assert_eq!(control.get(Arm::Left).effort_pct, 0.0);
    a.update(key('G'));
    a.update(key('G'));
    assert_eq!(
        control.get(Arm::Left).gesture,
        *Gesture::ALL.last().unwrap()
    );

    let sim = a.monitor().sim().unwrap();
    assert!(sim.faults());
    a.update(key('f'));
    assert!(!a.monitor().sim().unwrap().faults());
    assert_eq!(
        a.monitor().sim().unwrap().donning_seed(),
        7,
        "same placement"
    );
    a.update(key('r'));
    let sim = a.monitor().sim().unwrap();
    assert_eq!(sim.donnings(), 1);
    assert_ne!(sim.donning_seed(), 7);
    assert!(!sim.faults(), "re-donning keeps the fault setting");

    let shown = text(&render(&a, 80, 24));
    let g = Gesture::ALL.last().unwrap().name();
    // from rest at 0 %, the previous gesture starts at 30 % again
    assert!(shown.contains(&format!("{g} 30 % MVC")), "{shown}");
    assert!(
        shown.contains("faults off") && shown.contains("donning #1"),
        "{shown}"
    );
}

#[test]
fn without_a_simulation_the_sim_keys_do_nothing_and_are_not_offered() {
    let mut a = app(None);
    assert_eq!(
        a.on_key(KeyEvent::new(KeyCode::Char('g'), KeyModifiers::NONE)),
        None
    );
    a.update(key('?'));
    let shown = text(&render(&a, 80, 24));
    assert!(!shown.contains("re-don"), "{shown}");
    assert!(shown.contains("colour scale"));
}

#[test]
fn a_failed_stream_shows_its_reason_and_an_ended_one_says_so() {
    let mut a = app(None);
    a.update(window([1.0, 1.0]));
    a.update(AppEvent::Acquisition(AcquisitionEvent::Failed(
        "USB read timed out".into(),
    )));
    let shown = text(&render(&a, 80, 24));
    assert!(shown.contains("USB read timed out"), "{shown}");
    assert!(shown.contains("FAILED"), "{shown}");

    let mut a = app(None);
    a.update(window([1.0, 1.0]));
    a.update(AppEvent::Acquisition(AcquisitionEvent::Ended(
        StreamHealth {
            nominal_rate_hz: 4000.0,
            measured_rate_hz: 4000.0,
            samples: 40000,
            dropped_samples: 0,
            nonfinite_samples: 0,
        },
    )));
    let shown = text(&render(&a, 80, 24));
    assert!(
        shown.contains("STREAM ENDED") && shown.contains("40000 samples"),
        "{shown}"
    );
    assert!(row(&render(&a, 80, 24), 0).contains("stream ended"));
}

#[test]
fn display_dropped_windows_are_shown_apart_from_dropped_samples() {
    let mut a = app(None);
    a.update(window([1.0, 1.0]));
    a.update(AppEvent::DisplayDropped(4));
    let shown = text(&render(&a, 80, 24));
    assert!(shown.contains("display dropped 4"), "{shown}");
    assert!(shown.contains("dropped 17"));
}

#[test]
fn renders_without_panic_from_tiny_to_large_and_says_when_too_small() {
    let mut a = app(Some(sim_control()));
    for (w, h) in [
        (80, 24),
        (200, 60),
        (20, 5),
        (1, 1),
        (60, 20),
        (59, 40),
        (300, 100),
    ] {
        render(&a, w, h);
        a.update(window([3.0, 400.0]));
        a.update(key('?'));
        render(&a, w, h);
        a.update(key('?'));
    }
    let tiny = text(&render(&a, 20, 5));
    assert!(tiny.contains("Terminal too"), "{tiny}");
}

#[test]
fn cells_get_bigger_on_a_bigger_terminal() {
    let small = App::heatmap_cell(Rect::new(0, 0, 80, 24), Arm::Left, 0).unwrap();
    let big = App::heatmap_cell(Rect::new(0, 0, 200, 60), Arm::Left, 0).unwrap();
    assert!(
        big.width > small.width && big.height > small.height,
        "{small:?} {big:?}"
    );
    let right = App::heatmap_cell(Rect::new(0, 0, 200, 60), Arm::Right, 0).unwrap();
    assert!(right.x >= 100);
}

#[test]
fn drawing_a_monitor_frame_at_200x60_is_cheap() {
    let mut a = app(Some(sim_control()));
    a.update(window([20.0, 40.0]));
    a.update(AppEvent::Acquisition(AcquisitionEvent::Quality(vec![
        ContactVerdict::Noisy;
        256
    ])));
    let mut t = Terminal::new(TestBackend::new(200, 60)).unwrap();
    t.draw(|f| a.draw(f)).unwrap();
    let n = 50;
    let start = std::time::Instant::now();
    for _ in 0..n {
        a.update(window([20.0, 40.0]));
        t.draw(|f| a.draw(f)).unwrap();
    }
    let per_frame = start.elapsed() / n;
    println!("one 200x60 monitor frame (update + draw + diff): {per_frame:?}");
    // Generous bound so a loaded CI machine or a debug build does not fail; the target is 2 ms.
    assert!(
        per_frame < std::time::Duration::from_millis(50),
        "{per_frame:?}"
    );
}

#[test]
#[ignore = "prints the monitor for a look: cargo test --test tui_monitor -- --ignored --nocapture"]
fn show() {
    let mut a = app(Some(sim_control()));
    a.update(window([12.5, 30.25]));
    let mut v = vec![ContactVerdict::Ok; 256];
    v[3] = ContactVerdict::Dead;
    v[200] = ContactVerdict::Mains;
    a.update(AppEvent::Acquisition(AcquisitionEvent::Quality(v)));
    println!("{}", text(&render(&a, 80, 24)));
    a.update(key('?'));
    println!("{}", text(&render(&a, 80, 24)));
    a.update(key('?'));
    a.update(AppEvent::Acquisition(AcquisitionEvent::Failed(
        "reading session.rhd: unexpected end of file in data block 1234 (the recording is truncated)"
            .into(),
    )));
    println!("{}", text(&render(&a, 80, 24)));
}
