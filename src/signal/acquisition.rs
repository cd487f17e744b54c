//! The acquisition thread: pulls frames from a source at the stream's own pace, runs the
//! pipeline, and hands every 40 ms window (and a contact-quality verdict every half second) to
//! whoever listens — the TUI's event loop, a protocol engine, a recorder.
//!
//! It never waits on its listener: events go through a non-blocking sink, and a listener that
//! has gone away stops the thread. Pacing uses an injected [`Clock`], so tests run seconds of
//! stream in milliseconds with a manual clock. If processing falls more than `max_lag_s` behind
//! the stream (an overloaded machine), the backlog is read and discarded and counted as dropped
//! samples, as a hardware buffer overflow would be.

use std::collections::VecDeque;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use super::effort::effort_uv;
use super::pipeline::{Pipeline, PipelineConfig};
use super::quality::ContactVerdict;
use super::window::RmsWindow;
use super::{CHANNELS_PER_ARM, SignalError, SignalSource, StreamInfo};
use crate::clock::Clock;

/// Events a consumer's queue holds when the stream is a simulated participant who reacts to
/// what the consumer decided (cues, effort feedback, decoded gestures): the acquisition blocks
/// rather than run ahead, because a deeper queue would apply the participant's reactions seconds
/// late in stream time whenever the consumer is slower than the stream (a CNN decoder at
/// `--speed 100`), and the cues and the attempts would drift apart.
pub const CLOSED_LOOP_QUEUE: usize = 2;

/// Events a consumer's queue holds for an open-loop stream (hardware, a file): enough to ride
/// out a slow store write without blocking the acquisition.
pub const OPEN_LOOP_QUEUE: usize = 256;

/// The queue for a consumer, closed loop when a simulated participant is steered.
pub fn queue_capacity(closed_loop: bool) -> usize {
    if closed_loop {
        CLOSED_LOOP_QUEUE
    } else {
        OPEN_LOOP_QUEUE
    }
}

/// How the acquisition runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AcquisitionConfig {
    /// Mains frequency to notch, or `None`.
    pub mains_hz: Option<f64>,
    /// Span over which contact quality is judged, seconds.
    pub quality_span_s: f64,
    /// How far behind the stream processing may fall before the backlog is dropped, seconds.
    pub max_lag_s: f64,
    /// Drop the backlog when behind (live hardware, whose buffer would overflow). Off for
    /// simulations run faster than real time: they then run as fast as the machine allows.
    pub drop_backlog: bool,
    /// Also send every raw chunk of frames (for recording sessions).
    pub forward_frames: bool,
}

impl Default for AcquisitionConfig {
    fn default() -> Self {
        AcquisitionConfig {
            mains_hz: Some(60.0),
            quality_span_s: 0.5,
            max_lag_s: 0.5,
            drop_backlog: true,
            forward_frames: false,
        }
    }
}

/// Health of the stream, as the status bar shows it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StreamHealth {
    /// The rate the source declares.
    pub nominal_rate_hz: f64,
    /// Frames actually delivered per second over the last second.
    pub measured_rate_hz: f64,
    /// Frames processed since the start.
    pub samples: u64,
    /// Frames lost because processing fell behind.
    pub dropped_samples: u64,
    /// Non-finite samples seen (all channels together).
    pub nonfinite_samples: u64,
}

/// One 40 ms update: the window's RMS map plus per-arm effort.
#[derive(Debug, Clone, PartialEq)]
pub struct MonitorFrame {
    pub window: RmsWindow,
    /// 90th percentile of each arm's channel RMS, µV (one entry per 128-channel block).
    pub effort_uv: Vec<f32>,
    pub health: StreamHealth,
}

/// What the acquisition thread reports.
#[derive(Debug, Clone, PartialEq)]
pub enum AcquisitionEvent {
    /// The stream's rate, width and label, sent once at the start.
    Started(StreamInfo),
    Window(MonitorFrame),
    /// Raw frames (sample-major µV) starting at sample `start_sample`; sent before the windows
    /// they complete, only with `forward_frames`.
    Frames {
        start_sample: u64,
        frames: Vec<f32>,
    },
    /// A verdict for every channel over the last quality span.
    Quality(Vec<ContactVerdict>),
    /// The source has no more frames (end of file).
    Ended(StreamHealth),
    /// The source or pipeline failed; the message names the cause.
    Failed(String),
}

/// A running acquisition thread; stopping or dropping it ends the thread.
#[derive(Debug)]
pub struct Acquisition {
    stop: Arc<AtomicBool>,
    handle: Option<JoinHandle<()>>,
}

impl Acquisition {
    /// Starts the thread. `sink` receives events and returns `false` when nobody listens any more.
    pub fn spawn(
        mut source: Box<dyn SignalSource>,
        clock: Arc<dyn Clock>,
        config: AcquisitionConfig,
        mut sink: impl FnMut(AcquisitionEvent) -> bool + Send + 'static,
    ) -> Result<Acquisition, SignalError> {
        let info = source.info().clone();
        let pipeline = Pipeline::new(PipelineConfig {
            sample_rate_hz: info.sample_rate_hz,
            n_channels: info.n_channels,
            mains_hz: config.mains_hz,
        })?
        .with_quality();
        let stop = Arc::new(AtomicBool::new(false));
        let stop_flag = stop.clone();
        let handle = std::thread::Builder::new()
            .name("acquisition".into())
            .spawn(move || {
                let mut run = Run::new(pipeline, info, config);
                if !sink(AcquisitionEvent::Started(run.info.clone())) {
                    return;
                }
                let end = run.run(&mut *source, &*clock, &stop_flag, &mut sink);
                tracing::info!(?end, "acquisition ended");
            })
            .map_err(|e| SignalError::io("acquisition thread", e))?;
        Ok(Acquisition {
            stop,
            handle: Some(handle),
        })
    }

    /// Asks the thread to stop and waits for it.
    pub fn stop(mut self) {
        self.shutdown();
    }

    fn shutdown(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

impl Drop for Acquisition {
    fn drop(&mut self) {
        self.shutdown();
    }
}

struct Run {
    pipeline: Pipeline,
    info: StreamInfo,
    config: AcquisitionConfig,
    health: StreamHealth,
    recent: VecDeque<(Duration, u64)>,
    buf: Vec<f32>,
}

#[derive(Debug)]
enum End {
    Stopped,
    ListenerGone,
    SourceEnded,
    Failed,
}

impl Run {
    fn new(pipeline: Pipeline, info: StreamInfo, config: AcquisitionConfig) -> Self {
        Run {
            health: StreamHealth {
                nominal_rate_hz: info.sample_rate_hz,
                ..Default::default()
            },
            pipeline,
            info,
            config,
            recent: VecDeque::new(),
            buf: Vec::new(),
        }
    }

    fn run(
        &mut self,
        source: &mut dyn SignalSource,
        clock: &dyn Clock,
        stop: &AtomicBool,
        sink: &mut impl FnMut(AcquisitionEvent) -> bool,
    ) -> End {
        let fs = self.info.sample_rate_hz;
        let stride = self.pipeline.window_spec().stride as u64;
        // Quality spans are whole strides, so a verdict always follows a window.
        let quality_span = ((self.config.quality_span_s * fs) / stride as f64)
            .ceil()
            .max(1.0) as u64
            * stride;
        let max_lag = (self.config.max_lag_s * fs).round() as u64;
        let start = clock.now();
        let mut position = 0u64; // frames consumed from the source, processed or dropped
        loop {
            if stop.load(Ordering::SeqCst) {
                return End::Stopped;
            }
            let due = start + Duration::from_secs_f64((position + stride) as f64 / fs);
            clock.sleep_until(due);
            let elapsed = clock.now().saturating_sub(start);
            let expected = (elapsed.as_secs_f64() * fs) as u64;
            if self.config.drop_backlog && expected > position + stride + max_lag {
                let skip = expected - position - stride;
                self.buf.clear();
                match source.read_frames(&mut self.buf, skip as usize) {
                    Ok(n) => {
                        self.health.dropped_samples += n as u64;
                        position += n as u64;
                        tracing::warn!(dropped = n, "acquisition fell behind; backlog dropped");
                    }
                    Err(e) => return self.fail(sink, e),
                }
            }
            self.buf.clear();
            let n = match source.read_frames(&mut self.buf, stride as usize) {
                Ok(0) => {
                    sink(AcquisitionEvent::Ended(self.health));
                    return End::SourceEnded;
                }
                Ok(n) => n as u64,
                Err(e) => return self.fail(sink, e),
            };
            let start_sample = position;
            position += n;
            self.health.samples += n;
            if self.config.forward_frames
                && !sink(AcquisitionEvent::Frames {
                    start_sample,
                    frames: self.buf.clone(),
                })
            {
                return End::ListenerGone;
            }
            self.measure_rate(clock.now());
            let mut windows = Vec::new();
            self.pipeline.push(&self.buf, |w| windows.push(w));
            self.health.nonfinite_samples = self.pipeline.nonfinite_counts().iter().sum();
            for w in windows {
                let effort = w.rms_uv.chunks(CHANNELS_PER_ARM).map(effort_uv).collect();
                let frame = MonitorFrame {
                    window: w,
                    effort_uv: effort,
                    health: self.health,
                };
                if !sink(AcquisitionEvent::Window(frame)) {
                    return End::ListenerGone;
                }
            }
            if self
                .pipeline
                .quality()
                .is_some_and(|q| q.n_samples() >= quality_span)
                && let Some(q) = self.pipeline.take_quality()
                && !sink(AcquisitionEvent::Quality(q.assess()))
            {
                return End::ListenerGone;
            }
        }
    }

    fn fail(&self, sink: &mut impl FnMut(AcquisitionEvent) -> bool, e: SignalError) -> End {
        tracing::error!(error = %e, "acquisition failed");
        sink(AcquisitionEvent::Failed(e.to_string()));
        End::Failed
    }

    fn measure_rate(&mut self, now: Duration) {
        self.recent.push_back((now, self.health.samples));
        while self
            .recent
            .front()
            .is_some_and(|(t, _)| now.saturating_sub(*t) > Duration::from_secs(1))
        {
            self.recent.pop_front();
        }
        if let (Some((t0, s0)), Some((t1, s1))) = (self.recent.front(), self.recent.back()) {
            let dt = t1.saturating_sub(*t0).as_secs_f64();
            if dt > 0.0 {
                self.health.measured_rate_hz = (s1 - s0) as f64 / dt;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::clock::ManualClock;
    use crate::signal::sim::{SimulatedSleeves, SleevesConfig};
    use std::sync::mpsc;

    #[test]
    fn two_simulated_seconds_give_51_windows_and_4_quality_verdicts_without_sleeping() {
        let sim = SimulatedSleeves::new(SleevesConfig::demo(3)).unwrap();
        let clock = ManualClock::new();
        let (tx, rx) = mpsc::channel();
        let acq = Acquisition::spawn(
            Box::new(sim),
            Arc::new(clock.clone()),
            AcquisitionConfig::default(),
            move |e| tx.send(e).is_ok(),
        )
        .unwrap();
        let mut windows = 0;
        let mut verdicts = 0;
        let mut last = None;
        let t = std::time::Instant::now();
        for e in rx.iter() {
            match e {
                AcquisitionEvent::Window(f) => {
                    windows += 1;
                    assert_eq!(f.effort_uv.len(), 2);
                    last = Some(f);
                }
                AcquisitionEvent::Quality(v) => {
                    verdicts += 1;
                    assert_eq!(v.len(), 256);
                }
                AcquisitionEvent::Started(info) => assert_eq!(info.n_channels, 256),
                other => panic!("unexpected {other:?}"),
            }
            if verdicts == 4 {
                break;
            }
        }
        acq.stop();
        // A 0.5 s quality span is 12.5 strides, rounded up to 13 (2080 samples): the 4th verdict
        // comes after 8320 samples, when windows ending at 320, 480, …, 8320 number 51.
        assert_eq!(windows, 51);
        assert_eq!(verdicts, 4);
        let f = last.unwrap();
        assert_eq!(f.window.start_sample, 50 * 160);
        assert_eq!(f.health.samples, 8320);
        assert_eq!(f.health.dropped_samples, 0);
        assert!(
            (f.health.measured_rate_hz - 4000.0).abs() < 1.0,
            "{}",
            f.health.measured_rate_hz
        );
        assert!(clock.now() >= Duration::from_secs(2));
        assert!(t.elapsed() < Duration::from_secs(20));
    }
}
