//! A calibration session (MVC or collection) run by a [`SessionRunner`] on a stream of its own:
//! the cued gesture with its pictogram and instruction, the cue and hold countdowns, each
//! performing arm's effort against the target band (or in µV for MVC), progress, live heatmaps,
//! the last trial's result, and the clinician's keys. The UI only ever reads the runner's
//! updates from the app's channel; it never waits on the runner.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use crossterm::event::{KeyCode, KeyEvent};
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::Modifier;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph, Wrap};

use crate::clock::{Clock, ScaledClock, SystemClock};
use crate::gesture::Gesture;
use crate::profile::Catalog;
use crate::protocol::plan::PlannedTrial;
use crate::protocol::runner::{RunnerCommand, RunnerSetup, RunnerUpdate, SessionRunner};
use crate::protocol::{CueEvent, Protocol};
use crate::signal::SignalSource;
use crate::signal::acquisition::AcquisitionConfig;
use crate::signal::layout::Arm;
use crate::signal::prefetch::Prefetched;
use crate::store::{CollectionSession, SessionStatus, Trial};
use crate::study::FollowerConfig;
use crate::tui::app::Message;
use crate::tui::calib::Ctx;
use crate::tui::event::AppEvent;
use crate::tui::screens::grids::{PANEL_WIDTH, draw_arm_grids};
use crate::tui::screens::{Nav, Screen, ScreenId, SessionKindChoice};
use crate::tui::theme;

const KEYS: &[(&str, &str)] = &[
    ("Space", "pause / resume"),
    ("r", "redo the last trial"),
    ("s", "skip the current gesture"),
    ("a", "abort the session (asks y/n)"),
    ("y / n", "answer a prompt"),
    ("Esc", "after the end: back to today's dashboard"),
];

/// What the session screen is doing.
#[derive(Debug, Clone, PartialEq)]
pub enum Stage {
    /// An in-progress session of this protocol exists today: resume it (y) or go back (n)?
    AskResume {
        session: u64,
        trials: usize,
    },
    /// Waiting for the runner's start.
    Starting,
    Running,
    Ended {
        session: Box<CollectionSession>,
        trials: usize,
    },
    /// Could not start, or the runner failed.
    Failed(String),
}

/// Where the current trial is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Phase {
    Cue { hold_at_s: f64 },
    Hold { until_s: f64 },
    Rest,
    Paused,
}

/// One completed trial as the screen reports it.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialResult {
    pub trial: Trial,
    /// Per performing arm: % MVC (collection) or µV (MVC).
    pub effort: Vec<(Arm, f32)>,
}

/// The session screen.
pub struct SessionScreen {
    catalog: Catalog,
    protocol: Option<Protocol>,
    stage: Stage,
    session: Option<CollectionSession>,
    planned: usize,
    done_before: usize,
    current: Option<(u32, PlannedTrial, Option<u32>)>,
    phase: Option<Phase>,
    now_s: f64,
    rms: Vec<f32>,
    effort_uv: [f32; 2],
    effort_pct: [Option<f32>; 2],
    max_uv: f32,
    results: Vec<TrialResult>,
    discarded: usize,
    confirm_abort: bool,
    runner: Option<SessionRunner>,
    active: Arc<AtomicBool>,
}

impl std::fmt::Debug for SessionScreen {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SessionScreen")
            .field("stage", &self.stage)
            .field("running", &self.runner.is_some())
            .finish_non_exhaustive()
    }
}

impl Default for SessionScreen {
    fn default() -> Self {
        SessionScreen {
            catalog: Catalog::builtin(),
            protocol: None,
            stage: Stage::Starting,
            session: None,
            planned: 0,
            done_before: 0,
            current: None,
            phase: None,
            now_s: 0.0,
            rms: Vec::new(),
            effort_uv: [0.0; 2],
            effort_pct: [None; 2],
            max_uv: 0.0,
            results: Vec::new(),
            discarded: 0,
            confirm_abort: false,
            runner: None,
            active: Arc::new(AtomicBool::new(false)),
        }
    }
}

impl SessionScreen {
    /// Prepares a session of `kind`: asks about resuming when one is in progress today,
    /// otherwise starts it.
    pub fn enter(&mut self, kind: SessionKindChoice, ctx: &mut Ctx) {
        self.leave(ctx);
        let protocol = match kind {
            SessionKindChoice::Mvc => ctx.setup.mvc.clone(),
            SessionKindChoice::Collection => ctx.setup.collection.clone(),
            SessionKindChoice::Screening => ctx.setup.screening.clone(),
        };
        *self = SessionScreen {
            protocol: Some(protocol.clone()),
            ..SessionScreen::default()
        };
        let Some(user) = ctx.user.as_ref().map(|u| u.id.clone()) else {
            self.stage = Stage::Failed("no user selected".into());
            return;
        };
        let unfinished = ctx.store().and_then(|s| {
            let today = s
                .sessions(&user, Some(ctx.setup.today))
                .map_err(|e| e.to_string())?;
            let open = today
                .into_iter()
                .filter(|s| s.protocol == protocol.name && s.status == SessionStatus::InProgress)
                .max_by_key(|s| s.seq_in_day);
            match open {
                Some(o) => {
                    let n = s.trials(o.id).map_err(|e| e.to_string())?.len();
                    Ok(Some((o.id, n)))
                }
                None => Ok(None),
            }
        });
        match unfinished {
            Ok(Some((session, trials))) => self.stage = Stage::AskResume { session, trials },
            Ok(None) => self.start(ctx, false),
            Err(e) => self.stage = Stage::Failed(e),
        }
    }

    fn start(&mut self, ctx: &mut Ctx, resume: bool) {
        self.stage = Stage::Starting;
        if let Err(e) = self.try_start(ctx, resume) {
            self.stage = Stage::Failed(e);
        }
    }

    fn try_start(&mut self, ctx: &mut Ctx, resume: bool) -> Result<(), String> {
        let protocol = self.protocol.clone().ok_or("no protocol")?;
        let user = ctx.user.as_ref().ok_or("no user selected")?.id.clone();
        let tx = ctx
            .tx
            .clone()
            .ok_or("no live stream in this mode: the session cannot start")?;
        let spec = ctx
            .setup
            .source
            .clone()
            .ok_or("no signal source: the session cannot start")?;
        let store = ctx.store()?;
        let paths = ctx.paths()?;
        let (source, control) = spec.open(ctx.setup.today).map_err(|e| format!("{e:#}"))?;
        let (source, sim): (Box<dyn SignalSource>, _) = match control {
            Some(c) => {
                let follower = FollowerConfig {
                    seed: spec.sim_seed().unwrap_or(0),
                    ..FollowerConfig::default()
                };
                let s: Box<dyn SignalSource> =
                    Box::new(Prefetched::new(source, 160).map_err(|e| e.to_string())?);
                (s, Some((c, follower)))
            }
            None => (source, None),
        };
        let clock: Arc<dyn Clock> = match ctx.setup.speed {
            Some(s) if sim.is_some() => Arc::new(ScaledClock::new(s)),
            _ => Arc::new(SystemClock::new()),
        };
        let acquisition = AcquisitionConfig {
            mains_hz: ctx.setup.mains_hz,
            drop_backlog: sim.is_none(),
            ..AcquisitionConfig::default()
        };
        let active = Arc::new(AtomicBool::new(true));
        let flag = active.clone();
        let mut sink = crate::tui::event::runner_sink(tx);
        let runner = SessionRunner::start(
            RunnerSetup {
                store,
                paths,
                user,
                protocol,
                date: ctx.setup.today,
                resume,
                source,
                sim,
                clock,
                acquisition,
                auto_redo: true,
                online_accuracy: Default::default(),
                record_raw: true,
            },
            // a left (retired) session's late updates are dropped, not shown on the next one
            move |u| !flag.load(Ordering::SeqCst) || sink(u),
        )
        .map_err(|e| e.to_string())?;
        self.active = active;
        self.runner = Some(runner);
        Ok(())
    }

    /// Leaving the screen: a running session is aborted (its thread is joined when the app
    /// closes, after the event channel, so it can never block the UI).
    pub fn leave(&mut self, ctx: &mut Ctx) {
        self.active.store(false, Ordering::SeqCst);
        if let Some(r) = self.runner.take() {
            r.send(RunnerCommand::Abort);
            ctx.retired.push(r);
        }
    }

    pub fn stage(&self) -> &Stage {
        &self.stage
    }

    pub fn results(&self) -> &[TrialResult] {
        &self.results
    }

    fn is_mvc(&self) -> bool {
        match &self.session {
            Some(s) => s.effort_band.is_none(),
            None => self
                .protocol
                .as_ref()
                .is_some_and(|p| p.kind == crate::protocol::ProtocolKind::Mvc),
        }
    }

    /// The arms that perform `t` (both for rest).
    fn performing(t: &PlannedTrial) -> Vec<Arm> {
        let arms: Vec<Arm> = Arm::BOTH
            .into_iter()
            .filter(|a| t.labels.get(a).is_some_and(|g| *g == t.gesture))
            .collect();
        if arms.is_empty() || t.gesture == Gesture::Rest {
            t.labels.keys().copied().collect()
        } else {
            arms
        }
    }

    /// An update of the runner.
    pub fn on_update(&mut self, u: RunnerUpdate) {
        match u {
            RunnerUpdate::Started {
                session,
                planned,
                done,
            } => {
                self.session = Some(session);
                self.planned = planned;
                self.done_before = done;
                self.stage = Stage::Running;
            }
            RunnerUpdate::Engine { event, now_s } => {
                self.now_s = self.now_s.max(now_s);
                self.on_engine(event);
            }
            RunnerUpdate::Live {
                now_s,
                rms_uv,
                effort_uv,
                effort_pct,
            } => {
                self.now_s = now_s;
                self.rms = rms_uv;
                self.effort_uv = effort_uv;
                self.effort_pct = effort_pct;
                self.max_uv = self.max_uv.max(effort_uv[0]).max(effort_uv[1]);
                if self.stage == Stage::Starting {
                    self.stage = Stage::Running;
                }
            }
            RunnerUpdate::Quality(_) => {}
            RunnerUpdate::Ended { session, trials } => {
                self.runner = None;
                self.confirm_abort = false;
                self.stage = Stage::Ended {
                    session: Box::new(session),
                    trials,
                };
            }
            RunnerUpdate::Failed(e) => {
                self.runner = None;
                self.stage = Stage::Failed(e);
            }
        }
    }

    fn on_engine(&mut self, ev: CueEvent) {
        match ev {
            CueEvent::CueStarted {
                index,
                trial,
                redo_of,
                hold_at_s,
            } => {
                self.current = Some((index, trial, redo_of));
                self.phase = Some(Phase::Cue { hold_at_s });
            }
            CueEvent::HoldStarted { until_s, .. } => self.phase = Some(Phase::Hold { until_s }),
            CueEvent::TrialCompleted {
                trial, effort_uv, ..
            } => {
                let mvc = self.is_mvc();
                let effort = Arm::BOTH
                    .into_iter()
                    .filter_map(|a| {
                        if mvc {
                            effort_uv.get(&a).map(|e| (a, *e))
                        } else {
                            trial.effort_pct_mvc.get(&a).map(|e| (a, *e))
                        }
                    })
                    .collect();
                self.results.push(TrialResult { trial, effort });
                self.phase = Some(Phase::Rest);
            }
            CueEvent::TrialDiscarded { .. } => {
                self.discarded += 1;
                self.phase = Some(Phase::Rest);
            }
            CueEvent::Paused => self.phase = Some(Phase::Paused),
            CueEvent::Resumed => self.phase = Some(Phase::Rest),
            CueEvent::Finished | CueEvent::Aborted => self.phase = None,
        }
    }

    fn send(&self, c: RunnerCommand) {
        if let Some(r) = &self.runner {
            r.send(c);
        }
    }

    pub fn handle_key(&mut self, key: KeyEvent, ctx: &mut Ctx) -> Nav {
        if let Stage::AskResume { .. } = self.stage {
            return match key.code {
                KeyCode::Char('y') => {
                    self.start(ctx, true);
                    Nav::Stay
                }
                KeyCode::Char('n') | KeyCode::Esc => Nav::Go(ScreenId::Dashboard),
                _ => Nav::Stay,
            };
        }
        if self.confirm_abort {
            match key.code {
                KeyCode::Char('y') => {
                    self.send(RunnerCommand::Abort);
                    self.confirm_abort = false;
                }
                KeyCode::Char('n') | KeyCode::Esc => self.confirm_abort = false,
                _ => {}
            }
            return Nav::Stay;
        }
        let running = matches!(self.stage, Stage::Running | Stage::Starting);
        match key.code {
            KeyCode::Char(' ') if running => {
                let paused = self.phase == Some(Phase::Paused);
                self.send(if paused {
                    RunnerCommand::Resume
                } else {
                    RunnerCommand::Pause
                });
            }
            KeyCode::Char('r') if running => self.send(RunnerCommand::RedoLast),
            KeyCode::Char('s') if running => self.send(RunnerCommand::SkipGesture),
            KeyCode::Char('a') | KeyCode::Esc if running => self.confirm_abort = true,
            KeyCode::Esc => {
                self.leave(ctx);
                return Nav::Go(ScreenId::Dashboard);
            }
            _ => {}
        }
        Nav::Stay
    }

    fn header(&self) -> Line<'static> {
        let name = self
            .protocol
            .as_ref()
            .map_or("session".to_string(), |p| p.name.clone());
        let mut s = vec![Span::styled(name, theme::title())];
        if let Some(sess) = &self.session {
            s.push(Span::raw(format!(" · #{}", sess.id)));
            match sess.effort_band {
                Some(b) => s.push(Span::raw(format!(
                    " · band {:.0}-{:.0} % MVC",
                    b.low_pct, b.high_pct
                ))),
                None => s.push(Span::raw(" · maximal effort")),
            }
        }
        let done = self.done_before + self.results.len();
        if let Some((index, t, redo)) = &self.current {
            s.push(Span::raw(format!(
                " · trial {}/{} · set {} rep {}",
                index + 1,
                self.planned,
                t.set + 1,
                t.rep + 1
            )));
            if let Some(r) = redo {
                s.push(Span::styled(format!(" (redo of {})", r + 1), theme::warn()));
            }
        } else if self.planned > 0 {
            s.push(Span::raw(format!(" · {done}/{} done", self.planned)));
        }
        Line::from(s)
    }

    fn band_bar(&self, arm: Arm, width: usize) -> Line<'static> {
        let i = arm.index();
        let label = format!("{} ", if arm == Arm::Left { 'L' } else { 'R' });
        let band = self.session.as_ref().and_then(|s| s.effort_band);
        let (value, full, unit, lo_hi) = match band {
            Some(b) => (
                self.effort_pct[i].unwrap_or(f32::NAN),
                (b.high_pct * 2.0).max(60.0),
                "%",
                Some((b.low_pct, b.high_pct)),
            ),
            None => (
                self.effort_uv[i],
                (self.max_uv * 1.25).max(50.0),
                "µV",
                None,
            ),
        };
        let text = if value.is_finite() {
            format!(" {value:>6.1} {unit}")
        } else {
            format!("      – {unit}")
        };
        let bar_w = width
            .saturating_sub(label.len() + text.chars().count())
            .max(3);
        let filled = if value.is_finite() {
            ((value / full).clamp(0.0, 1.0) * bar_w as f32).round() as usize
        } else {
            0
        };
        let mut spans = vec![Span::styled(label, theme::title())];
        for c in 0..bar_w {
            let at = (c as f32 + 0.5) / bar_w as f32 * full;
            let in_band = lo_hi.is_some_and(|(lo, hi)| at >= lo && at <= hi);
            let ch = if c < filled { "█" } else { "░" };
            let style = match (c < filled, in_band) {
                (true, true) => theme::good(),
                (true, false) => theme::bar_fill(),
                (false, true) => theme::good().add_modifier(Modifier::DIM),
                (false, false) => theme::bar_empty(),
            };
            spans.push(Span::styled(ch, style));
        }
        let in_band = lo_hi.is_some_and(|(lo, hi)| value >= lo && value <= hi);
        spans.push(Span::styled(
            text,
            if in_band {
                theme::good()
            } else {
                theme::title()
            },
        ));
        Line::from(spans)
    }

    fn result_line(r: &TrialResult, mvc: bool) -> Line<'static> {
        let effort: Vec<String> = r
            .effort
            .iter()
            .map(|(a, e)| {
                if mvc {
                    format!("{} {e:.1} µV", a.name())
                } else {
                    format!("{} {e:.1} %", a.name())
                }
            })
            .collect();
        let (verdict, style) = if mvc {
            ("stored".to_string(), theme::good())
        } else if r.trial.in_band {
            ("in band".to_string(), theme::good())
        } else {
            ("OUT OF BAND, redo".to_string(), theme::bad())
        };
        Line::from(vec![
            Span::raw(format!(
                "trial {} {} {} ",
                r.trial.index + 1,
                r.trial.gesture,
                effort.join(" ")
            )),
            Span::styled(verdict, style),
        ])
    }

    fn running_lines(&self, width: usize) -> Vec<Line<'static>> {
        let mut lines = vec![self.header()];
        let mvc = self.is_mvc();
        match &self.current {
            Some((_, t, _)) => {
                let e = self.catalog.entry(t.gesture);
                lines.push(Line::styled(
                    t.gesture.name().to_uppercase().replace('-', " "),
                    theme::title().add_modifier(Modifier::BOLD),
                ));
                for l in e.pictogram.trim_end_matches('\n').lines() {
                    lines.push(Line::styled(l.to_string(), theme::key()));
                }
                lines.push(Line::raw(e.instruction.clone()));
                let countdown = match self.phase {
                    Some(Phase::Cue { hold_at_s }) => Line::styled(
                        format!("GET READY  {:.1} s", (hold_at_s - self.now_s).max(0.0)),
                        theme::warn(),
                    ),
                    Some(Phase::Hold { until_s }) => Line::styled(
                        format!("HOLD  {:.1} s", (until_s - self.now_s).max(0.0)),
                        theme::good().add_modifier(Modifier::BOLD),
                    ),
                    Some(Phase::Paused) => Line::styled("PAUSED (Space resumes)", theme::warn()),
                    Some(Phase::Rest) | None => Line::styled("rest", theme::dim()),
                };
                lines.push(countdown);
                for arm in Self::performing(t) {
                    lines.push(self.band_bar(arm, width));
                }
            }
            None => {
                lines.push(Line::styled(
                    match self.stage {
                        Stage::Starting => "starting the session…",
                        _ => "waiting for the first cue…",
                    },
                    theme::dim(),
                ));
                for arm in Arm::BOTH {
                    lines.push(self.band_bar(arm, width));
                }
            }
        }
        if let Some(r) = self.results.last() {
            lines.push(Self::result_line(r, mvc));
        }
        if self.confirm_abort {
            lines.push(Line::styled(
                "Abort the session? Stored trials are kept. y / n",
                theme::bad(),
            ));
        } else {
            lines.push(Line::styled(
                "Space pause · r redo · s skip · a abort · ? help",
                theme::dim(),
            ));
        }
        lines
    }

    fn summary_lines(&self, session: &CollectionSession, trials: usize) -> Vec<Line<'static>> {
        let mvc = session.effort_band.is_none();
        let in_band = self.results.iter().filter(|r| r.trial.in_band).count();
        let out = self.results.len() - in_band;
        let redone = self
            .results
            .iter()
            .filter(|r| r.trial.redo_of.is_some())
            .count();
        let mut lines = vec![
            Line::styled(
                format!(
                    "Session {} {}: {}",
                    session.id,
                    session.protocol,
                    match session.status {
                        SessionStatus::Completed => "completed",
                        SessionStatus::Aborted => "aborted",
                        SessionStatus::InProgress => "stopped",
                    }
                ),
                theme::title(),
            ),
            Line::raw(format!("{trials} trials stored")),
        ];
        if mvc {
            lines.push(Line::raw("MVC references stored:"));
            for r in self.results.iter().rev().take(8).rev() {
                lines.push(Self::result_line(r, true));
            }
        } else {
            lines.push(Line::styled(format!("{in_band} in band"), theme::good()));
            lines.push(Line::styled(
                format!("{out} out of band, {redone} redone"),
                if out > 0 { theme::warn() } else { theme::dim() },
            ));
        }
        if self.discarded > 0 {
            lines.push(Line::raw(format!("{} trials discarded", self.discarded)));
        }
        lines.push(Line::raw(""));
        lines.push(Line::styled("Esc back to today", theme::dim()));
        lines
    }
}

impl Screen for SessionScreen {
    fn title(&self) -> &'static str {
        "Session"
    }

    fn draw(&self, frame: &mut Frame, area: Rect) {
        let [left, right] =
            Layout::horizontal([Constraint::Fill(1), Constraint::Length(PANEL_WIDTH)]).areas(area);
        let block = Block::bordered();
        let inner = block.inner(left);
        frame.render_widget(block, left);
        let lines = match &self.stage {
            Stage::AskResume { session, trials } => vec![
                self.header(),
                Line::raw(""),
                Line::styled(
                    format!("Session {session} is in progress today ({trials} trials stored)."),
                    theme::warn(),
                ),
                Line::raw("Resume it? y resumes · n back"),
            ],
            Stage::Failed(e) => vec![
                self.header(),
                Line::styled(format!("The session cannot run: {e}"), theme::bad()),
                Line::styled("Esc back to today", theme::dim()),
            ],
            Stage::Ended { session, trials } => self.summary_lines(session, *trials),
            Stage::Starting | Stage::Running => self.running_lines(inner.width as usize),
        };
        frame.render_widget(Paragraph::new(lines).wrap(Wrap { trim: false }), inner);
        draw_arm_grids(frame, right, &self.rms, &[]);
    }

    fn on_key(&self, key: KeyEvent) -> Option<Message> {
        Some(Message::Screen(key))
    }

    fn help(&self) -> &'static [(&'static str, &'static str)] {
        KEYS
    }
}

/// For tests: an [`AppEvent`] carrying a runner update.
pub fn runner_event(u: RunnerUpdate) -> AppEvent {
    AppEvent::Runner(u)
}
