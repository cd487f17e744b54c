//! The session runner: the background thread that runs one calibration session end to end —
//! stream → pipeline → cue engine → store — and records the raw stream as .rhd.
//!
//! Order of work per window guarantees "nothing lost": a completed trial — its record and kept
//! windows — is committed (the store fsyncs) before the next input reaches the engine, so the
//! next cue never starts before its predecessor is on disk. The raw recording is flushed to the
//! operating system at the same moment (a killed process loses none of it) and fsynced when the
//! session ends; fsyncing 20 MB of raw data per trial would make the disk, not the session, set
//! the pace, and the trained-on windows are already durable in the store. A killed process loses
//! at most the trial in progress; `resume` continues the newest unfinished session of the same protocol and day,
//! skipping the trials already stored, into a new recording file.
//!
//! The UI (TUI or headless printer) receives [`RunnerUpdate`]s through a non-blocking sink and
//! steers with [`RunnerCommand`]s; it never waits on the runner.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::{self, Receiver};

use chrono::NaiveDate;

use super::cue::{CueEngine, CueEvent, CueInput, EngineConfig};
use super::definition::{Protocol, ProtocolKind};
use super::plan::{build_plan, cued_gestures};
use crate::clock::Clock;
use crate::gesture::Gesture;
use crate::paths::DataPaths;
use crate::signal::acquisition::{
    Acquisition, AcquisitionConfig, AcquisitionEvent, queue_capacity,
};
use crate::signal::intan::RhdWriter;
use crate::signal::layout::two_sleeve_channel_names;
use crate::signal::quality::ContactVerdict;
use crate::signal::sim::SimControl;
use crate::signal::window::WindowSpec;
use crate::signal::{Arm, SignalSource};
use crate::store::{CollectionSession, EffortBand, SessionKind, SessionStatus, Store, Trial, User};
use crate::study::{CueFollower, FollowerConfig, StreamTime};
use crate::worker::Worker;

/// Everything a session needs.
pub struct RunnerSetup {
    pub store: Store,
    pub paths: DataPaths,
    pub user: String,
    pub protocol: Protocol,
    pub date: NaiveDate,
    /// Continue the newest in-progress session of this protocol for this user and day.
    pub resume: bool,
    pub source: Box<dyn SignalSource>,
    /// With simulated sleeves: the simulated participant follows the cues.
    pub sim: Option<(SimControl, FollowerConfig)>,
    pub clock: Arc<dyn Clock>,
    pub acquisition: AcquisitionConfig,
    /// Repeat out-of-band trials once at the end.
    pub auto_redo: bool,
    /// Online accuracy per gesture from the latest Motion Test (targeted re-collection).
    pub online_accuracy: BTreeMap<Gesture, f64>,
    /// Save the raw stream as `.rhd` (on for every clinical session; tests and simulations
    /// that only need the trials can turn it off: ~2 GB per 75-trial session).
    pub record_raw: bool,
}

/// What the clinician can do during a session.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunnerCommand {
    Pause,
    Resume,
    RedoLast,
    SkipGesture,
    Abort,
}

/// What the runner reports.
#[derive(Debug, Clone, PartialEq)]
pub enum RunnerUpdate {
    /// The session exists in the store; `done` trials were already stored (resume).
    Started {
        session: CollectionSession,
        planned: usize,
        done: usize,
    },
    /// An engine event (cues, holds, completions, pauses …), after it was stored.
    Engine {
        event: CueEvent,
        now_s: f64,
    },
    /// The live window: per-arm effort in µV and, when a reference exists, in % MVC.
    Live {
        now_s: f64,
        rms_uv: Vec<f32>,
        effort_uv: [f32; 2],
        effort_pct: [Option<f32>; 2],
    },
    Quality(Vec<ContactVerdict>),
    /// The session ended (finished or aborted); the stored record.
    Ended {
        session: CollectionSession,
        trials: usize,
    },
    Failed(String),
}

/// Why a session cannot start.
#[derive(Debug, thiserror::Error)]
pub enum RunnerError {
    #[error("no user '{0}' in the database; create one with `myoteleop user create`")]
    NoUser(String),
    #[error("{0}")]
    Precondition(String),
    #[error(transparent)]
    Store(#[from] crate::store::StoreError),
    #[error(transparent)]
    Signal(#[from] crate::signal::SignalError),
    #[error(transparent)]
    Plan(#[from] super::plan::PlanError),
}

/// A running session.
pub struct SessionRunner {
    worker: Worker<RunnerCommand>,
}

impl SessionRunner {
    /// Creates (or resumes) the session in the store and starts the thread.
    pub fn start(
        setup: RunnerSetup,
        sink: impl FnMut(RunnerUpdate) -> bool + Send + 'static,
    ) -> Result<SessionRunner, RunnerError> {
        let prepared = prepare(setup)?;
        let worker = Worker::spawn("session", RunnerCommand::Abort, move |rx| {
            run(prepared, rx, sink)
        })
        .map_err(RunnerError::Precondition)?;
        Ok(SessionRunner { worker })
    }

    /// Sends a command; ignored when the session has ended.
    pub fn send(&self, c: RunnerCommand) {
        self.worker.send(c);
    }

    /// Waits for the session thread to end.
    pub fn join(self) {
        self.worker.join();
    }
}

struct Prepared {
    setup: RunnerSetup,
    user: User,
    session: CollectionSession,
    engine: CueEngine,
    done: usize,
    planned: usize,
    /// Session time at which this run's stream starts (later runs continue after earlier ones).
    offset_s: f64,
    recording: PathBuf,
}

fn now_utc() -> String {
    chrono::Utc::now().to_rfc3339_opts(chrono::SecondsFormat::Secs, true)
}

fn prepare(setup: RunnerSetup) -> Result<Prepared, RunnerError> {
    let store = &setup.store;
    let user = store
        .user(&setup.user)?
        .ok_or_else(|| RunnerError::NoUser(setup.user.clone()))?;
    let info = setup.source.info().clone();
    if info.n_channels != 256 {
        return Err(RunnerError::Precondition(format!(
            "source {} has {} channels; a calibration session needs both sleeves (256)",
            info.label, info.n_channels
        )));
    }
    let p = &setup.protocol;
    let gestures = cued_gestures(p, &user.vocabulary, &setup.online_accuracy)?;
    let plan = build_plan(p, &gestures, &user.vocabulary);
    let kind = match p.kind {
        ProtocolKind::Collection => SessionKind::Collection,
        ProtocolKind::Mvc => SessionKind::Mvc,
        ProtocolKind::TargetedRecollection => SessionKind::TargetedRecollection,
        ProtocolKind::Screening => SessionKind::Screening,
    };
    // Checked before a session is created, so a refused start leaves nothing behind.
    if !p.effort_bands.is_empty() {
        for (arm, v) in &user.vocabulary {
            for g in v
                .iter()
                .filter(|g| **g != Gesture::Rest && gestures.contains(g))
            {
                if !user
                    .mvc_reference_uv
                    .get(arm)
                    .is_some_and(|m| m.get(g).is_some_and(|r| *r > 0.0))
                {
                    return Err(RunnerError::Precondition(format!(
                        "user {} has no MVC reference for {g} on the {} arm; run the MVC protocol (sessions/mvc.toml) first",
                        user.id,
                        arm.name()
                    )));
                }
            }
        }
    }
    let today = store.sessions(&user.id, Some(setup.date))?;
    let unfinished = today
        .iter()
        .filter(|s| s.protocol == p.name && s.status == SessionStatus::InProgress)
        .max_by_key(|s| s.seq_in_day)
        .cloned();
    let (session, already) = match (setup.resume, unfinished) {
        (true, Some(s)) => {
            let t = store.trials(s.id)?;
            (s, t)
        }
        (true, None) => {
            return Err(RunnerError::Precondition(format!(
                "no {} session of user {} on {} is in progress; nothing to resume",
                p.name, user.id, setup.date
            )));
        }
        (false, Some(s)) => {
            return Err(RunnerError::Precondition(format!(
                "session {} ({} on {}) is still in progress; pass --resume to continue it",
                s.id, p.name, setup.date
            )));
        }
        (false, None) => {
            let band = p
                .band_for_session(today.iter().filter(|s| s.protocol == p.name).count())
                .map(|(low_pct, high_pct)| EffortBand { low_pct, high_pct });
            let s = store.begin_session(CollectionSession {
                id: 0,
                user: user.id.clone(),
                date: setup.date,
                seq_in_day: 0,
                kind,
                protocol: p.name.clone(),
                protocol_toml: p.source_toml.clone(),
                effort_band: band,
                gestures: gestures.clone(),
                planned_trials: plan.len() as u32,
                status: SessionStatus::InProgress,
                started_utc: now_utc(),
                ended_utc: None,
                recording: None,
                sample_rate_hz: info.sample_rate_hz,
                notes: String::new(),
            })?;
            (s, Vec::new())
        }
    };
    // A resumed session continues the protocol it started with (its stored snapshot), even if
    // the file has been edited since.
    let resumed_protocol;
    let (p, plan) = if already.is_empty() && !setup.resume {
        (p, plan)
    } else {
        resumed_protocol = Protocol::parse(
            Path::new(&format!("protocol snapshot of session {}", session.id)),
            &session.protocol_toml,
        )
        .map_err(|e| RunnerError::Precondition(e.to_string()))?;
        let gestures = cued_gestures(&resumed_protocol, &user.vocabulary, &setup.online_accuracy)?;
        // the trials stored so far were cued from the session's gestures: a plan built from
        // others (the vocabulary changed since) would not be the session's
        if gestures != session.gestures {
            return Err(RunnerError::Precondition(format!(
                "session {} was started with the gestures {}; they are {} now (the vocabulary \
                 changed since), so it cannot be resumed: start a new session",
                session.id,
                crate::gesture::Gesture::list(&session.gestures),
                crate::gesture::Gesture::list(&gestures)
            )));
        }
        let plan = build_plan(&resumed_protocol, &gestures, &user.vocabulary);
        (&resumed_protocol, plan)
    };
    let band = session.effort_band.map(|b| (b.low_pct, b.high_pct));
    let spec = WindowSpec::for_rate(info.sample_rate_hz)?;
    let config = EngineConfig {
        timing: p.timing,
        band,
        mvc_reference_uv: user.mvc_reference_uv.clone(),
        window_s: spec.length as f64 / info.sample_rate_hz,
        auto_redo: setup.auto_redo,
        unreferenced_unjudged: p.kind == ProtocolKind::Screening,
        sample_rate_hz: info.sample_rate_hz,
    };
    let planned = plan.len();
    let done = already.len();
    let offset_s = already
        .iter()
        .map(|t| t.hold_end_ms as f64 / 1000.0 + p.timing.rest_s)
        .fold(0.0, f64::max);
    let engine = CueEngine::new(config, plan, &already);
    let dir = setup
        .paths
        .recordings_dir()
        .join(&user.id)
        .join(setup.date.to_string());
    let name = if offset_s > 0.0 {
        format!(
            "session-{}-from-{}s.rhd",
            session.id,
            offset_s.round() as u64
        )
    } else {
        format!("session-{}.rhd", session.id)
    };
    Ok(Prepared {
        recording: dir.join(name),
        setup,
        user,
        session,
        engine,
        done,
        planned,
        offset_s,
    })
}

fn run(
    mut p: Prepared,
    commands: Receiver<RunnerCommand>,
    mut sink: impl FnMut(RunnerUpdate) -> bool,
) {
    if let Err(e) = run_inner(&mut p, &commands, &mut sink) {
        tracing::error!(error = %e, session = p.session.id, "session failed");
        sink(RunnerUpdate::Failed(e));
    }
}

/// Closes the recording, if there is one.
fn finish(writer: Option<RhdWriter>) -> Result<(), String> {
    match writer {
        Some(w) => w.finish().map_err(|e| e.to_string()),
        None => Ok(()),
    }
}

/// A recording readable by its owner only (0600 on unix): raw EMG is clinical data.
fn private_file(path: &Path) -> std::io::Result<()> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o600))?;
    }
    #[cfg(not(unix))]
    let _ = path;
    Ok(())
}

fn run_inner(
    p: &mut Prepared,
    commands: &Receiver<RunnerCommand>,
    sink: &mut impl FnMut(RunnerUpdate) -> bool,
) -> Result<(), String> {
    let info = p.setup.source.info().clone();
    let fs = info.sample_rate_hz;
    if let Some(parent) = p.recording.parent() {
        crate::paths::create_private_dir(parent)
            .map_err(|e| format!("cannot create {}: {e}", parent.display()))?;
    }
    let mut writer = if p.setup.record_raw {
        let w = RhdWriter::create(&p.recording, fs, &two_sleeve_channel_names())
            .map_err(|e| e.to_string())?;
        private_file(&p.recording)
            .map_err(|e| format!("cannot restrict {}: {e}", p.recording.display()))?;
        let rel = p
            .recording
            .strip_prefix(&p.setup.paths.data_dir)
            .unwrap_or(&p.recording)
            .to_string_lossy()
            .into_owned();
        p.session.recording = Some(match &p.session.recording {
            Some(prev) if p.offset_s > 0.0 => format!("{prev};{rel}"),
            _ => rel,
        });
        Some(w)
    } else {
        None
    };
    let store = p.setup.store.clone();
    store
        .update_session(&p.session)
        .map_err(|e| e.to_string())?;
    sink(RunnerUpdate::Started {
        session: p.session.clone(),
        planned: p.planned,
        done: p.done,
    });

    let (tx, rx) = mpsc::sync_channel::<AcquisitionEvent>(queue_capacity(p.setup.sim.is_some()));
    let mut acq_config = p.setup.acquisition;
    acq_config.forward_frames = p.setup.record_raw;
    let source = std::mem::replace(&mut p.setup.source, Box::new(crate::signal::raw::NoSource));
    let acquisition = Acquisition::spawn(source, p.setup.clock.clone(), acq_config, move |e| {
        tx.send(e).is_ok()
    })
    .map_err(|e| e.to_string())?;
    let band = p.session.effort_band.map(|b| (b.low_pct, b.high_pct));
    let mut follower = p.setup.sim.take().map(|(c, cfg)| {
        let stream = StreamTime {
            sample_rate_hz: fs,
            offset_s: p.offset_s,
        };
        CueFollower::new(c, cfg, band, stream)
    });
    let offset = p.offset_s;
    let mut started = false;
    let mut ended: Option<SessionStatus> = None;
    for ev in rx.iter() {
        match ev {
            AcquisitionEvent::Frames { frames, .. } => {
                if let Some(w) = writer.as_mut() {
                    w.write_frames(&frames).map_err(|e| e.to_string())?
                }
            }
            AcquisitionEvent::Window(f) => {
                let start_s = offset + f.window.start_sample as f64 / fs;
                let now_s = start_s + p.engine.config().window_s;
                let mut events = Vec::new();
                if !started {
                    started = true;
                    events.extend(p.engine.handle(CueInput::Start { now_s: start_s }));
                }
                while let Ok(c) = commands.try_recv() {
                    let input = match c {
                        RunnerCommand::Pause => CueInput::Pause { now_s },
                        RunnerCommand::Resume => CueInput::Resume { now_s },
                        RunnerCommand::RedoLast => CueInput::RedoLast { now_s },
                        RunnerCommand::SkipGesture => CueInput::SkipGesture { now_s },
                        RunnerCommand::Abort => CueInput::Abort { now_s },
                    };
                    events.extend(p.engine.handle(input));
                }
                events.extend(p.engine.handle(CueInput::Window {
                    start_s,
                    rms: &f.window.rms_uv,
                }));
                let d = deliver(events, now_s, p, &store, &mut follower, &mut writer, sink)?;
                if let Some(status) = d.over {
                    ended = Some(status);
                    break;
                }
                if !d.listening {
                    // nobody to show the session to: stop, leaving it resumable
                    break;
                }
                if let Some(fl) = follower.as_mut() {
                    fl.on_feedback(
                        now_s,
                        [
                            p.engine.live_effort_pct(Arm::Left),
                            p.engine.live_effort_pct(Arm::Right),
                        ],
                    );
                }
                let live = RunnerUpdate::Live {
                    now_s,
                    effort_uv: [
                        p.engine.live_effort_uv(Arm::Left),
                        p.engine.live_effort_uv(Arm::Right),
                    ],
                    effort_pct: [
                        p.engine.live_effort_pct(Arm::Left),
                        p.engine.live_effort_pct(Arm::Right),
                    ],
                    rms_uv: f.window.rms_uv,
                };
                if !sink(live) {
                    break;
                }
            }
            AcquisitionEvent::Quality(v) => {
                if !sink(RunnerUpdate::Quality(v)) {
                    break;
                }
            }
            AcquisitionEvent::Started(_) => {}
            AcquisitionEvent::Ended(_) => {
                let events = p.engine.handle(CueInput::Abort { now_s: 0.0 });
                deliver(events, 0.0, p, &store, &mut follower, &mut writer, sink)?;
                ended = Some(SessionStatus::Aborted);
                break;
            }
            AcquisitionEvent::Failed(reason) => {
                acquisition.stop();
                finish(writer)?;
                return Err(format!(
                    "the stream failed: {reason}; the stored trials are kept and `--resume` continues the session"
                ));
            }
        }
    }
    // The acquisition thread may be blocked sending into a full channel: closing it first
    // makes that send fail, so the thread ends and can be joined.
    drop(rx);
    acquisition.stop();
    finish(writer)?;
    if let Some(status) = ended {
        p.session.status = status;
        p.session.ended_utc = Some(now_utc());
        store
            .update_session(&p.session)
            .map_err(|e| e.to_string())?;
    }
    let trials = store.trials(p.session.id).map_err(|e| e.to_string())?.len();
    sink(RunnerUpdate::Ended {
        session: p.session.clone(),
        trials,
    });
    Ok(())
}

/// What delivering a batch of engine events led to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Delivered {
    /// The engine finished (Completed) or was aborted (Aborted).
    over: Option<SessionStatus>,
    /// The UI still listens.
    listening: bool,
}

/// Stores every completed trial (recording flushed first, then the trial committed: both
/// before the next input reaches the engine), lets the simulated participant react, and
/// reports. Storage never depends on the listener: a UI that went away loses no trial.
fn deliver(
    events: Vec<CueEvent>,
    now_s: f64,
    p: &mut Prepared,
    store: &Store,
    follower: &mut Option<CueFollower>,
    writer: &mut Option<RhdWriter>,
    sink: &mut impl FnMut(RunnerUpdate) -> bool,
) -> Result<Delivered, String> {
    let mut d = Delivered {
        over: None,
        listening: true,
    };
    for ev in events {
        if let CueEvent::TrialCompleted {
            trial,
            windows,
            effort_uv,
        } = &ev
        {
            if let Some(w) = writer.as_mut() {
                w.flush().map_err(|e| e.to_string())?;
            }
            store
                .commit_trial(p.session.id, trial, windows)
                .map_err(|e| e.to_string())?;
            if p.session.kind == SessionKind::Mvc {
                update_mvc(store, &mut p.user, trial, effort_uv).map_err(|e| e.to_string())?;
            }
        }
        match ev {
            CueEvent::Finished => d.over = Some(SessionStatus::Completed),
            CueEvent::Aborted => d.over = Some(SessionStatus::Aborted),
            _ => {}
        }
        if let Some(f) = follower.as_mut() {
            f.on_event(&ev, now_s);
        }
        if d.listening {
            d.listening = sink(RunnerUpdate::Engine { event: ev, now_s });
        }
    }
    Ok(d)
}

/// Stores the MVC reference of every arm that performed the trial's gesture.
fn update_mvc(
    store: &Store,
    user: &mut User,
    trial: &Trial,
    effort_uv: &BTreeMap<Arm, f32>,
) -> Result<(), crate::store::StoreError> {
    for (arm, e) in effort_uv {
        user.mvc_reference_uv
            .entry(*arm)
            .or_default()
            .insert(trial.gesture, *e);
    }
    store.update_user(user)
}
