//! The TUI's single event stream.
//!
//! Everything the app reacts to arrives as an [`AppEvent`] on one bounded `std::sync::mpsc`
//! channel: keys and resizes from the input thread, ticks from the tick thread, and acquisition
//! events from the acquisition thread's sink. One channel means one place where the app's state
//! changes, in arrival order, and the render loop only ever waits on that channel.
//!
//! The channel is bounded so a stalled terminal (a frozen ssh link, Ctrl-S) cannot make memory
//! grow without limit; producers that must never wait use `try_send`. The acquisition sink drops
//! RMS windows the display has no room for and counts them ("display dropped"): those samples
//! were processed — they are only not drawn — unlike the stream's own dropped samples, which the
//! pipeline never saw.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crossterm::event::{Event, KeyEvent, KeyEventKind};

use crate::live::LiveUpdate;
use crate::protocol::motion_runner::MotionUpdate;
use crate::protocol::runner::RunnerUpdate;
use crate::signal::acquisition::AcquisitionEvent;

/// Room in the event channel: about 2.5 s of 40 ms windows, far more than one draw needs.
pub const CHANNEL_CAPACITY: usize = 64;

/// Period of the tick thread (25 Hz, the window rate).
pub const TICK_PERIOD: Duration = Duration::from_millis(40);

/// How often the input thread checks whether it should stop.
const INPUT_POLL: Duration = Duration::from_millis(50);

/// How long the acquisition sink keeps retrying a one-off lifecycle event (start, end, failure)
/// on a full channel before giving up; it only runs when the thread is starting or finishing.
const LIFECYCLE_PATIENCE: Duration = Duration::from_secs(1);

/// Something the app reacts to. (Not `PartialEq`: live snapshots carry robot poses and depth
/// images that are not compared; tests match on the variant instead.)
#[derive(Debug, Clone)]
pub enum AppEvent {
    /// A key press (releases are filtered out by the input thread).
    Key(KeyEvent),
    /// A tick of the tick thread, ~25 Hz: time passes (stale-stream detection).
    Tick,
    /// The terminal was resized to (columns, rows).
    Resize(u16, u16),
    /// A message from the acquisition thread.
    Acquisition(AcquisitionEvent),
    /// Windows the display has dropped so far (cumulative), sent when the count changes.
    DisplayDropped(u64),
    /// A message from the donning screen's own acquisition thread (contact check).
    /// An event of the donning screen's stream, tagged with the stream's generation so that
    /// events still queued from a stream that was stopped are never counted by a new check.
    Donning(u64, AcquisitionEvent),
    /// A message from the session runner of the session screen.
    Runner(RunnerUpdate),
    /// A message from the training screen's job.
    Training(crate::learn::job::JobEvent),
    /// A message from the Motion Test runner.
    Motion(MotionUpdate),
    /// A message from the live-control runner.
    Live(LiveUpdate),
    /// Reading the terminal failed; the app cannot take keys any more and exits.
    InputFailed(String),
    /// A background thread (named) panicked. The panic hook has already restored the terminal,
    /// so the app exits rather than draw over the shell.
    ThreadPanicked(&'static str),
}

/// The app's event channel.
pub fn channel() -> (SyncSender<AppEvent>, Receiver<AppEvent>) {
    sync_channel(CHANNEL_CAPACITY)
}

/// Starts the thread that turns crossterm events into [`AppEvent`]s. It polls, so it notices
/// `stop` within 50 ms and never keeps the terminal's input after the TUI has closed.
pub fn spawn_input(
    tx: SyncSender<AppEvent>,
    stop: Arc<AtomicBool>,
) -> std::io::Result<JoinHandle<()>> {
    std::thread::Builder::new()
        .name("tui-input".into())
        .spawn(move || {
            while !stop.load(Ordering::SeqCst) {
                let ev = match crossterm::event::poll(INPUT_POLL) {
                    Ok(false) => continue,
                    Ok(true) => crossterm::event::read(),
                    Err(e) => Err(e),
                };
                let ev = match ev {
                    Ok(ev) => match map_terminal_event(ev) {
                        Some(ev) => ev,
                        None => continue,
                    },
                    Err(e) => {
                        tracing::error!(error = %e, "reading the terminal failed");
                        let _ = tx.send(AppEvent::InputFailed(e.to_string()));
                        return;
                    }
                };
                // Keys are rare and must not be lost: wait for room (the UI drains constantly).
                if tx.send(ev).is_err() {
                    return;
                }
            }
        })
}

/// The [`AppEvent`] for a crossterm event, if the app cares about it.
pub fn map_terminal_event(ev: Event) -> Option<AppEvent> {
    match ev {
        // Windows terminals report releases too; acting on both would double every key.
        Event::Key(k) if k.kind != KeyEventKind::Release => Some(AppEvent::Key(k)),
        Event::Resize(w, h) => Some(AppEvent::Resize(w, h)),
        _ => None,
    }
}

/// Starts the tick thread. Ticks are dropped when the channel is full: a late tick is useless.
pub fn spawn_ticker(
    tx: SyncSender<AppEvent>,
    period: Duration,
    stop: Arc<AtomicBool>,
) -> std::io::Result<JoinHandle<()>> {
    std::thread::Builder::new()
        .name("tui-tick".into())
        .spawn(move || {
            let mut next = Instant::now() + period;
            while !stop.load(Ordering::SeqCst) {
                let now = Instant::now();
                if next > now {
                    std::thread::sleep(next - now);
                }
                next += period;
                if let Err(TrySendError::Disconnected(_)) = tx.try_send(AppEvent::Tick) {
                    return;
                }
            }
        })
}

/// The acquisition thread's side of the channel: never blocks on the UI.
///
/// Windows and quality verdicts go with `try_send` and are dropped (and counted) when the
/// channel is full — the next ones follow within 40 ms / 0.5 s. The start, end and failure
/// events happen once and only when the stream starts or stops, so the sink retries them briefly
/// rather than lose them.
#[derive(Debug)]
pub struct AcquisitionSink {
    tx: SyncSender<AppEvent>,
    dropped: u64,
    reported: u64,
    target: SinkTarget,
}

/// Which screen an acquisition stream feeds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum SinkTarget {
    Monitor,
    /// The donning screen's stream of this generation.
    Donning(u64),
}

impl SinkTarget {
    fn wrap(self, ev: AcquisitionEvent) -> AppEvent {
        match self {
            SinkTarget::Monitor => AppEvent::Acquisition(ev),
            SinkTarget::Donning(g) => AppEvent::Donning(g, ev),
        }
    }
}

impl Drop for AcquisitionSink {
    /// The sink lives in the acquisition thread's closure, so it is dropped when that thread
    /// unwinds from a panic: tell the UI instead of leaving it waiting for windows.
    fn drop(&mut self) {
        if std::thread::panicking() {
            let _ = self.tx.try_send(AppEvent::ThreadPanicked("acquisition"));
        }
    }
}

impl AcquisitionSink {
    /// A sink sending into the app's channel (see [`channel`]).
    pub fn new(tx: SyncSender<AppEvent>) -> Self {
        AcquisitionSink {
            tx,
            dropped: 0,
            reported: 0,
            target: SinkTarget::Monitor,
        }
    }

    /// A sink for the donning screen's stream `generation`: its events arrive as
    /// [`AppEvent::Donning`].
    pub fn for_donning(tx: SyncSender<AppEvent>, generation: u64) -> Self {
        AcquisitionSink {
            tx,
            dropped: 0,
            reported: 0,
            target: SinkTarget::Donning(generation),
        }
    }

    /// Windows dropped so far because the display had no room.
    pub fn display_dropped(&self) -> u64 {
        self.dropped
    }

    /// Hands one event to the UI; `false` once the UI has gone (the acquisition then stops).
    pub fn deliver(&mut self, ev: AcquisitionEvent) -> bool {
        match ev {
            AcquisitionEvent::Window(_) | AcquisitionEvent::Quality(_) => {
                if self.dropped != self.reported {
                    match self.tx.try_send(AppEvent::DisplayDropped(self.dropped)) {
                        Ok(()) => self.reported = self.dropped,
                        Err(TrySendError::Full(_)) => {}
                        Err(TrySendError::Disconnected(_)) => return false,
                    }
                }
                let is_window = matches!(ev, AcquisitionEvent::Window(_));
                match self.tx.try_send(self.target.wrap(ev)) {
                    Ok(()) => true,
                    Err(TrySendError::Full(_)) => {
                        if is_window {
                            self.dropped += 1;
                        }
                        true
                    }
                    Err(TrySendError::Disconnected(_)) => false,
                }
            }
            lifecycle => {
                let ev = self.target.wrap(lifecycle);
                deliver_patiently(&self.tx, ev)
            }
        }
    }
}

/// The session runner's side of the channel: live windows and quality verdicts are dropped when
/// the channel is full; cue events, the start and the end wait briefly for room (as
/// [`AcquisitionSink`]'s lifecycle events), so the runner never blocks on a stalled UI.
pub fn runner_sink(tx: SyncSender<AppEvent>) -> impl FnMut(RunnerUpdate) -> bool + Send + 'static {
    move |u| match u {
        RunnerUpdate::Live { .. } | RunnerUpdate::Quality(_) => !matches!(
            tx.try_send(AppEvent::Runner(u)),
            Err(TrySendError::Disconnected(_))
        ),
        other => deliver_patiently(&tx, AppEvent::Runner(other)),
    }
}

/// The Motion Test runner's side of the channel: live strides are dropped when the channel is
/// full; motion events and the result wait briefly for room, as [`runner_sink`]'s do.
pub fn motion_sink(tx: SyncSender<AppEvent>) -> impl FnMut(MotionUpdate) -> bool + Send + 'static {
    move |u| match u {
        MotionUpdate::Live { .. } => !matches!(
            tx.try_send(AppEvent::Motion(u)),
            Err(TrySendError::Disconnected(_))
        ),
        other => deliver_patiently(&tx, AppEvent::Motion(other)),
    }
}

/// The live runner's side of the channel: snapshots are dropped when the channel is full (the
/// next follows within 50 ms) and control outputs are not forwarded at all (each snapshot already
/// carries the recent commands, mode and switches); the start, the stored trial and a failure wait
/// briefly for room, as [`runner_sink`]'s do, so the trial's result reaches the screen.
pub fn live_sink(tx: SyncSender<AppEvent>) -> impl FnMut(LiveUpdate) -> bool + Send + 'static {
    move |u| match u {
        LiveUpdate::Control(_) => true,
        LiveUpdate::Snapshot(_) => !matches!(
            tx.try_send(AppEvent::Live(u)),
            Err(TrySendError::Disconnected(_))
        ),
        other => deliver_patiently(&tx, AppEvent::Live(other)),
    }
}

fn deliver_patiently(tx: &SyncSender<AppEvent>, mut ev: AppEvent) -> bool {
    let deadline = Instant::now() + LIFECYCLE_PATIENCE;
    loop {
        match tx.try_send(ev) {
            Ok(()) => return true,
            Err(TrySendError::Disconnected(_)) => return false,
            Err(TrySendError::Full(back)) => {
                if Instant::now() >= deadline {
                    tracing::warn!(event = ?back, "UI not draining; lifecycle event lost");
                    return true;
                }
                ev = back;
                std::thread::sleep(Duration::from_millis(5));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::signal::acquisition::{MonitorFrame, StreamHealth};
    use crate::signal::window::RmsWindow;
    use crossterm::event::{KeyCode, KeyEventState, KeyModifiers};

    fn window(i: u64) -> AcquisitionEvent {
        AcquisitionEvent::Window(MonitorFrame {
            window: RmsWindow {
                index: i,
                start_sample: i * 160,
                rms_uv: vec![1.0; 256],
            },
            effort_uv: vec![1.0, 1.0],
            health: StreamHealth::default(),
        })
    }

    #[test]
    fn a_full_channel_drops_windows_counts_them_and_reports_the_count_before_the_next_window() {
        let (tx, rx) = sync_channel(2);
        let mut sink = AcquisitionSink::new(tx);
        for i in 0..5 {
            assert!(sink.deliver(window(i)));
        }
        assert_eq!(sink.display_dropped(), 3);
        let got: Vec<AppEvent> = rx.try_iter().collect();
        assert_eq!(got.len(), 2);
        assert!(sink.deliver(window(5)));
        assert!(matches!(
            rx.try_recv().unwrap(),
            AppEvent::DisplayDropped(3)
        ));
        assert!(matches!(
            rx.try_recv().unwrap(),
            AppEvent::Acquisition(AcquisitionEvent::Window(f)) if f.window.index == 5
        ));
        drop(rx);
        assert!(
            !sink.deliver(window(6)),
            "a closed UI stops the acquisition"
        );
    }

    #[test]
    fn lifecycle_events_wait_briefly_for_room_instead_of_being_dropped() {
        let (tx, rx) = sync_channel(1);
        let mut sink = AcquisitionSink::new(tx);
        assert!(sink.deliver(window(0)));
        let reader = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(30));
            rx.iter().take(2).collect::<Vec<_>>()
        });
        assert!(sink.deliver(AcquisitionEvent::Failed("cable".into())));
        let got = reader.join().unwrap();
        assert!(matches!(
            &got[1],
            AppEvent::Acquisition(AcquisitionEvent::Failed(r)) if r == "cable"
        ));
        assert_eq!(sink.display_dropped(), 0);
    }

    #[test]
    fn a_panicking_acquisition_thread_tells_the_ui() {
        let (tx, rx) = sync_channel(4);
        let mut sink = AcquisitionSink::new(tx);
        let t = std::thread::spawn(move || {
            sink.deliver(window(0));
            panic!("pipeline bug (expected in this test)");
        });
        assert!(t.join().is_err());
        let got: Vec<AppEvent> = rx.try_iter().collect();
        assert!(matches!(
            got.last(),
            Some(AppEvent::ThreadPanicked("acquisition"))
        ));
    }

    #[test]
    fn key_releases_are_ignored_and_resizes_pass() {
        let press = KeyEvent::new(KeyCode::Char('q'), KeyModifiers::NONE);
        let release = KeyEvent {
            kind: KeyEventKind::Release,
            state: KeyEventState::NONE,
            ..press
        };
        assert!(matches!(
            map_terminal_event(Event::Key(press)),
            Some(AppEvent::Key(k)) if k == press
        ));
        assert!(map_terminal_event(Event::Key(release)).is_none());
        assert!(matches!(
            map_terminal_event(Event::Resize(80, 24)),
            Some(AppEvent::Resize(80, 24))
        ));
        assert!(map_terminal_event(Event::FocusGained).is_none());
    }
}
