//! Drawing the signal monitor: one frame at 200x60 (target ≤ 2 ms), fed a new window and a set of
//! contact verdicts, rendered into ratatui's TestBackend (the diff against the previous frame
//! included, as on a real terminal).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use myoteleop::signal::StreamInfo;
use myoteleop::signal::acquisition::{AcquisitionEvent, MonitorFrame, StreamHealth};
use myoteleop::signal::quality::ContactVerdict;
use myoteleop::signal::window::RmsWindow;
use myoteleop::tui::{App, AppEvent};
use ratatui::Terminal;
use ratatui::backend::TestBackend;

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

criterion_group!(benches, monitor_frame);
criterion_main!(benches);
