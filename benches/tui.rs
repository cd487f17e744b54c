//! Drawing the signal monitor: one frame at 200x60 (target ≤ 2 ms), fed a new window and a set of
//! contact verdicts, rendered into ratatui's TestBackend (the diff against the previous frame
//! included, as on a real terminal). Drawing the live-control screen from a snapshot of the real
//! home at 140x45 (target: 30 fps within one core, i.e. well under 33 ms a frame), and shading
//! the two 80x40-pixel camera views into their half-block cells.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use myoteleop::control::{CommandSlot, Mode, Motion, SafetyState};
use myoteleop::gesture::Gesture;
use myoteleop::live::snapshot::TaskView;
use myoteleop::live::{ArmView, LiveSnapshot, LiveUpdate};
use myoteleop::robot::tasks::{Task, TaskId};
use myoteleop::robot::{CameraId, Robot, drawing};
use myoteleop::signal::StreamInfo;
use myoteleop::signal::acquisition::{AcquisitionEvent, MonitorFrame, StreamHealth};
use myoteleop::signal::layout::Arm;
use myoteleop::signal::quality::ContactVerdict;
use myoteleop::signal::window::RmsWindow;
use myoteleop::tui::screens::{LiveScreen, Screen};
use myoteleop::tui::widgets::DepthView;
use myoteleop::tui::{App, AppEvent};
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::widgets::Widget;

fn frame(k: u64) -> AppEvent {
    let rms: Vec<f32> = (0..256)
        .map(|c| 5.0 + ((c as u64 * 7 + k) % 40) as f32)
        .collect();
    AppEvent::Acquisition(AcquisitionEvent::Window(MonitorFrame {
        window: RmsWindow {
            index: k,
            start_sample: k * 160,
            rms_uv: rms,
        },
        effort_uv: vec![30.0, 20.0],
        health: StreamHealth {
            nominal_rate_hz: 4000.0,
            measured_rate_hz: 4000.0,
            samples: k * 160,
            dropped_samples: 0,
            nonfinite_samples: 0,
        },
    }))
}

fn monitor_frame(c: &mut Criterion) {
    let info = StreamInfo {
        sample_rate_hz: 4000.0,
        n_channels: 256,
        label: "sim (seed 1)".into(),
    };
    let mut app = App::new(info, None, "demo", "2026-12-14");
    let mut verdicts = vec![ContactVerdict::Ok; 256];
    verdicts[5] = ContactVerdict::Dead;
    verdicts[140] = ContactVerdict::Mains;
    app.update(AppEvent::Acquisition(AcquisitionEvent::Quality(verdicts)));
    let mut terminal = Terminal::new(TestBackend::new(200, 60)).unwrap();
    let mut k = 0;
    c.bench_function("tui/monitor_frame_200x60", |b| {
        b.iter(|| {
            k += 1;
            app.update(frame(k));
            terminal.draw(|f| app.draw(f)).unwrap();
            black_box(terminal.backend().buffer().area.width)
        })
    });
}

/// A snapshot at the start of `drink-from-cup` with both cameras, as the runner sends it.
fn live_snapshot() -> LiveSnapshot {
    let task = Task::new(TaskId::DrinkFromCup, 1);
    let sim = task.start().unwrap();
    let mapping = myoteleop::profile::ProfileTemplate::builtin("demo")
        .unwrap()
        .mapping;
    LiveSnapshot {
        now_ms: 1000.0,
        mode: Mode::ArmDrive,
        bindings: mapping.of_mode(Mode::ArmDrive).copied().collect(),
        safety: SafetyState::Live,
        arms: [Arm::Left, Arm::Right]
            .map(|arm| ArmView {
                arm,
                gesture: Gesture::WristFlexion,
                confidence: 0.9,
                votes: 9,
            })
            .to_vec(),
        recent_commands: (0..8)
            .map(|k| CommandSlot {
                at_ms: 200.0 + 100.0 * k as f64,
                until_ms: 300.0 + 100.0 * k as f64,
                mode: Mode::ArmDrive,
                motions: vec![(Arm::Left, Motion::BaseForward)],
            })
            .collect(),
        decision_age_ms: 20.0,
        decision_timeout_ms: 120.0,
        chord_held_ms: None,
        mode_switches: 2,
        switching_time_s: 3.0,
        robot: sim.state(),
        links: sim.link_poses().clone(),
        footprints: drawing::footprints(&sim),
        task: Some(TaskView {
            id: "drink-from-cup".into(),
            criterion: TaskId::DrinkFromCup.criterion().into(),
            elapsed_s: 1.0,
            time_limit_s: 300.0,
            complete: false,
            subgoals: Some((1, 6)),
        }),
        cameras: Some([
            sim.render_depth(CameraId::Head, 80, 40).unwrap(),
            sim.render_depth(CameraId::Wrist, 80, 40).unwrap(),
        ]),
        decode_us: 900.0,
        contact_new_bad: [0, 0],
        contact_reference: myoteleop::control::ContactReference::DonningCheck,
        lidar_points: myoteleop::robot::Robot::lidar(&sim).points_world(),
        vote_window: 11,
        assist: myoteleop::autonomy::AssistView {
            condition: myoteleop::autonomy::Condition::Teleop,
            monitor: None,
            align: myoteleop::autonomy::assist::AlignState::Idle,
            nav: myoteleop::autonomy::assist::NavState::Idle,
            auto_mode: None,
            arm_guard: Vec::new(),
        },
        no_progress_s: 0.0,
        robot_holds: Vec::new(),
    }
}

fn live_frame(c: &mut Criterion) {
    let base = live_snapshot();
    let mut screen = LiveScreen::default();
    let mut terminal = Terminal::new(TestBackend::new(140, 45)).unwrap();
    let mut k = 0u64;
    c.bench_function("tui/live_frame_140x45", |b| {
        b.iter(|| {
            // a new snapshot every frame (time and heading move), as while live
            k += 1;
            let mut s = base.clone();
            s.now_ms += k as f64 * 50.0;
            s.robot.base.heading_rad += k as f64 * 0.01;
            screen.on_update(LiveUpdate::Snapshot(Box::new(s)));
            terminal.draw(|f| screen.draw(f, f.area())).unwrap();
            black_box(terminal.backend().buffer().area.width)
        })
    });
    let cams = base.cameras.clone().unwrap();
    let mut buf = Buffer::empty(Rect::new(0, 0, 160, 20));
    c.bench_function("tui/camera_views_2x80x40px", |b| {
        b.iter(|| {
            DepthView { image: &cams[0] }.render(Rect::new(0, 0, 80, 20), &mut buf);
            DepthView { image: &cams[1] }.render(Rect::new(80, 0, 80, 20), &mut buf);
            black_box(buf.area.width)
        })
    });
}

criterion_group!(benches, monitor_frame, live_frame);
criterion_main!(benches);
