//! The terminal interface: a thin shell over the library for clinicians who calibrate the
//! sleeves and supervise control.
//!
//! - [`event`]: the single event channel ([`AppEvent`]) fed by the input, tick and acquisition
//!   threads.
//! - [`app`]: the state ([`App`]) and the one place it changes (`update`/`apply` of
//!   [`Message`]s).
//! - [`screens`]: screens as components mapping state to widgets and keys to messages; the
//!   first is the signal monitor.
//! - [`widgets`]: heatmap grid, effort bar, status bar, help overlay.
//! - [`theme`] holds the colours.
//!
//! No signal processing happens here: the acquisition thread delivers RMS windows, efforts and
//! contact verdicts ready to show. Logging goes through `tracing` (to the CLI's log file), never
//! to the screen.

pub mod app;
pub mod calib;
pub mod event;
pub mod screens;
pub mod source;
pub mod stream;
pub mod theme;
pub mod widgets;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Receiver;

use anyhow::Context;

pub use app::{App, Message};
pub use calib::CalibSetup;
pub use event::AppEvent;
pub use source::SourceSpec;

use crate::clock::SystemClock;
use crate::signal::acquisition::{Acquisition, AcquisitionConfig};
use event::{AcquisitionSink, CHANNEL_CAPACITY, TICK_PERIOD};

/// What the TUI runs on.
pub struct TuiOptions {
    /// Where samples come from; the TUI runs it on an acquisition thread.
    pub source: Box<dyn crate::signal::SignalSource>,
    /// Present when the source is the simulated sleeves: the monitor then offers keys to steer the simulated participant.
    pub sim: Option<crate::signal::sim::SimControl>,
    /// Seed the simulated sleeves were built with (their donning is `Donning::random(sim_seed)`);
    /// re-donning derives new placements from it.
    pub sim_seed: u64,
    /// Whether the simulated sleeves start with the demo contact faults.
    pub sim_faults: bool,
    /// Mains frequency to notch, or `None` for no notch.
    pub mains_hz: Option<f64>,
    /// Shown in the status bar, e.g. "demo".
    pub user: String,
    /// Shown in the status bar, e.g. "2026-12-14"; the day sessions and donnings are recorded on.
    pub day: String,
    /// Where the donning check and sessions open their own, fresh stream (`None`: they cannot).
    pub source_spec: Option<SourceSpec>,
    /// The database (from `DataPaths`), opened when a calibration screen first needs it.
    pub db: Option<std::path::PathBuf>,
}

/// Runs the TUI until the user quits. The terminal is restored on every way out: normal exit,
/// errors (before this returns) and panics (ratatui's panic hook, plus a drop guard).
pub fn run(opts: TuiOptions) -> anyhow::Result<()> {
    let TuiOptions {
        source,
        sim,
        sim_seed,
        sim_faults,
        mains_hz,
        user,
        day,
        source_spec,
        db,
    } = opts;
    let info = source.info().clone();
    tracing::info!(source = %info.label, rate_hz = info.sample_rate_hz, "TUI starting");
    let today = chrono::NaiveDate::parse_from_str(&day, "%Y-%m-%d")
        .unwrap_or_else(|_| chrono::Local::now().date_naive());
    let mut setup = CalibSetup::new(db, source_spec, today);
    setup.mains_hz = mains_hz;
    let (tx, rx) = event::channel();
    let mut app = App::new(info, sim, user, day)
        .with_sim_seed(sim_seed)
        .with_sim_faults(sim_faults)
        .with_calibration(setup)
        .with_events(tx.clone());

    let stop = Arc::new(AtomicBool::new(false));
    let mut cleanup = Cleanup {
        stop: stop.clone(),
        terminal_set_up: true,
    };
    let mut terminal = ratatui::try_init().context("cannot set up the terminal")?;
    let input =
        event::spawn_input(tx.clone(), stop.clone()).context("cannot start the input thread")?;
    let ticker = event::spawn_ticker(tx.clone(), TICK_PERIOD, stop.clone())
        .context("cannot start the tick thread")?;
    let mut sink = AcquisitionSink::new(tx);
    let acquisition = Acquisition::spawn(
        source,
        Arc::new(SystemClock::new()),
        AcquisitionConfig {
            mains_hz,
            ..AcquisitionConfig::default()
        },
        move |ev| sink.deliver(ev),
    )
    .context("cannot start the acquisition")?;

    let result = event_loop(&mut terminal, &mut app, &rx);

    stop.store(true, Ordering::SeqCst);
    // The acquisition's sink sees the closed channel and the thread ends at its next window.
    drop(rx);
    acquisition.stop();
    // A running session is aborted and joined; its sink sees the closed channel, so it cannot
    // block on a full one.
    drop(app);
    let _ = input.join();
    let _ = ticker.join();
    cleanup.terminal_set_up = false;
    let restored = ratatui::try_restore().context("cannot restore the terminal");
    tracing::info!(ok = result.is_ok(), "TUI closed");
    result.and(restored)
}

/// Stops the helper threads and restores the terminal when `run` leaves early (an error or a
/// panic unwinding through it).
struct Cleanup {
    stop: Arc<AtomicBool>,
    terminal_set_up: bool,
}

impl Drop for Cleanup {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if self.terminal_set_up {
            ratatui::restore();
        }
    }
}

/// Waits for events, applies every event already queued, then draws once. The loop only ever
/// blocks on the channel; all background work happens on other threads.
fn event_loop(
    terminal: &mut ratatui::DefaultTerminal,
    app: &mut App,
    rx: &Receiver<AppEvent>,
) -> anyhow::Result<()> {
    terminal.draw(|f| app.draw(f))?;
    loop {
        let first = rx.recv().context("every event source stopped")?;
        let mut redraw = false;
        for ev in std::iter::once(first).chain(rx.try_iter().take(CHANNEL_CAPACITY)) {
            match &ev {
                AppEvent::InputFailed(e) => anyhow::bail!("cannot read the terminal: {e}"),
                AppEvent::ThreadPanicked(name) => {
                    anyhow::bail!("the {name} thread panicked (a bug; see the log)")
                }
                _ => {}
            }
            redraw |= app.update(ev);
            if app.should_quit() {
                return Ok(());
            }
        }
        if redraw {
            terminal.draw(|f| app.draw(f))?;
        }
    }
}
