//! Training: the day's per-arm CNNs trained on a background thread, with a progress bar (epoch,
//! batch, loss, ETA), the loss per epoch, then held-out accuracy and the confusion matrix per
//! arm — and the clinician's choice to accept the new models or keep the previous ones.
//!
//! The job stores its models without activating them; accepting activates them. Leaving the
//! screen while training cancels the job (nothing half-trained is stored).

use crossterm::event::{KeyCode, KeyEvent};
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::Style;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Gauge, Paragraph, Wrap};

use crate::learn::dataset::is_training_session;
use crate::learn::job::{ArmReport, JobEvent, TrainRequest, TrainingJob};
use crate::learn::training::{FINE_TUNE_EPOCHS, TrainConfig, TrainEvent, TrainProgress};
use crate::signal::Arm;
use crate::store::TrainingScope;
use crate::tui::app::Message;
use crate::tui::calib::Ctx;
use crate::tui::event::AppEvent;
use crate::tui::screens::{Nav, Screen, ScreenId};
use crate::tui::theme;

const KEYS: &[(&str, &str)] = &[
    ("Enter", "train today's models (both arms)"),
    ("c", "with today's and earlier days' data (cumulative)"),
    (
        "f",
        "fine-tune the active models, 1 epoch (after a targeted re-collection)",
    ),
    ("x", "cancel training"),
    ("a", "accept the new models (they decode from now on)"),
    ("k", "keep the previous models"),
    ("Esc", "back to the dashboard (cancels training)"),
];

/// One epoch's losses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpochLoss {
    pub arm: Arm,
    pub epoch: u32,
    pub train: f32,
    pub val: f32,
}

/// Where the screen stands.
#[derive(Debug, Clone, PartialEq)]
pub enum Phase {
    /// Nothing started; `Enter` trains.
    Ready,
    Running,
    /// Models stored, waiting for accept / keep.
    Done,
    Accepted,
    Kept,
    Failed(String),
}

/// The training screen.
#[derive(Debug)]
pub struct TrainingScreen {
    phase: Phase,
    job: Option<TrainingJob>,
    progress: Option<TrainProgress>,
    epochs: Vec<EpochLoss>,
    stored: Vec<ArmReport>,
    note: Option<String>,
    scope: TrainingScope,
    /// Fine-tune the active models for one epoch instead of training from scratch.
    fine_tune: bool,
}

impl Default for TrainingScreen {
    fn default() -> Self {
        TrainingScreen {
            phase: Phase::Ready,
            job: None,
            progress: None,
            epochs: Vec::new(),
            stored: Vec::new(),
            note: None,
            scope: TrainingScope::Today,
            fine_tune: false,
        }
    }
}

impl TrainingScreen {
    pub fn phase(&self) -> &Phase {
        &self.phase
    }

    pub fn progress(&self) -> Option<&TrainProgress> {
        self.progress.as_ref()
    }

    pub fn stored(&self) -> &[ArmReport] {
        &self.stored
    }

    /// Entering: ready to train, showing what the day has.
    pub fn enter(&mut self, ctx: &mut Ctx) {
        if self.phase == Phase::Running {
            return;
        }
        *self = TrainingScreen::default();
        self.note = Some(match day_summary(ctx) {
            Ok(s) => s,
            Err(e) => e,
        });
    }

    /// Leaving: a running job is cancelled.
    pub fn leave(&mut self) {
        if let Some(job) = self.job.take() {
            job.cancel();
        }
        if self.phase == Phase::Running {
            self.phase = Phase::Failed("training cancelled".into());
        }
    }

    fn start(&mut self, ctx: &mut Ctx) {
        let result = (|| -> Result<TrainingJob, String> {
            let user = ctx.user.as_ref().ok_or("no user selected")?.id.clone();
            let tx = ctx
                .tx
                .clone()
                .ok_or("no event channel: training cannot report")?;
            let store = ctx.store()?;
            let req = TrainRequest {
                user,
                date: ctx.setup.today,
                scopes: vec![self.scope],
                arms: Vec::new(),
                config: TrainConfig {
                    epochs: if self.fine_tune {
                        FINE_TUNE_EPOCHS
                    } else {
                        TrainConfig::default().epochs
                    },
                    ..TrainConfig::default()
                },
                activate: false,
                warm_start: self.fine_tune,
            };
            TrainingJob::spawn(store, req, move |e| {
                let ev = AppEvent::Training(e);
                // Per-batch progress may be dropped when the UI is behind; outcomes never are.
                if matches!(
                    ev,
                    AppEvent::Training(JobEvent::Train(TrainEvent::Progress(_)))
                ) {
                    let _ = tx.try_send(ev);
                } else {
                    let _ = tx.send(ev);
                }
            })
            .map_err(|e| format!("cannot start the training thread: {e}"))
        })();
        match result {
            Ok(job) => {
                self.job = Some(job);
                self.phase = Phase::Running;
                self.progress = None;
                self.epochs.clear();
                self.stored.clear();
            }
            Err(e) => self.phase = Phase::Failed(e),
        }
    }

    /// A message from the training thread.
    pub fn on_event(&mut self, e: JobEvent) {
        match e {
            JobEvent::Train(TrainEvent::Progress(p)) => self.progress = Some(p),
            JobEvent::Train(TrainEvent::EpochDone {
                arm,
                epoch,
                train_loss,
                val_loss,
            }) => self.epochs.push(EpochLoss {
                arm,
                epoch,
                train: train_loss,
                val: val_loss,
            }),
            JobEvent::Train(TrainEvent::ArmStarted { .. }) => {}
            JobEvent::Stored(r) => self.stored.push(r),
            JobEvent::Finished(r) => {
                self.job = None;
                self.phase = match r {
                    Ok(_) => Phase::Done,
                    Err(e) => Phase::Failed(e),
                };
            }
        }
    }

    pub fn handle_key(&mut self, key: KeyEvent, ctx: &mut Ctx) -> Nav {
        match (key.code, &self.phase) {
            (KeyCode::Esc, _) => {
                self.leave();
                return Nav::Go(ScreenId::Dashboard);
            }
            (KeyCode::Char('x'), Phase::Running) => self.leave(),
            (KeyCode::Enter, p) if *p != Phase::Running && *p != Phase::Done => {
                (self.scope, self.fine_tune) = (TrainingScope::Today, false);
                self.start(ctx);
            }
            (KeyCode::Char('c'), p) if *p != Phase::Running && *p != Phase::Done => {
                (self.scope, self.fine_tune) = (TrainingScope::Cumulative, false);
                self.start(ctx);
            }
            (KeyCode::Char('f'), p) if *p != Phase::Running && *p != Phase::Done => {
                (self.scope, self.fine_tune) = (TrainingScope::Today, true);
                self.start(ctx);
            }
            (KeyCode::Char('a'), Phase::Done) => self.accept(ctx),
            (KeyCode::Char('k'), Phase::Done) => self.phase = Phase::Kept,
            _ => {}
        }
        Nav::Stay
    }

    fn accept(&mut self, ctx: &mut Ctx) {
        let Some(user) = ctx.user.as_ref().map(|u| u.id.clone()) else {
            self.phase = Phase::Failed("no user selected".into());
            return;
        };
        let today = ctx.setup.today;
        let result = ctx.store().and_then(|s| {
            for r in &self.stored {
                s.set_active_model(&user, r.arm, r.model_id, today, None)
                    .map_err(|e| e.to_string())?;
            }
            Ok(())
        });
        self.phase = match result {
            Ok(()) => {
                let _ = ctx.reload_user();
                Phase::Accepted
            }
            Err(e) => Phase::Failed(e),
        };
    }

    fn status_lines(&self) -> Vec<Line<'static>> {
        let mut l = Vec::new();
        if let Some(n) = &self.note {
            l.push(Line::styled(n.clone(), theme::dim()));
        }
        let (text, style): (String, Style) = match &self.phase {
            Phase::Ready => (
                "Enter trains today's models · c with earlier days · f fine-tunes the active"
                    .into(),
                theme::key(),
            ),
            Phase::Running => ("training… x cancels".into(), theme::warn()),
            Phase::Done => (
                "a accepts the new models · k keeps the previous ones".into(),
                theme::key(),
            ),
            Phase::Accepted => (
                "new models accepted: they decode from now on".into(),
                theme::good(),
            ),
            Phase::Kept => (
                "previous models kept (the new ones are stored for later)".into(),
                theme::good(),
            ),
            Phase::Failed(e) => (e.clone(), theme::bad()),
        };
        l.push(Line::styled(text, style));
        for e in &self.epochs {
            l.push(Line::raw(format!(
                "{:<5} epoch {}: train loss {:.3}  validation loss {:.3}",
                e.arm.name(),
                e.epoch + 1,
                e.train,
                e.val
            )));
        }
        l
    }

    fn arm_lines(r: &ArmReport) -> Vec<Line<'static>> {
        let m = &r.metrics;
        let mut l = vec![Line::from(vec![
            Span::styled(format!("{} arm ", r.arm.name()), theme::title()),
            Span::raw(format!(
                "model {}: {:.1} % held-out",
                r.model_id,
                100.0 * m.test_accuracy,
            )),
        ])];
        l.push(Line::styled(
            format!(
                "{} held-out windows · best epoch {}",
                m.test_windows,
                m.best_epoch + 1
            ),
            theme::dim(),
        ));
        if let Some(id) = r.fine_tuned_from {
            l.push(Line::styled(
                format!("fine-tuned from model {id}"),
                theme::dim(),
            ));
        }
        let short = |g: &crate::gesture::Gesture| g.short_name();
        let mut head = format!("{:>8}", "");
        for g in &r.classes {
            head.push_str(&format!("{:>7}", short(g)));
        }
        l.push(Line::styled(head, theme::dim()));
        for (i, (g, row)) in r.classes.iter().zip(&m.confusion).enumerate() {
            let mut spans = vec![Span::styled(format!("{:>8}", short(g)), theme::dim())];
            for (j, v) in row.iter().enumerate() {
                let style = if i == j {
                    theme::good()
                } else if *v > 0 {
                    theme::bad()
                } else {
                    theme::dim()
                };
                spans.push(Span::styled(format!("{v:>7}"), style));
            }
            l.push(Line::from(spans));
        }
        l
    }
}

/// What the day has to train on, or why it cannot train.
fn day_summary(ctx: &mut Ctx) -> Result<String, String> {
    let user = ctx.user.as_ref().ok_or("no user selected: u chooses one")?;
    let id = user.id.clone();
    let store = ctx.store()?;
    let sessions = store
        .sessions(&id, Some(ctx.setup.today))
        .map_err(|e| e.to_string())?;
    let n = sessions
        .iter()
        .filter(|s| is_training_session(s.kind))
        .count();
    if n == 0 {
        return Err(format!(
            "{id} has no collection sessions on {}: collect first (dashboard c)",
            ctx.setup.today
        ));
    }
    Ok(format!(
        "{id}: {n} collection session(s) on {}",
        ctx.setup.today
    ))
}

impl Screen for TrainingScreen {
    fn title(&self) -> &'static str {
        "Training"
    }

    fn draw(&self, frame: &mut Frame, area: Rect) {
        let block = Block::bordered().title(Line::styled(" Training ", theme::title()));
        let inner = block.inner(area);
        frame.render_widget(block, area);
        let [bar, status, results] = Layout::vertical([
            Constraint::Length(1),
            Constraint::Length(2 + self.epochs.len().min(6) as u16),
            Constraint::Min(0),
        ])
        .areas(inner);
        let (ratio, label) = match &self.progress {
            Some(p) => (p.fraction().clamp(0.0, 1.0), p.to_string()),
            None => (0.0, "not started".into()),
        };
        frame.render_widget(
            Gauge::default()
                .gauge_style(theme::bar_fill())
                .ratio(ratio)
                .label(label),
            bar,
        );
        frame.render_widget(
            Paragraph::new(self.status_lines()).wrap(Wrap { trim: true }),
            status,
        );
        let cols =
            Layout::horizontal([Constraint::Ratio(1, 2), Constraint::Ratio(1, 2)]).split(results);
        for (r, area) in self.stored.iter().zip(cols.iter()) {
            frame.render_widget(Paragraph::new(Self::arm_lines(r)), *area);
        }
    }

    fn on_key(&self, key: KeyEvent) -> Option<Message> {
        Some(Message::Screen(key))
    }

    fn help(&self) -> &'static [(&'static str, &'static str)] {
        KEYS
    }
}
