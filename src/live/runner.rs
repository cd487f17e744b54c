//! The live session runner: starts the acquisition, decoder and control threads (module docs of
//! [`crate::live`]), runs one task trial and stores it.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, SyncSender};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use chrono::NaiveDate;

use crate::autonomy::assist::{AutoModeView, NavMap};
use crate::autonomy::collision::MonitorConfig;
use crate::autonomy::modeswitch::online::MIN_OWN_SAMPLES;
use crate::autonomy::modeswitch::{
    DemoSource, Demonstration, OnlineSwitcher, demo_sample, ee_pose,
};
use crate::autonomy::{Condition, GuardHold, SharedAutonomy};
use crate::clock::Clock;
use crate::control::{
    ArmDecision, ContactGate, ContactReference, ControlOutput, Controller, Decoder, MotionSpeeds,
    Operator, RestHold, StopReason, SwitchSource,
};
use crate::learn::classifier_choice::BuiltClassifiers;
use crate::robot::tasks::Task;
use crate::robot::{CameraId, JointCommand, Robot, SimRobot, drawing};
use crate::signal::acquisition::{
    Acquisition, AcquisitionConfig, AcquisitionEvent, queue_capacity,
};
use crate::signal::sim::SimControl;
use crate::signal::window::WindowSpec;
use crate::signal::{Arm, SignalSource};
use crate::store::{ModeChangeLog, Pilot, StopLog, Store, TaskTrialRecord, User};
use crate::study::task_pilot::{AssistRequest, PilotView};
use crate::study::{PilotConfig, ScriptedPilot, TaskPilot};
use crate::worker::Worker;

use super::snapshot::{ArmView, LiveSnapshot, TaskView};
use super::stall::{self, StallWatch};

/// How session time runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimeBase {
    /// By the injected clock (the TUI): the watchdog sees a stalled stream.
    Paced,
    /// By the stream's samples, as fast as the machine allows (headless; deterministic).
    Lockstep,
}

/// Everything a live session needs.
pub struct LiveSetup {
    pub store: Store,
    pub user: String,
    pub date: NaiveDate,
    pub source: Box<dyn SignalSource>,
    /// With simulated sleeves: the scripted pilot attempts gestures to do the task.
    pub pilot: Option<(SimControl, PilotConfig)>,
    pub clock: Arc<dyn Clock>,
    pub time: TimeBase,
    pub acquisition: AcquisitionConfig,
    pub classifiers: BuiltClassifiers,
    pub task: Task,
    pub time_limit_s: f64,
    pub speeds: MotionSpeeds,
    /// The shared autonomy of this trial (the collision monitor is always on).
    pub autonomy: Condition,
    /// Where the home's map and room goals are kept (`<data dir>/maps/paper-home`, built
    /// and saved on first use); `None`: built in memory from the simulation.
    pub maps_dir: Option<std::path::PathBuf>,
    /// Snapshots per second of session time for a screen (0: none).
    pub snapshot_hz: f64,
    /// Render the head and wrist cameras into snapshots, at this size (cells).
    pub cameras: Option<(usize, usize)>,
}

/// What the clinician can do during a session.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LiveCommand {
    Operator(Operator),
    /// The user names a target object for alignment (text entry standing in for speech).
    Align(String),
    /// Stop aligning.
    CancelAlign,
    /// The user names a room to navigate to.
    Room(String),
    /// Stop navigating.
    CancelRoom,
    /// End the trial now (not completed) and store it.
    EndTrial,
}

/// What the runner reports.
#[derive(Debug, Clone)]
pub enum LiveUpdate {
    Started {
        task: String,
        classifier: BTreeMap<Arm, String>,
        /// What the trial's contact gate compares the contacts with.
        contact_reference: ContactReference,
    },
    Snapshot(Box<LiveSnapshot>),
    Control(ControlOutput),
    /// The trial ended and is stored, with its seq in the day's task-trial log (what a
    /// questionnaire answered after it refers to).
    Ended(Box<TaskTrialRecord>, u32),
    Failed(String),
}

/// Why a session cannot start.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    #[error("no user '{0}' in the database; create one with `myoteleop user create`")]
    NoUser(String),
    #[error("{0}")]
    Precondition(String),
    #[error(transparent)]
    Store(#[from] crate::store::StoreError),
    #[error(transparent)]
    Signal(#[from] crate::signal::SignalError),
    #[error(transparent)]
    Decoder(#[from] crate::control::DecoderError),
    #[error(transparent)]
    Controller(#[from] crate::control::ControllerError),
    #[error(transparent)]
    Robot(#[from] crate::robot::RobotError),
}

/// A running session.
pub struct LiveRunner {
    worker: Worker<LiveCommand>,
}

impl LiveRunner {
    /// Checks the setup and starts the threads.
    pub fn start(
        setup: LiveSetup,
        sink: impl FnMut(LiveUpdate) -> bool + Send + 'static,
    ) -> Result<LiveRunner, LiveError> {
        let prepared = prepare(setup)?;
        let worker = Worker::spawn("control", LiveCommand::EndTrial, move |rx| {
            run(prepared, rx, sink)
        })
        .map_err(LiveError::Precondition)?;
        Ok(LiveRunner { worker })
    }

    /// Sends a command; ignored once the session has ended.
    pub fn send(&self, c: LiveCommand) {
        self.worker.send(c);
    }

    /// Waits for the session to end.
    pub fn join(self) {
        self.worker.join();
    }
}

struct Prepared {
    setup: LiveSetup,
    /// Automatic mode switching (condition `auto-mode`).
    switcher: Option<OnlineSwitcher>,
    /// Room navigation's map (conditions with `room`).
    nav_map: Option<NavMap>,
    user: User,
    /// Moved into the decoder thread when the session starts.
    decoder: Option<Decoder>,
    controller: Controller,
    robot: SimRobot,
    description: BTreeMap<Arm, String>,
}

fn prepare(mut setup: LiveSetup) -> Result<Prepared, LiveError> {
    let user = setup
        .store
        .user(&setup.user)?
        .ok_or_else(|| LiveError::NoUser(setup.user.clone()))?;
    let info = setup.source.info().clone();
    if info.n_channels != 256 {
        return Err(LiveError::Precondition(format!(
            "source {} has {} channels; live control needs both sleeves (256)",
            info.label, info.n_channels
        )));
    }
    if !(setup.time_limit_s.is_finite() && setup.time_limit_s > 0.0) {
        return Err(LiveError::Precondition(format!(
            "time limit {} s must be a positive number",
            setup.time_limit_s
        )));
    }
    WindowSpec::for_rate(info.sample_rate_hz)?;
    let description = std::mem::take(&mut setup.classifiers.description);
    let decoder = Decoder::new(
        user.vocabulary.keys().copied(),
        &mut setup.classifiers.per_arm,
        &user.stability,
    )?;
    let controller = Controller::new(user.mapping.clone(), &user.stability, &user.vocabulary, 0.0)?;
    let robot = setup.task.start()?;
    let nav_map = if setup.autonomy.navigates() {
        let (grid, rooms) = match &setup.maps_dir {
            Some(dir) => {
                let m = crate::autonomy::navigate::load_or_build(dir)
                    .map_err(|e| LiveError::Precondition(format!("room navigation: {e}")))?;
                (m.grid, m.rooms)
            }
            None => (
                crate::autonomy::navigate::OccupancyGrid::paper_home(),
                crate::autonomy::navigate::RoomGoals::paper_home(),
            ),
        };
        Some(NavMap {
            planner: Arc::new(crate::autonomy::navigate::planner_for(&grid)),
            rooms,
        })
    } else {
        None
    };
    let switcher = if setup.autonomy.switches_modes() {
        let own: Vec<Demonstration> = setup
            .store
            .demonstrations(&user.id, None)?
            .into_iter()
            .filter(|d| d.source == DemoSource::Live)
            .collect();
        // the generic model of the simulated demonstrators ping-pongs on this robot's tasks (a
        // new user's drink-from-cup: 99 switches, 47 automatic, not completed): only the
        // user's own teleoperation trains the switcher in a live trial
        let samples: usize = own.iter().map(|d| d.samples.len()).sum();
        if samples < MIN_OWN_SAMPLES {
            return Err(LiveError::Precondition(format!(
                "automatic mode switching needs {}'s own teleoperation demonstrations: {samples} of \
                 {MIN_OWN_SAMPLES} samples so far; run trials with --autonomy teleop (or align, \
                 room) first",
                user.id
            )));
        }
        let s = OnlineSwitcher::train(&own, setup.task.setup.seed)
            .map_err(|e| LiveError::Precondition(format!("automatic mode switching: {e}")))?;
        tracing::info!(model = %s.source(), "automatic mode switching");
        Some(s)
    } else {
        None
    };
    Ok(Prepared {
        switcher,
        nav_map,
        setup,
        user,
        decoder: Some(decoder),
        controller,
        robot,
        description,
    })
}

/// In a lockstep run, how long after the pilot decides an attempt it reaches the simulated
/// sleeves, at an exact stream sample. The simulator runs at most 8 strides (320 ms) ahead of the
/// stride the pilot sees — the prefetched and the generated chunk, the acquisition's event in
/// hand and its queue of 2, the decoder's stride in hand and its queue of 2 — so an attempt
/// scheduled 400 ms ahead always lands on the same sample: the run is deterministic. It adds
/// 0.4 s of motor delay to the pilot's reaction time in headless runs.
pub const LOCKSTEP_MOTOR_LEAD_S: f64 = 0.4;

/// A named object or room, or cancelling one (the clinician's keys or the pilot's words), to
/// the shared autonomy; other commands are not its business.
fn to_assist(assist: &mut SharedAutonomy, robot: &SimRobot, c: LiveCommand) {
    match c {
        LiveCommand::Align(q) => {
            assist.request_align(&q, robot);
        }
        LiveCommand::CancelAlign => assist.cancel_align(),
        LiveCommand::Room(r) => {
            assist.request_room(&r, robot);
        }
        LiveCommand::CancelRoom => assist.cancel_room(),
        LiveCommand::Operator(_) | LiveCommand::EndTrial => {}
    }
}

impl From<AssistRequest> for LiveCommand {
    fn from(r: AssistRequest) -> Self {
        match r {
            AssistRequest::Align(q) => LiveCommand::Align(q),
            AssistRequest::CancelAlign => LiveCommand::CancelAlign,
            AssistRequest::Room(r) => LiveCommand::Room(r),
        }
    }
}

/// How fast the base may push into contact in a pushing task (the door), m/s.
pub const PUSH_CREEP_MPS: f64 = 0.04;

/// One stride from the decoder thread.
struct Stride {
    /// Stream time at the window's end, ms.
    t_ms: f64,
    decisions: Vec<ArmDecision>,
    decode_us: f64,
    /// Per arm, electrodes bad since the donning check (arms over the limit are forced to Rest).
    new_bad: [usize; 2],
}

enum DecoderMsg {
    Stride(Stride),
    Ended(String),
}

/// The decoder thread: windows in, one decision per arm per stride out.
fn spawn_decoder(
    mut decoder: Decoder,
    mut contacts: ContactGate,
    windows: Receiver<AcquisitionEvent>,
    out: SyncSender<DecoderMsg>,
    fs: f64,
    window_ms: f64,
) -> std::io::Result<JoinHandle<()>> {
    std::thread::Builder::new()
        .name("decoder".into())
        .spawn(move || {
            for ev in windows.iter() {
                let msg = match ev {
                    AcquisitionEvent::Window(f) => {
                        let t0 = Instant::now();
                        let mut decisions = decoder.decide(&f.window.rms_uv);
                        // on doubt, rest
                        decisions.iter_mut().for_each(|d| contacts.apply(d));
                        DecoderMsg::Stride(Stride {
                            t_ms: f.window.start_sample as f64 * 1000.0 / fs + window_ms,
                            decisions,
                            decode_us: t0.elapsed().as_secs_f64() * 1e6,
                            new_bad: contacts.new_bad_per_arm(),
                        })
                    }
                    AcquisitionEvent::Quality(v) => {
                        contacts.update(&v);
                        continue;
                    }
                    AcquisitionEvent::Ended(_) => DecoderMsg::Ended("the stream ended".into()),
                    AcquisitionEvent::Failed(r) => {
                        DecoderMsg::Ended(format!("the stream failed: {r}"))
                    }
                    _ => continue,
                };
                let end = matches!(msg, DecoderMsg::Ended(_));
                if out.send(msg).is_err() || end {
                    return;
                }
            }
        })
}

fn now_utc() -> String {
    chrono::Utc::now().to_rfc3339_opts(chrono::SecondsFormat::Secs, true)
}

/// Adds one control output to the trial's log.
fn log(record: &mut TaskTrialRecord, o: &ControlOutput) {
    match o {
        ControlOutput::Command(c) => record.commands.push(c.clone()),
        ControlOutput::Stop { at_ms, reason } => record.stops.push(StopLog {
            at_ms: *at_ms,
            reason: *reason,
        }),
        ControlOutput::ModeChanged {
            at_ms,
            from,
            to,
            by,
        } => record.mode_changes.push(ModeChangeLog {
            at_ms: *at_ms,
            from: *from,
            to: *to,
            by: *by,
        }),
    }
}

fn run(p: Prepared, commands: Receiver<LiveCommand>, mut sink: impl FnMut(LiveUpdate) -> bool) {
    let user = p.user.id.clone();
    if let Err(e) = run_inner(p, &commands, &mut sink) {
        tracing::error!(error = %e, user = %user, "live session failed");
        sink(LiveUpdate::Failed(e));
    }
}

fn run_inner(
    mut p: Prepared,
    commands: &Receiver<LiveCommand>,
    sink: &mut impl FnMut(LiveUpdate) -> bool,
) -> Result<(), String> {
    let info = p.setup.source.info().clone();
    let fs = info.sample_rate_hz;
    let spec = WindowSpec::for_rate(fs).map_err(|e| e.to_string())?;
    let window_ms = spec.length as f64 * 1000.0 / fs;
    let task_id = p.setup.task.id;
    // the day's donning check is the contacts' baseline (none: every electrode must be ok)
    let baseline = p
        .setup
        .store
        .contact_baseline(&p.user.id, p.setup.date)
        .map_err(|e| e.to_string())?;
    let contacts = ContactGate::new(baseline.as_deref());
    let contact_reference = contacts.reference();
    sink(LiveUpdate::Started {
        task: task_id.name().to_string(),
        classifier: p.description.clone(),
        contact_reference,
    });

    let closed_loop = p.setup.pilot.is_some();
    let (acq_tx, acq_rx) = mpsc::sync_channel::<AcquisitionEvent>(queue_capacity(closed_loop));
    let (dec_tx, dec_rx) = mpsc::sync_channel::<DecoderMsg>(queue_capacity(closed_loop));
    let source = std::mem::replace(&mut p.setup.source, Box::new(crate::signal::raw::NoSource));
    let acquisition = Acquisition::spawn(
        source,
        p.setup.clock.clone(),
        p.setup.acquisition,
        move |e| acq_tx.send(e).is_ok(),
    )
    .map_err(|e| e.to_string())?;
    let decoder = p.decoder.take().ok_or("the decoder was already started")?;
    let decoder_thread = spawn_decoder(decoder, contacts, acq_rx, dec_tx, fs, window_ms)
        .map_err(|e| e.to_string())?;

    let speeds = p.setup.speeds;
    let lockstep = p.setup.time == TimeBase::Lockstep;
    let mut pilot = p.setup.pilot.take().map(|(control, cfg)| {
        // the user has learned how fast each motion moves this robot
        let cfg = PilotConfig { speeds, ..cfg };
        let mut pilot = ScriptedPilot::new(control, cfg);
        if lockstep {
            pilot = pilot.with_motor_lead(fs, LOCKSTEP_MOTOR_LEAD_S);
        }
        let mut tp = TaskPilot::new(pilot, &p.setup.task, &p.robot);
        if p.setup.autonomy.aligns() {
            tp = tp.with_alignment();
        }
        // the map is there only when the trial navigates
        if let Some(m) = &p.nav_map {
            tp = tp.with_room_navigation(&m.rooms);
        }
        tp
    });
    let mut trial = TaskTrialRecord {
        user: p.user.id.clone(),
        date: p.setup.date,
        at_utc: now_utc(),
        task: task_id.name().to_string(),
        pilot: if pilot.is_some() {
            Pilot::Scripted
        } else {
            Pilot::Participant
        },
        completed: false,
        time_s: 0.0,
        time_limit_s: p.setup.time_limit_s,
        mode_switches: 0,
        switching_time_s: 0.0,
        collisions: 0,
        ended_by: None,
        commands: Vec::new(),
        mode_changes: Vec::new(),
        stops: Vec::new(),
        classifier: p.description.clone(),
        stability: p.user.stability,
        autonomy: p.setup.autonomy,
        assist: Default::default(),
        contact_rest_s: None,
    };
    let monitor = MonitorConfig {
        push_creep_mps: task_id.pushes_with_base().then_some(PUSH_CREEP_MPS),
        ..MonitorConfig::default()
    };
    let mut assist = SharedAutonomy::new(
        p.setup.autonomy,
        monitor,
        p.setup.speeds,
        p.setup.task.setup.seed,
    );
    if let Some(m) = p.nav_map.take() {
        assist = assist.with_navigation(m);
    }
    // the user's latest command, valid until its slot ends
    let mut user_cmd: Option<JointCommand> = None;
    let mut seen_collisions = 0;
    let mut stall = StallWatch::default();
    let mut demo = Vec::new();
    let mut next_demo_ms = 0.0;
    let origin = p.setup.clock.now();
    let clock_ms = |c: &Arc<dyn Clock>| (c.now().saturating_sub(origin)).as_secs_f64() * 1000.0;
    let snapshot_period_ms = (p.setup.snapshot_hz > 0.0).then(|| 1000.0 / p.setup.snapshot_hz);
    let mut next_snapshot_ms = 0.0;
    let mut last: Option<Stride> = None;
    // per arm, stream time its decisions were held at Rest for bad contacts
    let stride_ms = spec.stride as f64 * 1000.0 / fs;
    let mut contact_rest = RestHold::default();
    let mut last_decision_ms = 0.0;
    let mut now_ms = 0.0;
    // the least delay seen from a window's end to its decision here, and whether decisions
    // arrive too late to act on (Paced only)
    let mut usual_lag_ms = f64::INFINITY;
    let mut behind = false;
    let mut listening = true;
    let mut next_log_ms = 0.0;
    let ended_by: Option<String> = loop {
        let msg = match p.setup.time {
            TimeBase::Lockstep => dec_rx.recv().ok(),
            TimeBase::Paced => match dec_rx.recv_timeout(Duration::from_millis(5)) {
                Ok(m) => Some(m),
                Err(RecvTimeoutError::Timeout) => None,
                Err(RecvTimeoutError::Disconnected) => {
                    Some(DecoderMsg::Ended("the decoder stopped".into()))
                }
            },
        };
        let stride = match msg {
            Some(DecoderMsg::Stride(s)) => Some(s),
            Some(DecoderMsg::Ended(why)) => break Some(why),
            None if p.setup.time == TimeBase::Lockstep => {
                break Some("the decoder stopped".into());
            }
            None => None,
        };
        now_ms = match (p.setup.time, &stride) {
            (TimeBase::Lockstep, Some(s)) => s.t_ms,
            _ => clock_ms(&p.setup.clock),
        };
        // Paced: a stride that waited in the queues (a decoder or this loop falling behind)
        // says what the user did, not what they do now. One later than the decision timeout
        // beyond the pipeline's usual delay is no decision: the watchdog stops the robot
        // until fresh ones come, instead of replaying old commands.
        let stride = stride.filter(|s| {
            if p.setup.time != TimeBase::Paced {
                return true;
            }
            let lag_ms = now_ms - s.t_ms;
            usual_lag_ms = usual_lag_ms.min(lag_ms);
            let late = lag_ms - usual_lag_ms > p.controller.decision_timeout_ms();
            if late && !behind {
                tracing::warn!(
                    lag_ms,
                    usual_lag_ms,
                    "decisions arrive late; not acting on them"
                );
            }
            behind = late;
            !late
        });
        let mut outs = Vec::new();
        let mut end_now = false;
        while let Ok(c) = commands.try_recv() {
            match c {
                LiveCommand::Operator(op) => outs.extend(p.controller.on_operator(now_ms, op)),
                LiveCommand::EndTrial => end_now = true,
                c => to_assist(&mut assist, &p.robot, c),
            }
        }
        if end_now {
            break Some("ended by the clinician".into());
        }
        outs.extend(p.controller.on_tick(now_ms));
        if let Some(s) = &stride {
            outs.extend(p.controller.on_decision(now_ms, &s.decisions));
            last_decision_ms = now_ms;
            contact_rest.stride(s.new_bad, stride_ms);
            assist.set_contacts_doubtful(s.new_bad.into_iter().any(ContactGate::over_limit));
        }
        // the goal the user works towards: the plan's next reach (the pilot knows it)
        let goal = pilot.as_ref().and_then(|tp| tp.goal_pose(&p.robot));
        let ee = ee_pose(p.robot.link_poses());
        if let Some(sw) = p.switcher.as_mut() {
            let view = match &goal {
                Some(g) => {
                    let st = sw.update(now_ms, &ee, g, p.controller.mode());
                    if let Some(m) = st.switch_to {
                        outs.extend(p.controller.switch_to(now_ms, m, SwitchSource::Auto));
                    }
                    AutoModeView {
                        predicted: Some(st.predicted),
                        pending: st.pending,
                    }
                }
                None => AutoModeView {
                    predicted: None,
                    pending: None,
                },
            };
            assist.set_auto_mode(view);
        }
        // teleoperation demonstrations for the user's own mode-switching model (10 Hz)
        if let Some(g) = &goal
            && p.switcher.is_none()
            && now_ms >= next_demo_ms
        {
            next_demo_ms = now_ms + 100.0;
            demo.push(demo_sample(now_ms / 1000.0, &ee, g, p.controller.mode()));
        }
        for o in &outs {
            match o {
                ControlOutput::Command(slot) => {
                    user_cmd = Some(p.setup.speeds.joint_command(slot));
                }
                ControlOutput::Stop { reason, .. } => {
                    user_cmd = None;
                    p.robot.stop();
                    if matches!(
                        reason,
                        StopReason::Clinician
                            | StopReason::Watchdog
                            | StopReason::GestureControlOff
                    ) {
                        assist.cancel_all();
                    }
                }
                ControlOutput::ModeChanged { .. } => {}
            }
            log(&mut trial, o);
            listening = listening && sink(LiveUpdate::Control(o.clone()));
        }
        let now_s = now_ms / 1000.0;
        let live = p.controller.safety() == crate::control::SafetyState::Live;
        let current = user_cmd.filter(|c| c.until_s > now_s);
        if let Some(cmd) = assist.step(now_s, current.as_ref(), &p.robot, live)
            && let Err(e) = p.robot.command(&cmd)
        {
            // on doubt, stop
            tracing::error!(error = %e, "robot refused a command; stopping");
            user_cmd = None;
            p.robot.stop();
        }
        if let Err(e) = p.robot.advance_to(now_s) {
            // stopped and stored below, like any other end
            break Some(format!("the robot failed: {e}"));
        }
        let st = p.robot.state();
        if st.collisions > seen_collisions {
            seen_collisions = st.collisions;
            tracing::warn!(
                t_s = now_s,
                collisions = st.collisions,
                base_blocked = st.base_blocked,
                arm_blocked = st.arm_blocked,
                base = ?(st.base.x_m, st.base.y_m, st.base.heading_rad),
                lift_m = st.joints.lift_m,
                arm_m = st.joints.arm_m,
                velocity = ?st.velocity,
                monitor = ?assist.monitor_verdict(),
                "collision"
            );
        }
        let was_stalled = stall.stalled();
        let no_progress_s = stall.observe(now_ms, current.as_ref(), &st);
        if stall.stalled() && !was_stalled {
            tracing::warn!(
                t_s = now_s,
                no_progress_s,
                robot = ?current.as_ref().map(|c| stall::robot_holds(c, &st)),
                commanded = ?current.map(|c| c.velocity),
                lift_m = st.joints.lift_m,
                arm_m = st.joints.arm_m,
                base = ?(st.base.x_m, st.base.y_m, st.base.heading_rad),
                monitor = ?assist.monitor_verdict().map(|v| v.zone),
                arm_guard = %GuardHold::describe_all(assist.arm_guard()),
                "no progress: motion commanded and the robot does not move"
            );
        }
        let complete = p.setup.task.is_complete(&p.robot);
        if let Some(tp) = pilot.as_mut() {
            let monitor = assist.monitor_verdict();
            tp.update(
                now_s,
                &p.robot,
                &PilotView {
                    live,
                    mode: p.controller.mode(),
                    mapping: p.controller.mapping(),
                    align: assist.align_state(),
                    nav: assist.nav_state(),
                    auto_switch_pending: assist.auto_mode().is_some_and(|a| a.pending.is_some()),
                    monitor_stop: monitor.is_some_and(|v| {
                        v.zone == crate::autonomy::collision::Zone::Stop && v.v_mps == 0.0
                    }),
                },
            );
            if let Some(r) = tp.take_request() {
                to_assist(&mut assist, &p.robot, r.into());
            }
        }
        if let (Some(s), Some(tp)) = (&stride, pilot.as_ref())
            && now_ms >= next_log_ms
        {
            next_log_ms = now_ms + 1000.0;
            tracing::debug!(
                t_s = now_s,
                mode = %p.controller.mode(),
                safety = p.controller.safety().name(),
                attempting = ?tp.pilot().attempting(),
                decided = ?s.decisions.iter().map(|d| d.gesture.name()).collect::<Vec<_>>(),
                subgoal = ?tp.current().map(|g| g.kind()),
                error = ?tp.current().map(|g| g.error(&p.robot).map(|e| e.map(|v| (v * 1000.0).round() / 1000.0))),
                progress = ?tp.progress(),
                base = ?(st.base.x_m, st.base.y_m, st.base.heading_rad),
                lift_m = st.joints.lift_m,
                arm_m = st.joints.arm_m,
                collisions = st.collisions,
                monitor = ?assist.monitor_verdict().map(|v| v.zone),
                "live"
            );
        }
        if stride.is_some() {
            last = stride;
        }
        if let Some(period) = snapshot_period_ms
            && now_ms >= next_snapshot_ms
        {
            next_snapshot_ms = now_ms + period;
            let snap = snapshot(
                &p,
                &SnapshotOf {
                    trial: &trial,
                    last: &last,
                    now_ms,
                    last_decision_ms,
                    complete,
                    pilot: pilot.as_ref(),
                    assist: &assist,
                    no_progress_s,
                    command: current.as_ref(),
                    contact_reference,
                },
            );
            listening = listening && sink(LiveUpdate::Snapshot(Box::new(snap)));
        }
        if complete {
            trial.completed = true;
            break None;
        }
        if let Some(why) = pilot.as_ref().and_then(|tp| tp.gave_up()) {
            break Some(format!("the participant gave up: {why}"));
        }
        if now_ms >= p.setup.time_limit_s * 1000.0 {
            break Some(format!("time limit of {} s", p.setup.time_limit_s));
        }
        if !listening {
            break Some("nobody is watching the session".into());
        }
    };
    // safety first: whatever ended the trial, the robot stops
    p.robot.stop();
    let stats = p.controller.stats();
    let st = p.robot.state();
    trial.time_s = now_ms / 1000.0;
    trial.mode_switches = stats.mode_switches;
    trial.switching_time_s = stats.switching_time_ms / 1000.0;
    trial.collisions = st.collisions;
    trial.assist = assist.stats();
    // (strides are counted from the first window's end, so this is within the trial's time)
    trial.contact_rest_s = Some(contact_rest.seconds(trial.time_s));
    trial.ended_by = ended_by;
    // stored before the threads are joined: a hung device must not lose the trial
    let stored = p.setup.store.add_task_trial(&trial);
    if stored.is_ok() && !demo.is_empty() {
        let index = p
            .setup
            .store
            .demonstrations(&trial.user, Some(&trial.task))
            .map_or(0, |d| d.iter().map(|d| d.index + 1).max().unwrap_or(0));
        let d = Demonstration {
            user: trial.user.clone(),
            task: trial.task.clone(),
            index,
            source: DemoSource::Live,
            samples: demo,
        };
        if let Err(e) = p.setup.store.add_demonstration(&d) {
            // the trial is stored; the demonstration is a by-product
            tracing::warn!(error = %e, "could not store the trial's demonstration");
        }
    }
    if let Ok(seq) = stored {
        sink(LiveUpdate::Ended(Box::new(trial), seq));
    }
    drop(dec_rx);
    acquisition.stop();
    let _ = decoder_thread.join();
    stored.map(|_| ()).map_err(|e| e.to_string())
}

/// What a snapshot is made of besides the session itself.
struct SnapshotOf<'a> {
    trial: &'a TaskTrialRecord,
    last: &'a Option<Stride>,
    now_ms: f64,
    last_decision_ms: f64,
    complete: bool,
    pilot: Option<&'a TaskPilot>,
    assist: &'a SharedAutonomy,
    no_progress_s: f64,
    /// The user's command in its slot.
    command: Option<&'a JointCommand>,
    contact_reference: ContactReference,
}

fn snapshot(p: &Prepared, of: &SnapshotOf) -> LiveSnapshot {
    let SnapshotOf {
        trial,
        last,
        now_ms,
        last_decision_ms,
        complete,
        pilot,
        assist,
        no_progress_s,
        command,
        contact_reference,
    } = *of;
    let c = &p.controller;
    let stats = c.stats();
    let arms = last
        .as_ref()
        .map(|s| {
            s.decisions
                .iter()
                .map(|d| ArmView {
                    arm: d.arm,
                    gesture: d.gesture,
                    confidence: d.confidence,
                    votes: d.votes,
                })
                .collect()
        })
        .unwrap_or_default();
    let cameras = p.setup.cameras.and_then(|(w, h)| {
        let head = p.robot.render_depth(CameraId::Head, w, h).ok()?;
        let wrist = p.robot.render_depth(CameraId::Wrist, w, h).ok()?;
        Some([head, wrist])
    });
    let n = trial.commands.len();
    let robot = p.robot.state();
    let robot_holds = command
        .map(|c| stall::robot_holds(c, &robot))
        .unwrap_or_default();
    LiveSnapshot {
        now_ms,
        mode: c.mode(),
        bindings: c.mapping().of_mode(c.mode()).copied().collect(),
        safety: c.safety(),
        arms,
        recent_commands: trial.commands[n.saturating_sub(8)..].to_vec(),
        decision_age_ms: now_ms - last_decision_ms,
        decision_timeout_ms: p.user.stability.decision_timeout_ms,
        chord_held_ms: c.chord_held_ms(now_ms),
        mode_switches: stats.mode_switches,
        switching_time_s: stats.switching_time_ms / 1000.0,
        robot,
        links: p.robot.link_poses().clone(),
        footprints: drawing::footprints(&p.robot),
        task: Some(TaskView {
            id: p.setup.task.id.name().to_string(),
            criterion: p.setup.task.id.criterion().to_string(),
            elapsed_s: now_ms / 1000.0,
            time_limit_s: p.setup.time_limit_s,
            complete,
            subgoals: pilot.map(TaskPilot::progress),
        }),
        cameras,
        decode_us: last.as_ref().map_or(0.0, |s| s.decode_us),
        contact_new_bad: last.as_ref().map_or([0; 2], |s| s.new_bad),
        contact_reference,
        lidar_points: p.robot.lidar().points_world(),
        vote_window: p.user.stability.vote_window,
        assist: assist.view(),
        no_progress_s,
        robot_holds,
    }
}
