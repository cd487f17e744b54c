//! The Motion Test screen: the cued gesture with its pictogram, each arm's live decision and
//! smoothed probabilities, the motion's progress (correct decisions / 20, time left), and the
//! results table when the test is done. The test runs on a [`MotionRunner`] thread; the screen
//! only reads its updates from the app's channel and never waits on it.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use crossterm::event::{KeyCode, KeyEvent};
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph, Wrap};

use crate::clock::{Clock, ScaledClock, SystemClock};
use crate::control::{ContactGate, ContactReference};
use crate::gesture::Gesture;
use crate::learn::motion_test::{
    MotionEvent, MotionItem, MotionPhase, MotionTestConfig, RESTING_ARM_PASS, Tally,
    describe_contact_rest, describe_resting,
};
use crate::learn::{ClassifierChoice, build_classifiers};
use crate::profile::Catalog;
use crate::protocol::motion_runner::{
    ArmLive, MotionCommand, MotionRunner, MotionSetup, MotionUpdate,
};
use crate::signal::SignalSource;
use crate::signal::acquisition::AcquisitionConfig;
use crate::signal::prefetch::Prefetched;
use crate::store::{GestureMotionResult, MotionTestRecord};
use crate::study::FollowerConfig;
use crate::tui::app::Message;
use crate::tui::calib::Ctx;
use crate::tui::screens::{Nav, Screen, ScreenId};
use crate::tui::theme;

const KEYS: &[(&str, &str)] = &[(
    "Esc",
    "cancel the test (nothing is stored); after the end: back to today's dashboard",
)];

/// What the screen is doing.
#[derive(Debug, Clone, PartialEq)]
pub enum Stage {
    Starting,
    Running,
    /// Finished and stored.
    Ended(Box<MotionTestRecord>),
    /// Cancelled by the clinician (nothing stored).
    Cancelled,
    Failed(String),
}

/// The Motion Test screen.
pub struct MotionTestScreen {
    catalog: Catalog,
    stage: Stage,
    items: Vec<MotionItem>,
    config: MotionTestConfig,
    current: Option<(usize, MotionItem)>,
    phase: MotionPhase,
    tally: Tally,
    arms: Vec<ArmLive>,
    /// What the test's contact gate compares with (from the runner's start).
    contact_reference: Option<ContactReference>,
    now_ms: f64,
    results: Vec<GestureMotionResult>,
    runner: Option<MotionRunner>,
    active: Arc<AtomicBool>,
}

impl std::fmt::Debug for MotionTestScreen {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MotionTestScreen")
            .field("stage", &self.stage)
            .field("running", &self.runner.is_some())
            .finish_non_exhaustive()
    }
}

impl Default for MotionTestScreen {
    fn default() -> Self {
        MotionTestScreen {
            catalog: Catalog::builtin(),
            stage: Stage::Starting,
            items: Vec::new(),
            config: MotionTestConfig::default(),
            current: None,
            phase: MotionPhase::Ready,
            tally: Tally::default(),
            arms: Vec::new(),
            contact_reference: None,
            now_ms: 0.0,
            results: Vec::new(),
            runner: None,
            active: Arc::new(AtomicBool::new(false)),
        }
    }
}

impl MotionTestScreen {
    /// Starts a test of the selected user with each arm's active CNN, or — before any model is
    /// trained — the centroid baseline fitted on today's data (the screen says which).
    pub fn enter(&mut self, ctx: &mut Ctx) {
        self.leave(ctx);
        *self = MotionTestScreen::default();
        if let Err(e) = self.try_start(ctx) {
            self.stage = Stage::Failed(e);
        }
    }

    fn try_start(&mut self, ctx: &mut Ctx) -> Result<(), String> {
        let user = ctx.user.as_ref().ok_or("no user selected")?.id.clone();
        let store = ctx.store()?;
        let classifiers =
            match build_classifiers(ClassifierChoice::Cnn, &store, &user, ctx.setup.today) {
                Ok(c) => c,
                Err(crate::learn::classifier_choice::BuildError::NoModel { .. }) => {
                    build_classifiers(ClassifierChoice::Centroid, &store, &user, ctx.setup.today)
                        .map_err(|e| e.to_string())?
                }
                Err(e) => return Err(e.to_string()),
            };
        let tx = ctx
            .tx
            .clone()
            .ok_or("no live stream in this mode: the test cannot start")?;
        let spec = ctx
            .setup
            .source
            .clone()
            .ok_or("no signal source: the test cannot start")?;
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
        let mut sink = crate::tui::event::motion_sink(tx);
        let runner = MotionRunner::start(
            MotionSetup {
                store,
                user,
                date: ctx.setup.today,
                source,
                sim,
                clock,
                acquisition,
                classifiers,
                config: MotionTestConfig::default(),
            },
            // a left test's late updates are dropped, not shown on the next one
            move |u| !flag.load(Ordering::SeqCst) || sink(u),
        )
        .map_err(|e| e.to_string())?;
        self.active = active;
        self.runner = Some(runner);
        Ok(())
    }

    /// Leaving the screen cancels a running test (its thread is joined when the app closes).
    pub fn leave(&mut self, ctx: &mut Ctx) {
        self.active.store(false, Ordering::SeqCst);
        if let Some(r) = self.runner.take() {
            r.send(MotionCommand::Cancel);
            ctx.retired_motion.push(r);
        }
    }

    pub fn stage(&self) -> &Stage {
        &self.stage
    }

    pub fn results(&self) -> &[GestureMotionResult] {
        &self.results
    }

    /// An update of the runner.
    pub fn on_update(&mut self, u: MotionUpdate) {
        match u {
            MotionUpdate::Started {
                items,
                config,
                contact_reference,
                ..
            } => {
                self.items = items;
                self.config = config;
                self.contact_reference = Some(contact_reference);
                self.stage = Stage::Running;
            }
            MotionUpdate::Engine { event, now_ms } => {
                self.now_ms = self.now_ms.max(now_ms);
                match event {
                    MotionEvent::Prepare {
                        index,
                        item,
                        motion_at_ms,
                    } => {
                        self.current = Some((index, item));
                        self.phase = MotionPhase::Prepare {
                            index,
                            until_ms: motion_at_ms,
                        };
                        self.tally = Tally::default();
                    }
                    MotionEvent::MotionStarted {
                        index,
                        item,
                        at_ms,
                        until_ms,
                    } => {
                        self.current = Some((index, item));
                        self.phase = MotionPhase::Motion {
                            index,
                            started_ms: at_ms,
                            until_ms,
                        };
                    }
                    MotionEvent::GestureDone { result, .. } => self.results.push(result),
                    MotionEvent::Finished { .. } => self.phase = MotionPhase::Finished,
                    MotionEvent::Cancelled => self.phase = MotionPhase::Cancelled,
                }
            }
            MotionUpdate::Live {
                now_ms,
                arms,
                phase,
                tally,
            } => {
                self.now_ms = now_ms;
                self.arms = arms;
                self.phase = phase;
                self.tally = tally;
                if self.stage == Stage::Starting {
                    self.stage = Stage::Running;
                }
            }
            MotionUpdate::Ended { record } => {
                self.runner = None;
                self.results = record.results.clone();
                self.stage = Stage::Ended(Box::new(record));
            }
            MotionUpdate::Cancelled { results } => {
                self.runner = None;
                self.results = results;
                self.stage = Stage::Cancelled;
            }
            MotionUpdate::Failed(e) => {
                self.runner = None;
                self.stage = Stage::Failed(e);
            }
        }
    }

    pub fn handle_key(&mut self, key: KeyEvent, ctx: &mut Ctx) -> Nav {
        match key.code {
            KeyCode::Esc if matches!(self.stage, Stage::Running | Stage::Starting) => {
                match &self.runner {
                    Some(r) => r.send(MotionCommand::Cancel),
                    None => self.stage = Stage::Cancelled,
                }
                Nav::Stay
            }
            KeyCode::Esc => {
                self.leave(ctx);
                Nav::Go(ScreenId::Dashboard)
            }
            _ => Nav::Stay,
        }
    }

    fn cue_lines(&self) -> Vec<Line<'static>> {
        let mut lines = Vec::new();
        let Some((index, item)) = self.current else {
            lines.push(Line::styled("starting the live decoder…", theme::dim()));
            return lines;
        };
        let of = format!("{}/{}", index + 1, self.items.len().max(index + 1));
        let e = self.catalog.entry(item.gesture);
        match self.phase {
            MotionPhase::Prepare { until_ms, .. } => {
                lines.push(Line::from(vec![
                    Span::styled("Relax", theme::title()),
                    Span::raw(format!(
                        "  next: {} ({} arm) in {:.1} s  [{of}]",
                        item.gesture,
                        item.arm.name(),
                        ((until_ms - self.now_ms) / 1000.0).max(0.0)
                    )),
                ]));
            }
            MotionPhase::Motion { until_ms, .. } => {
                lines.push(Line::from(vec![
                    Span::styled(
                        format!("{} now", item.gesture.name().to_uppercase()),
                        theme::title(),
                    ),
                    Span::raw(format!("  {} arm  [{of}]", item.arm.name())),
                ]));
                lines.push(Line::from(vec![
                    Span::styled(
                        format!(
                            "correct {} / {}",
                            self.tally.correct, self.config.correct_to_complete
                        ),
                        theme::key(),
                    ),
                    Span::raw(format!(
                        "   time left {:.1} s",
                        ((until_ms - self.now_ms) / 1000.0).max(0.0)
                    )),
                ]));
            }
            _ => {}
        }
        for l in e.pictogram.trim_end_matches('\n').lines() {
            lines.push(Line::raw(l.to_string()));
        }
        lines.push(Line::styled(e.instruction.clone(), theme::dim()));
        lines
    }

    fn arm_lines(&self) -> Vec<Line<'static>> {
        let mut lines = Vec::new();
        for a in &self.arms {
            let tested = self.current.is_some_and(|(_, i)| i.arm == a.arm);
            // live updates follow the start, which named the gate's reference
            let (bad, advice) = self
                .contact_reference
                .map_or(("bad", "check the sleeve"), |r| {
                    (r.bad_electrodes(), r.advice(1))
                });
            lines.push(Line::from(vec![
                Span::styled(format!("{:<5} ", a.arm.name()), theme::title()),
                Span::styled(
                    a.decision.name().to_string(),
                    if a.decision == Gesture::Rest {
                        theme::dim()
                    } else {
                        theme::good()
                    },
                ),
                Span::styled(
                    if tested { "  (tested)" } else { "  (rests)" },
                    theme::dim(),
                ),
            ]));
            if ContactGate::over_limit(a.new_bad) {
                // the decision is Rest because of the sleeve, not the participant
                lines.push(Line::styled(
                    format!("  held at rest: {} electrodes {bad} ({advice})", a.new_bad),
                    theme::warn(),
                ));
            }
            for (g, p) in a.classes.iter().zip(&a.smoothed) {
                let n = (p.clamp(0.0, 1.0) * 20.0).round() as usize;
                lines.push(Line::from(vec![
                    Span::raw(format!("  {:<16}", g.name())),
                    Span::styled("█".repeat(n), theme::bar_fill()),
                    Span::styled("░".repeat(20 - n), theme::bar_empty()),
                    Span::raw(format!(" {p:.2}")),
                ]));
            }
        }
        lines
    }

    fn result_lines(&self) -> Vec<Line<'static>> {
        let secs = |v: Option<f64>| v.map_or("-".to_string(), |ms| format!("{:.2}s", ms / 1000.0));
        let mut lines = vec![Line::styled(
            format!(
                "{:<5} {:<16} {:>8} {:>8} {:>5} {:>7}",
                "arm", "gesture", "select", "complete", "done", "acc"
            ),
            theme::title(),
        )];
        for r in &self.results {
            lines.push(Line::raw(format!(
                "{:<5} {:<16} {:>8} {:>8} {:>5} {:>6.1}%",
                r.arm.name(),
                r.gesture.name(),
                secs(r.selection_time_ms),
                secs(r.completion_time_ms),
                if r.completed { "yes" } else { "no" },
                100.0 * r.realtime_accuracy
            )));
        }
        if let Stage::Ended(rec) = &self.stage {
            let t = &rec.totals;
            lines.push(Line::styled(
                format!(
                    "totals: {}/{} completed, mean completion {}, mean accuracy {:.1}%",
                    t.completed,
                    t.tested,
                    secs(t.mean_completion_time_ms),
                    100.0 * t.mean_realtime_accuracy
                ),
                theme::good(),
            ));
            let resting = rec.resting_accuracy();
            if let Some(line) = describe_resting(&resting) {
                let style = if resting.values().any(|a| *a < RESTING_ARM_PASS) {
                    theme::bad()
                } else {
                    theme::good()
                };
                lines.push(Line::styled(line, style));
            }
            let described = rec.contact_rest.as_ref();
            let reference = self.contact_reference;
            if let Some(line) = described.and_then(|c| describe_contact_rest(c, reference)) {
                lines.push(Line::styled(line, theme::warn()));
            }
        }
        lines
    }
}

impl Screen for MotionTestScreen {
    fn title(&self) -> &'static str {
        "Motion Test"
    }

    fn draw(&self, frame: &mut Frame, area: Rect) {
        let block = Block::bordered().title(Line::styled(" Motion Test ", theme::title()));
        let inner = block.inner(area);
        frame.render_widget(block, area);
        let [body, footer] =
            Layout::vertical([Constraint::Fill(1), Constraint::Length(1)]).areas(inner);
        let (status, hint) = match &self.stage {
            Stage::Starting | Stage::Running => (None, "Esc cancel (nothing stored) · ? help"),
            Stage::Ended(_) => (
                Some(Line::styled(
                    "done: results stored for today",
                    theme::good(),
                )),
                "Esc today's dashboard · ? help",
            ),
            Stage::Cancelled => (
                Some(Line::styled("cancelled: nothing stored", theme::warn())),
                "Esc today's dashboard · ? help",
            ),
            Stage::Failed(e) => (
                Some(Line::styled(e.clone(), theme::bad())),
                "Esc today's dashboard · ? help",
            ),
        };
        frame.render_widget(Paragraph::new(Line::styled(hint, theme::dim())), footer);
        let done = matches!(self.stage, Stage::Ended(_) | Stage::Cancelled);
        let [left, right] =
            Layout::horizontal([Constraint::Percentage(50), Constraint::Percentage(50)])
                .areas(body);
        let mut l = Vec::new();
        if let Some(s) = status {
            l.push(s);
        }
        if done || matches!(self.stage, Stage::Failed(_)) {
            l.extend(self.result_lines());
            frame.render_widget(Paragraph::new(l).wrap(Wrap { trim: false }), body);
            return;
        }
        l.extend(self.cue_lines());
        frame.render_widget(Paragraph::new(l).wrap(Wrap { trim: false }), left);
        let mut r = self.arm_lines();
        if !self.results.is_empty() {
            r.push(Line::raw(""));
            r.extend(self.result_lines());
        }
        frame.render_widget(Paragraph::new(r).wrap(Wrap { trim: false }), right);
    }

    fn on_key(&self, key: KeyEvent) -> Option<Message> {
        Some(Message::Screen(key))
    }

    fn help(&self) -> &'static [(&'static str, &'static str)] {
        KEYS
    }
}
