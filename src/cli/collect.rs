//! `myoteleop collect`: a calibration session (MVC, collection, targeted re-collection) run
//! without the terminal UI, printing progress and a summary.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::mpsc;

use anyhow::{Context, bail};
use clap::Args;

use crate::clock::{Clock, ScaledClock, SystemClock};
use crate::paths::DataPaths;
use crate::protocol::runner::{RunnerSetup, RunnerUpdate, SessionRunner};
use crate::protocol::{CueEvent, Protocol};
use crate::signal::acquisition::AcquisitionConfig;
use crate::signal::open::open_file;
use crate::signal::{Arm, SignalSource};
use crate::store::{SessionStatus, Store};
use crate::study::FollowerConfig;

/// Options of `collect`.
#[derive(Debug, Clone, Args)]
pub struct CollectArgs {
    /// The user whose session this is.
    #[arg(long)]
    pub user: String,
    /// Protocol file, e.g. sessions/daily-calibration.toml or sessions/mvc.toml.
    #[arg(long, value_name = "FILE")]
    pub protocol: PathBuf,
    /// Signal source: `sim` (simulated sleeves; a simulated participant follows the cues) or a
    /// recording replayed in real time.
    #[arg(long, default_value = "sim", value_name = "sim|FILE")]
    pub source: String,
    /// Run without the terminal interface, printing progress.
    #[arg(long)]
    pub headless: bool,
    /// With the simulated sleeves: run this many times faster than real time.
    #[arg(long)]
    pub speed: Option<f64>,
    /// Continue today's unfinished session of this protocol (after a crash or abort of the process).
    #[arg(long)]
    pub resume: bool,
    /// Day of the session (default today), YYYY-MM-DD.
    #[arg(long, value_parser = super::parse_date, value_name = "YYYY-MM-DD")]
    pub date: Option<chrono::NaiveDate>,
    /// Seed of the simulated participant and sleeves.
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
    /// Do not repeat out-of-band trials at the end.
    #[arg(long)]
    pub no_redo: bool,
    /// Do not save the raw stream (.rhd, ~2 GB per full session): for simulated practice runs
    /// and tests that need only the trials. Clinical sessions keep it.
    #[arg(long)]
    pub no_recording: bool,
    /// Mains frequency to notch.
    #[arg(long, default_value = "60", value_parser = super::parse_mains, value_name = "60|50")]
    pub mains: f64,
    /// How to read a recording source (raw f32 needs its channels and rate).
    #[command(flatten)]
    pub file: super::FileShape,
}

pub fn run(a: &CollectArgs, paths: &DataPaths) -> anyhow::Result<()> {
    if !a.headless {
        bail!("the collection screen is not in the TUI yet; run the session with --headless");
    }
    if let Some(s) = a.speed
        && !(s.is_finite() && s > 0.0 && s <= 1000.0)
    {
        bail!("invalid --speed {s}: must be more than 0 and at most 1000");
    }
    let protocol = Protocol::load(&a.protocol)?;
    let store = Store::open(&paths.db)?;
    let date = a.date.unwrap_or_else(|| chrono::Local::now().date_naive());
    let (source, sim): (Box<dyn SignalSource>, _) = if a.source == "sim" {
        let (s, control) = crate::signal::sim::day_sleeves(a.seed, date, a.mains)?;
        let follower = FollowerConfig {
            seed: a.seed,
            ..FollowerConfig::default()
        };
        (s, Some((control, follower)))
    } else {
        if a.speed.is_some() {
            bail!(
                "--speed applies to the simulated sleeves only; a recording replays in real time"
            );
        }
        let path = PathBuf::from(&a.source);
        if !path.exists() {
            bail!(
                "--source {}: no such file (`sim` runs the simulated sleeves)",
                a.source
            );
        }
        (open_file(&a.file.spec(path))?, None)
    };
    let clock: Arc<dyn Clock> = match a.speed {
        Some(s) => Arc::new(ScaledClock::new(s)),
        None => Arc::new(SystemClock::new()),
    };
    let acquisition = AcquisitionConfig {
        mains_hz: Some(a.mains),
        // a simulation sped up beyond what the machine can do just runs slower; never drop
        drop_backlog: sim.is_none(),
        ..AcquisitionConfig::default()
    };
    // targeted re-collection picks the gestures of the latest Motion Test
    let online_accuracy = store
        .latest_motion_test(&a.user)
        .ok()
        .flatten()
        .map(|t| t.online_accuracy())
        .unwrap_or_default();
    let (tx, rx) = mpsc::channel();
    let started = std::time::Instant::now();
    let runner = SessionRunner::start(
        RunnerSetup {
            store: store.clone(),
            paths: paths.clone(),
            user: a.user.clone(),
            protocol: protocol.clone(),
            date,
            resume: a.resume,
            source,
            sim,
            clock,
            acquisition,
            auto_redo: !a.no_redo,
            online_accuracy,
            record_raw: !a.no_recording,
        },
        // the printer wants events, not the 25 live windows a second
        move |u| match u {
            RunnerUpdate::Live { .. } | RunnerUpdate::Quality(_) => true,
            other => tx.send(other).is_ok(),
        },
    )?;
    let mut planned = 0;
    let mut mvc = false;
    let mut outcome = Ok(());
    for u in rx.iter() {
        match u {
            RunnerUpdate::Started {
                session,
                planned: n,
                done,
            } => {
                planned = n;
                mvc = session.effort_band.is_none();
                let band = session
                    .effort_band
                    .map_or("maximal effort".to_string(), |b| {
                        format!("effort band {}-{} % MVC", b.low_pct, b.high_pct)
                    });
                println!(
                    "session {} ({}) for {} on {}: {n} trials, {band}, recording {}{}",
                    session.id,
                    session.protocol,
                    session.user,
                    session.date,
                    session.recording.as_deref().unwrap_or("-"),
                    if done > 0 {
                        format!("; resumed with {done} trials already stored")
                    } else {
                        String::new()
                    }
                );
            }
            RunnerUpdate::Engine { event, .. } => match event {
                CueEvent::TrialCompleted {
                    trial, effort_uv, ..
                } => {
                    let arms: Vec<String> = Arm::BOTH
                        .iter()
                        .filter_map(|arm| {
                            if mvc {
                                effort_uv
                                    .get(arm)
                                    .map(|e| format!("{} {e:.1} uV", arm.name()))
                            } else {
                                trial
                                    .effort_pct_mvc
                                    .get(arm)
                                    .map(|e| format!("{} {e:.1} %", arm.name()))
                            }
                        })
                        .collect();
                    println!(
                        "[{:>3}/{planned}] set {} rep {} {:<16} {:<28} {}{}",
                        trial.index + 1,
                        trial.set + 1,
                        trial.rep + 1,
                        trial.gesture.name(),
                        arms.join("  "),
                        if !mvc
                            && trial.gesture != crate::gesture::Gesture::Rest
                            && trial.effort_pct_mvc.is_empty()
                        {
                            // screening: a catalog gesture without an MVC reference yet
                            "recorded, effort not judged (no MVC reference)"
                        } else if trial.in_band {
                            "in band"
                        } else {
                            "OUT OF BAND, marked for redo"
                        },
                        trial
                            .redo_of
                            .map(|i| format!(" (redo of trial {})", i + 1))
                            .unwrap_or_default()
                    );
                }
                CueEvent::TrialDiscarded { index, reason } => {
                    println!("trial {} discarded: {reason}", index + 1)
                }
                _ => {}
            },
            RunnerUpdate::Ended { session, trials } => {
                let stored = store.trials(session.id)?;
                let out = stored.iter().filter(|t| !t.in_band).count();
                let redone = stored.iter().filter(|t| t.redo_of.is_some()).count();
                println!(
                    "session {} {}: {trials} trials stored ({out} out of band, {redone} redone) in {:.1} s",
                    session.id,
                    match session.status {
                        SessionStatus::Completed => "completed",
                        SessionStatus::Aborted => "aborted",
                        SessionStatus::InProgress => "stopped",
                    },
                    started.elapsed().as_secs_f64()
                );
                if mvc && let Some(u) = store.user(&session.user)? {
                    for (arm, refs) in &u.mvc_reference_uv {
                        let list: Vec<String> =
                            refs.iter().map(|(g, r)| format!("{g} {r:.1} uV")).collect();
                        println!("MVC reference {}: {}", arm.name(), list.join(", "));
                    }
                }
            }
            RunnerUpdate::Failed(reason) => outcome = Err(anyhow::anyhow!(reason)),
            RunnerUpdate::Live { .. } | RunnerUpdate::Quality(_) => {}
        }
    }
    runner.join();
    outcome.context("the session stopped")
}
