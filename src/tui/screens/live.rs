//! The live-control screen: one task trial of gesture control of the simulated Stretch, the
//! scripted pilot (the simulated participant) attempting the task's gestures. It shows the
//! latest [`LiveSnapshot`] — map, side view, head and wrist cameras, the mode's mapping, both
//! hands' decisions, the command stream, the task and the safety state — and turns the
//! clinician's keys into [`LiveCommand`]s. The trial runs on a [`LiveRunner`]; the screen only
//! reads its updates from the app's channel and never waits on it.

use crate::autonomy::Condition;
use crate::tui::widgets::TextInput;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use crossterm::event::{KeyCode, KeyEvent};
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph, Wrap};

use crate::clock::{Clock, ScaledClock, SystemClock};
use crate::control::{MotionSpeeds, Operator};
use crate::learn::classifier_choice::BuildError;
use crate::learn::{ClassifierChoice, build_classifiers};
use crate::live::{LiveCommand, LiveRunner, LiveSetup, LiveSnapshot, LiveUpdate, TimeBase};
use crate::robot::tasks::{Task, TaskId};
use crate::signal::SignalSource;
use crate::signal::acquisition::AcquisitionConfig;
use crate::signal::prefetch::Prefetched;
use crate::store::TaskTrialRecord;
use crate::study::PilotConfig;
use crate::tui::app::Message;
use crate::tui::calib::Ctx;
use crate::tui::screens::{Nav, Screen, ScreenId};
use crate::tui::theme;
use crate::tui::widgets::{DepthView, FloorMap, SideView, live_panels as panels};

const KEYS: &[(&str, &str)] = &[
    ("space", "clinician stop: halt the robot at once"),
    ("r", "resume after a stop (the hands must rest first)"),
    ("n", "next mode (voice stand-in)"),
    ("g", "gesture control on / off (voice stand-in)"),
    (
        "a",
        "align: type an object's name (voice stand-in); Enter aligns base turn and lift to it",
    ),
    ("x", "stop aligning (control is all the user's)"),
    (
        "w",
        "go to a room: type its name; the base follows the path while the user commands forward",
    ),
    ("h", "stop navigating"),
    (
        "Esc",
        "end the trial (stored); after the end: back to today's dashboard",
    ),
    (
        "u",
        "after the end: SUS and NASA-TLX answers for this trial",
    ),
];

/// Session time a trial may take, s (the CLI's default).
pub const TIME_LIMIT_S: f64 = 300.0;
/// Snapshots per second: above the issue's 10 Hz, below the 25 Hz tick.
pub const SNAPSHOT_HZ: f64 = 20.0;
/// Camera images rendered per snapshot (pixels); the panels sample them to their size.
pub const CAMERA_PX: (usize, usize) = (80, 40);

/// What the screen is doing.
#[derive(Debug, Clone, PartialEq)]
pub enum Stage {
    Starting,
    Running,
    /// The clinician ended the trial; waiting for it to be stored.
    Ending,
    /// Ended and stored.
    Ended(Box<TaskTrialRecord>),
    Failed(String),
}

/// The command a key sends during a trial; `gesture_on` is whether gesture control is on now
/// (so `g` toggles it).
pub fn command_for(key: KeyEvent, gesture_on: bool) -> Option<LiveCommand> {
    let op = match key.code {
        KeyCode::Char(' ') => Operator::Stop,
        KeyCode::Char('r') => Operator::Resume,
        KeyCode::Char('n') => Operator::NextMode,
        KeyCode::Char('g') if gesture_on => Operator::GestureControlOff,
        KeyCode::Char('g') => Operator::GestureControlOn,
        KeyCode::Esc => return Some(LiveCommand::EndTrial),
        _ => return None,
    };
    Some(LiveCommand::Operator(op))
}

/// What a typed name is for (text standing in for the paper's voice commands).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Entry {
    /// An object to align to.
    Object,
    /// A room to navigate to.
    Room,
}

/// The live screen.
pub struct LiveScreen {
    task: Option<TaskId>,
    autonomy: Condition,
    /// The "align to" (object) or "go to" (room) field, while it is open.
    target: Option<(Entry, TextInput)>,
    stage: Stage,
    /// Which classifier decodes, or why not the CNN.
    notice: Option<String>,
    snapshot: Option<Box<LiveSnapshot>>,
    gesture_on: bool,
    /// Commands sent, newest last (what the keys did; for tests and the key bar).
    sent: Vec<LiveCommand>,
    runner: Option<LiveRunner>,
    active: Arc<AtomicBool>,
    /// The ended trial's seq in the day's task-trial log (what its questionnaires refer to).
    trial_seq: Option<u32>,
    /// A line under the result: what became of the questionnaire answers (`true`: saved).
    note: Option<(String, bool)>,
}

impl std::fmt::Debug for LiveScreen {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveScreen")
            .field("task", &self.task)
            .field("stage", &self.stage)
            .field("running", &self.runner.is_some())
            .finish_non_exhaustive()
    }
}

impl Default for LiveScreen {
    fn default() -> Self {
        LiveScreen {
            task: None,
            autonomy: Condition::Teleop,
            target: None,
            stage: Stage::Starting,
            notice: None,
            snapshot: None,
            gesture_on: true,
            sent: Vec::new(),
            runner: None,
            active: Arc::new(AtomicBool::new(false)),
            trial_seq: None,
            note: None,
        }
    }
}

impl LiveScreen {
    /// Starts a trial of `task` for the selected user with each arm's active CNN, or — before
    /// any model is trained — the centroid baseline fitted on today's data (the screen says so).
    pub fn enter(&mut self, task: TaskId, autonomy: Condition, ctx: &mut Ctx) {
        self.leave(ctx);
        *self = LiveScreen {
            task: Some(task),
            autonomy,
            ..LiveScreen::default()
        };
        if let Err(e) = self.try_start(task, ctx) {
            self.stage = Stage::Failed(e);
        }
    }

    fn try_start(&mut self, task: TaskId, ctx: &mut Ctx) -> Result<(), String> {
        let user = ctx.user.as_ref().ok_or("no user selected")?.id.clone();
        let store = ctx.store()?;
        let today = ctx.setup.today;
        let classifiers = match build_classifiers(ClassifierChoice::Cnn, &store, &user, today) {
            Ok(c) => c,
            Err(BuildError::NoModel { .. }) => {
                self.notice = Some(
                    "no trained model: decoding with the centroid baseline (t on the dashboard trains the CNNs)"
                        .into(),
                );
                build_classifiers(ClassifierChoice::Centroid, &store, &user, today).map_err(
                    |e| match e {
                        BuildError::NoCollection { .. } => format!(
                            "no trained model and no collection data on {today}: run c (collection) and t (training) on the dashboard first"
                        ),
                        e => e.to_string(),
                    },
                )?
            }
            Err(e) => return Err(e.to_string()),
        };
        let tx = ctx
            .tx
            .clone()
            .ok_or("no live stream in this mode: the trial cannot start")?;
        let spec = ctx
            .setup
            .source
            .clone()
            .ok_or("no signal source: the trial cannot start")?;
        let (source, control) = spec.open(ctx.setup.today).map_err(|e| format!("{e:#}"))?;
        let seed = spec.sim_seed().unwrap_or(0);
        let (source, pilot): (Box<dyn SignalSource>, _) = match control {
            Some(c) => {
                let s: Box<dyn SignalSource> =
                    Box::new(Prefetched::new(source, 160).map_err(|e| e.to_string())?);
                let cfg = PilotConfig {
                    seed,
                    ..PilotConfig::default()
                };
                (s, Some((c, cfg)))
            }
            None => (source, None),
        };
        let clock: Arc<dyn Clock> = match ctx.setup.speed {
            Some(s) if pilot.is_some() => Arc::new(ScaledClock::new(s)),
            _ => Arc::new(SystemClock::new()),
        };
        let acquisition = AcquisitionConfig {
            mains_hz: ctx.setup.mains_hz,
            drop_backlog: pilot.is_none(),
            ..AcquisitionConfig::default()
        };
        let active = Arc::new(AtomicBool::new(true));
        let flag = active.clone();
        let mut sink = crate::tui::event::live_sink(tx);
        let runner = LiveRunner::start(
            LiveSetup {
                store,
                user,
                date: today,
                source,
                pilot,
                clock,
                time: TimeBase::Paced,
                acquisition,
                classifiers,
                task: Task::new(task, seed),
                time_limit_s: TIME_LIMIT_S,
                speeds: MotionSpeeds::default(),
                autonomy: self.autonomy,
                // the map lives beside the database (none in tests: built in memory)
                maps_dir: ctx.setup.db.as_ref().map(|db| {
                    let dir = db.parent().unwrap_or(std::path::Path::new("."));
                    crate::autonomy::navigate::home_map_dir(dir)
                }),
                snapshot_hz: SNAPSHOT_HZ,
                cameras: Some(CAMERA_PX),
            },
            // a left trial's late updates are dropped, not shown on the next one
            move |u| !flag.load(Ordering::SeqCst) || sink(u),
        )
        .map_err(|e| e.to_string())?;
        self.active = active;
        self.runner = Some(runner);
        Ok(())
    }

    /// Leaving the screen ends a running trial (stored; its thread is joined when the app
    /// closes).
    pub fn leave(&mut self, ctx: &mut Ctx) {
        self.active.store(false, Ordering::SeqCst);
        if let Some(r) = self.runner.take() {
            r.send(LiveCommand::EndTrial);
            ctx.retired_live.push(r);
        }
    }

    pub fn stage(&self) -> &Stage {
        &self.stage
    }

    pub fn task(&self) -> Option<TaskId> {
        self.task
    }

    pub fn snapshot(&self) -> Option<&LiveSnapshot> {
        self.snapshot.as_deref()
    }

    /// The ended trial and its seq in the day's log, once it is stored.
    pub fn ended_trial(&self) -> Option<(&TaskTrialRecord, u32)> {
        match (&self.stage, self.trial_seq) {
            (Stage::Ended(r), Some(seq)) => Some((r, seq)),
            _ => None,
        }
    }

    /// The line shown under the ended trial's result (the questionnaire screen's outcome).
    pub fn set_note(&mut self, line: String, saved: bool) {
        self.note = Some((line, saved));
    }

    pub fn note(&self) -> Option<&str> {
        self.note.as_ref().map(|(l, _)| l.as_str())
    }

    /// Every command the keys have sent this trial, in order.
    pub fn sent(&self) -> &[LiveCommand] {
        &self.sent
    }

    /// An update of the runner.
    pub fn on_update(&mut self, u: LiveUpdate) {
        match u {
            LiveUpdate::Started { .. } => self.stage = Stage::Running,
            LiveUpdate::Snapshot(s) => {
                if self.stage == Stage::Starting {
                    self.stage = Stage::Running;
                }
                self.snapshot = Some(s);
            }
            LiveUpdate::Control(_) => {}
            LiveUpdate::Ended(r, seq) => {
                self.runner = None;
                self.stage = Stage::Ended(r);
                self.trial_seq = Some(seq);
                self.note = None;
            }
            LiveUpdate::Failed(e) => {
                self.runner = None;
                self.stage = Stage::Failed(e);
            }
        }
    }

    pub fn handle_key(&mut self, key: KeyEvent, ctx: &mut Ctx) -> Nav {
        let live = matches!(self.stage, Stage::Starting | Stage::Running);
        if !live {
            return match key.code {
                KeyCode::Esc | KeyCode::Enter => {
                    self.leave(ctx);
                    Nav::Go(ScreenId::Dashboard)
                }
                KeyCode::Char('u') if self.ended_trial().is_some() => {
                    Nav::Go(ScreenId::Questionnaire)
                }
                _ => Nav::Stay,
            };
        }
        let cmd = if let Some((entry, field)) = self.target.as_mut() {
            // typing an object's or a room's name (text standing in for speech)
            match key.code {
                KeyCode::Enter => {
                    let q = field.value.trim().to_string();
                    let entry = *entry;
                    self.target = None;
                    if q.is_empty() {
                        return Nav::Stay;
                    }
                    match entry {
                        Entry::Object => LiveCommand::Align(q),
                        Entry::Room => LiveCommand::Room(q),
                    }
                }
                KeyCode::Esc => {
                    self.target = None;
                    return Nav::Stay;
                }
                _ => {
                    field.handle(key);
                    return Nav::Stay;
                }
            }
        } else {
            match key.code {
                KeyCode::Char('a') if self.autonomy.aligns() => {
                    self.target = Some((Entry::Object, TextInput::new(40)));
                    return Nav::Stay;
                }
                KeyCode::Char('x') if self.autonomy.aligns() => LiveCommand::CancelAlign,
                KeyCode::Char('w') if self.autonomy.navigates() => {
                    self.target = Some((Entry::Room, TextInput::new(32)));
                    return Nav::Stay;
                }
                KeyCode::Char('h') if self.autonomy.navigates() => LiveCommand::CancelRoom,
                _ => match command_for(key, self.gesture_on) {
                    Some(c) => c,
                    None => return Nav::Stay,
                },
            }
        };
        match cmd {
            LiveCommand::Operator(Operator::GestureControlOff) => self.gesture_on = false,
            LiveCommand::Operator(Operator::GestureControlOn) => self.gesture_on = true,
            LiveCommand::EndTrial => self.stage = Stage::Ending,
            _ => {}
        }
        self.sent.push(cmd.clone());
        if let Some(r) = &self.runner {
            r.send(cmd);
        } else if cmd == LiveCommand::EndTrial {
            // nothing runs (a test, or the start failed): nothing to wait for
            self.stage = Stage::Failed("no trial was running".into());
        }
        Nav::Stay
    }

    fn key_bar(&self) -> Line<'static> {
        if let (Stage::Starting | Stage::Running, Some((entry, field))) =
            (&self.stage, &self.target)
        {
            let (label, hint) = match entry {
                Entry::Object => (
                    "align to",
                    "   type the object's name · Enter align to it · Esc cancel",
                ),
                Entry::Room => (
                    "go to",
                    "   type a room (bedroom, bedroom-user, hallway, kitchen, kitchen-table) · Enter plan · Esc cancel",
                ),
            };
            let mut line = field.line(label, true);
            line.spans.push(Span::styled(hint, theme::dim()));
            return line;
        }
        let text = match &self.stage {
            Stage::Starting | Stage::Running => format!(
                "space STOP · r resume · n next mode · g gesture control {}{} · Esc end trial · ? help",
                if self.gesture_on { "off" } else { "on" },
                match (self.autonomy.aligns(), self.autonomy.navigates()) {
                    (true, true) =>
                        " · a align to… · x stop aligning · w go to room… · h stop navigating",
                    (true, false) => " · a align to… · x stop aligning",
                    (false, true) => " · w go to room… · h stop navigating",
                    (false, false) => "",
                }
            ),
            Stage::Ending => "ending the trial: storing it…".to_string(),
            Stage::Ended(_) if self.trial_seq.is_some() => {
                "u questionnaires (SUS, NASA-TLX) · Esc / Enter today's dashboard · ? help".into()
            }
            Stage::Ended(_) | Stage::Failed(_) => "Esc / Enter today's dashboard · ? help".into(),
        };
        Line::styled(text, theme::dim())
    }

    fn draw_live(&self, frame: &mut Frame, area: Rect, s: &LiveSnapshot) {
        let [banner, top, middle, bottom] = Layout::vertical([
            Constraint::Length(3),
            Constraint::Fill(5),
            Constraint::Fill(3),
            Constraint::Fill(2),
        ])
        .areas(area);
        let style = panels::safety_style(s.safety);
        frame.render_widget(
            Paragraph::new(vec![
                Line::raw(""),
                Line::raw(panels::safety_text(s)),
                panels::stall_line(s).unwrap_or_default(),
            ])
            .centered()
            .style(style),
            banner,
        );
        let [map, side] = Layout::horizontal([Constraint::Fill(3), Constraint::Fill(2)]).areas(top);
        let b = s.robot.base;
        let block = Block::bordered().title(format!(
            " map  x {:.2} y {:.2} m  heading {:.0}° ",
            b.x_m,
            b.y_m,
            b.heading_rad.to_degrees()
        ));
        let path = match &s.assist.nav {
            crate::autonomy::assist::NavState::Following { path, .. } => path.as_slice(),
            _ => &[],
        };
        // the monitor's zones on the side the base moves to (ahead when still)
        let forward = s.robot.velocity[crate::robot::Dof::BaseLinear.index()] >= 0.0;
        let cfg = crate::autonomy::collision::MonitorConfig::default();
        let zones = [
            (cfg.zone_world(&b, forward, true), theme::ZONE_SLOW),
            (cfg.zone_world(&b, forward, false), theme::ZONE_STOP),
        ];
        frame.render_widget(
            FloorMap {
                footprints: &s.footprints,
                base: b,
                lidar: &s.lidar_points,
                path,
                zones: &zones,
            },
            block.inner(map),
        );
        frame.render_widget(block, map);
        let block = Block::bordered().title(match s.robot.held {
            Some(o) => format!(" side view  holding {} ", o.name()),
            None => " side view ".to_string(),
        });
        frame.render_widget(
            SideView {
                base: &b,
                links: &s.links,
                joints: &s.robot.joints,
            },
            block.inner(side),
        );
        frame.render_widget(block, side);

        // the mapping's lines are the longest ("wrist-extension → base-rotate-right")
        let [head, wrist, mapping, hands] = Layout::horizontal([
            Constraint::Fill(3),
            Constraint::Fill(3),
            Constraint::Fill(4),
            Constraint::Fill(3),
        ])
        .areas(middle);
        for (i, (rect, name)) in [(head, " head camera "), (wrist, " wrist camera ")]
            .into_iter()
            .enumerate()
        {
            let block = Block::bordered().title(name);
            match &s.cameras {
                Some(imgs) => frame.render_widget(DepthView { image: &imgs[i] }, block.inner(rect)),
                None => frame.render_widget(
                    Paragraph::new(Line::styled("no image", theme::dim())),
                    block.inner(rect),
                ),
            }
            frame.render_widget(block, rect);
        }
        let panel_owned = |title: String, lines: Vec<Line<'static>>| {
            Paragraph::new(lines)
                .wrap(Wrap { trim: false })
                .block(Block::bordered().title(title))
        };
        let panel = |title: &str, lines| panel_owned(title.to_string(), lines);
        let title = format!(" mapping: {} ", s.mode.name());
        frame.render_widget(panel_owned(title, panels::mapping_lines(s)), mapping);
        frame.render_widget(panel(" hands ", panels::hand_lines(s)), hands);
        let [commands, task] =
            Layout::horizontal([Constraint::Fill(1), Constraint::Fill(1)]).areas(bottom);
        frame.render_widget(panel(" commands ", panels::command_lines(s)), commands);
        frame.render_widget(panel(" task ", panels::task_lines(s)), task);
    }
}

impl Screen for LiveScreen {
    fn title(&self) -> &'static str {
        "Live control"
    }

    fn draw(&self, frame: &mut Frame, area: Rect) {
        let task = self.task.map_or("", TaskId::name);
        let block = Block::bordered().title(Line::styled(
            format!(" Live control: {task} "),
            theme::title(),
        ));
        let inner = block.inner(area);
        frame.render_widget(block, area);
        let [notice, body, footer] = Layout::vertical([
            Constraint::Length(u16::from(self.notice.is_some())),
            Constraint::Fill(1),
            Constraint::Length(1),
        ])
        .areas(inner);
        frame.render_widget(Paragraph::new(self.key_bar()), footer);
        if let Some(n) = &self.notice {
            frame.render_widget(
                Paragraph::new(Line::styled(n.clone(), theme::warn())),
                notice,
            );
        }
        let message = match &self.stage {
            Stage::Ended(r) => {
                let mut lines = panels::result_lines(r);
                if let Some((n, saved)) = &self.note {
                    let style = if *saved { theme::good() } else { theme::dim() };
                    lines.push(Line::raw(""));
                    lines.push(Line::styled(n.clone(), style));
                }
                Some(lines)
            }
            Stage::Failed(e) => Some(vec![Line::styled(e.clone(), theme::bad())]),
            _ => None,
        };
        match (message, &self.snapshot) {
            (Some(lines), _) => {
                frame.render_widget(Paragraph::new(lines).wrap(Wrap { trim: false }), body)
            }
            (None, Some(s)) => self.draw_live(frame, body, s),
            (None, None) => frame.render_widget(
                Paragraph::new(Line::styled(
                    "starting the stream, the decoder and the robot…",
                    theme::dim(),
                )),
                body,
            ),
        }
    }

    fn on_key(&self, key: KeyEvent) -> Option<Message> {
        Some(Message::Screen(key))
    }

    fn help(&self) -> &'static [(&'static str, &'static str)] {
        KEYS
    }
}
