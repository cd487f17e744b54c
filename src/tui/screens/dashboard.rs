//! Today's dashboard for the selected user: what is done and what comes next — donning, MVC,
//! collection sessions — with keys to start each step, and the task picker that starts a live
//! control trial.

use crossterm::event::{KeyCode, KeyEvent};
use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph, Wrap};

use crate::gesture::Gesture;
use crate::robot::tasks::TaskId;
use crate::signal::Arm;
use crate::store::{ModelRecord, SessionId, SessionKind, SessionStatus, User};
use crate::tui::app::Message;
use crate::tui::calib::Ctx;
use crate::tui::screens::{Nav, Screen, ScreenId, SessionKindChoice};
use crate::tui::theme;
use crate::tui::widgets::TaskPicker;

const KEYS: &[(&str, &str)] = &[
    ("o", "donning checklist and contact check"),
    ("m", "MVC session"),
    ("c", "collection session (daily calibration)"),
    (
        "v",
        "vocabulary: choose each arm's gestures from screening data",
    ),
    ("t", "train today's models"),
    ("e", "Motion Test: online accuracy with the live decoder"),
    (
        "l",
        "live control: choose a task (↑/↓, Enter starts it with the scripted pilot, Esc closes)",
    ),
    (
        "r",
        "review: accuracy per day, confusion, task times, autonomy, Motion Tests, SUS/TLX",
    ),
    ("u", "choose another user"),
    ("Esc", "back to the monitor"),
];

/// Today's state of the selected user.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Today {
    pub user: String,
    pub date: String,
    /// A donning today allows collection.
    pub donning_done: bool,
    /// Donnings recorded today.
    pub donnings: usize,
    /// `arm gesture` of every vocabulary gesture (rest excepted) without an MVC reference.
    pub mvc_missing: Vec<String>,
    pub collections_completed: usize,
    pub collections_in_progress: usize,
    pub mvc_sessions_today: usize,
    /// Screening sessions completed today.
    pub screenings_completed: usize,
    /// Vocabulary decisions recorded today.
    pub vocab_decisions: usize,
    /// Per arm in use, `(arm, trained today, today's newest model covers every collection
    /// completed today)`.
    pub models: Vec<(Arm, bool, bool)>,
    /// Motion Tests today, and the newest one's mean real-time accuracy (0–1).
    pub motion_tests: usize,
    pub motion_accuracy: Option<f64>,
    /// Task trials today, and how many were completed.
    pub task_trials: usize,
    pub tasks_completed: usize,
}

impl Today {
    pub fn mvc_done(&self) -> bool {
        self.mvc_missing.is_empty()
    }

    /// Every arm in use has a model trained today on all of today's completed collections.
    pub fn training_done(&self) -> bool {
        !self.models.is_empty() && self.models.iter().all(|(_, _, current)| *current)
    }

    /// The step the clinician should take next, as its checklist index: donning, MVC,
    /// collection, training, Motion Test, live control; `None` when every step is done.
    pub fn next_step(&self) -> Option<usize> {
        [
            self.donning_done,
            self.mvc_done(),
            self.collections_completed > 0,
            self.training_done(),
            self.motion_tests > 0,
            self.task_trials > 0,
        ]
        .iter()
        .position(|done| !done)
    }

    fn training_detail(&self) -> String {
        if self.models.is_empty() {
            return "no arm in use".into();
        }
        let arms = |want: fn(&(Arm, bool, bool)) -> bool| {
            self.models
                .iter()
                .filter(|m| want(m))
                .map(|(arm, _, _)| arm.name())
                .collect::<Vec<_>>()
                .join(", ")
        };
        if self.training_done() {
            return format!("{}: up to date with today's collections", arms(|_| true));
        }
        let mut parts = Vec::new();
        let untrained = arms(|m| !m.1);
        if !untrained.is_empty() {
            parts.push(format!("{untrained}: not trained today"));
        }
        let stale = arms(|m| m.1 && !m.2);
        if !stale.is_empty() {
            parts.push(format!("{stale}: older than a collection, t retrains"));
        }
        parts.join(" · ")
    }
}

/// Per arm, whether a model was trained for `date` and whether the newest such model was
/// trained on every collection session completed that day (a later session means the model
/// is stale and training should be run again).
pub fn model_state(
    arms: &[Arm],
    models: &[ModelRecord],
    completed_today: &[SessionId],
    date: chrono::NaiveDate,
) -> Vec<(Arm, bool, bool)> {
    arms.iter()
        .map(|&arm| {
            let newest = models
                .iter()
                .filter(|m| m.arm == arm && m.date == date)
                .max_by_key(|m| m.id);
            let current =
                newest.is_some_and(|m| completed_today.iter().all(|s| m.sessions.contains(s)));
            (arm, newest.is_some(), current)
        })
        .collect()
}

/// Gestures of `u`'s vocabulary (rest excepted) that have no MVC reference, as `arm gesture`.
pub fn mvc_missing(u: &User) -> Vec<String> {
    let mut out = Vec::new();
    for (arm, v) in &u.vocabulary {
        for g in v.iter().filter(|g| **g != Gesture::Rest) {
            let ok = u
                .mvc_reference_uv
                .get(arm)
                .is_some_and(|m| m.get(g).is_some_and(|r| *r > 0.0));
            if !ok {
                out.push(format!("{} {g}", arm.name()));
            }
        }
    }
    out
}

/// The dashboard.
#[derive(Debug, Default)]
pub struct DashboardScreen {
    today: Option<Today>,
    error: Option<String>,
    /// The task picker, open on this index of [`TaskId::ALL`].
    picker: Option<usize>,
    /// The picker's shared autonomy for the next trial.
    autonomy: crate::autonomy::Condition,
    /// The clinician chose it (`a`); until then it follows the user's profile.
    autonomy_chosen: bool,
}

impl DashboardScreen {
    /// Reloads today's state from the database.
    pub fn refresh(&mut self, ctx: &mut Ctx) {
        self.error = None;
        self.picker = None;
        self.today = None;
        if let Err(e) = ctx.reload_user() {
            self.error = Some(e);
            return;
        }
        let Some(user) = ctx.user.clone() else {
            self.error = Some("no user selected: u chooses one".into());
            return;
        };
        let date = ctx.setup.today;
        let result = ctx.store().and_then(|s| {
            let d = s
                .donnings(&user.id, Some(date))
                .map_err(|e| e.to_string())?;
            let sessions = s
                .sessions(&user.id, Some(date))
                .map_err(|e| e.to_string())?;
            let models = s.models(&user.id, None).map_err(|e| e.to_string())?;
            let tests = s
                .motion_tests(&user.id, Some(date))
                .map_err(|e| e.to_string())?;
            let trials = s
                .task_trials(&user.id, Some(date))
                .map_err(|e| e.to_string())?;
            let decisions = s
                .vocab_decisions(&user.id, Some(date))
                .map_err(|e| e.to_string())?;
            Ok((d, sessions, models, tests, trials, decisions.len()))
        });
        match result {
            Ok((d, sessions, models, tests, trials, vocab_decisions)) => {
                use {SessionKind as K, SessionStatus as S};
                let of = |k: K, st: S| {
                    sessions
                        .iter()
                        .filter(move |s| s.kind == k && s.status == st)
                };
                let collected: Vec<SessionId> = of(K::Collection, S::Completed)
                    .chain(of(K::TargetedRecollection, S::Completed))
                    .map(|s| s.id)
                    .collect();
                self.today = Some(Today {
                    user: user.id.clone(),
                    date: date.to_string(),
                    donning_done: d.iter().any(|r| r.passed || r.override_reason.is_some()),
                    donnings: d.len(),
                    mvc_missing: mvc_missing(&user),
                    collections_completed: of(K::Collection, S::Completed).count(),
                    collections_in_progress: of(K::Collection, S::InProgress).count(),
                    mvc_sessions_today: sessions.iter().filter(|s| s.kind == K::Mvc).count(),
                    screenings_completed: of(K::Screening, S::Completed).count(),
                    vocab_decisions,
                    models: model_state(&user.arms, &models, &collected, date),
                    motion_tests: tests.len(),
                    motion_accuracy: tests.last().map(|t| t.totals.mean_realtime_accuracy),
                    task_trials: trials.len(),
                    tasks_completed: trials.iter().filter(|t| t.completed).count(),
                });
            }
            Err(e) => self.error = Some(e),
        }
    }

    pub fn today(&self) -> Option<&Today> {
        self.today.as_ref()
    }

    /// The task picker's selection, when it is open.
    pub fn picker(&self) -> Option<TaskId> {
        self.picker.map(|i| TaskId::ALL[i])
    }

    fn picker_key(&mut self, i: usize, key: KeyEvent) -> Nav {
        let n = TaskId::ALL.len();
        match key.code {
            KeyCode::Up | KeyCode::Char('k') => self.picker = Some((i + n - 1) % n),
            KeyCode::Down | KeyCode::Char('j') => self.picker = Some((i + 1) % n),
            KeyCode::Char('a') => {
                let all = crate::autonomy::Condition::ALL;
                let k = all.iter().position(|c| *c == self.autonomy).unwrap_or(0);
                self.autonomy = all[(k + 1) % all.len()];
                self.autonomy_chosen = true;
            }
            KeyCode::Enter => {
                self.picker = None;
                return Nav::Live(TaskId::ALL[i], self.autonomy);
            }
            KeyCode::Esc => self.picker = None,
            _ => {}
        }
        Nav::Stay
    }

    pub fn handle_key(&mut self, key: KeyEvent, ctx: &mut Ctx) -> Nav {
        if let Some(i) = self.picker {
            return self.picker_key(i, key);
        }
        match key.code {
            KeyCode::Char('o') if self.today.is_some() => Nav::Go(ScreenId::Donning),
            KeyCode::Char('m') if self.today.is_some() => Nav::Session(SessionKindChoice::Mvc),
            KeyCode::Char('c') if self.today.is_some() => {
                Nav::Session(SessionKindChoice::Collection)
            }
            KeyCode::Char('s') if self.today.is_some() => {
                Nav::Session(SessionKindChoice::Screening)
            }
            KeyCode::Char('v') if self.today.is_some() => Nav::Go(ScreenId::Vocabulary),
            KeyCode::Char('t') if self.today.is_some() => Nav::Go(ScreenId::Training),
            KeyCode::Char('e') if self.today.is_some() => Nav::Go(ScreenId::MotionTest),
            KeyCode::Char('l') if self.today.is_some() => {
                self.picker = Some(0);
                if !self.autonomy_chosen {
                    let auto = ctx.user.as_ref().is_some_and(|u| u.auto_mode_switching);
                    self.autonomy = if auto {
                        crate::autonomy::Condition::AutoMode
                    } else {
                        crate::autonomy::Condition::Teleop
                    };
                }
                Nav::Stay
            }
            KeyCode::Char('r') if self.today.is_some() => Nav::Go(ScreenId::Review),
            KeyCode::Char('u') => Nav::Go(ScreenId::Users),
            KeyCode::Esc => Nav::Go(ScreenId::Monitor),
            _ => Nav::Stay,
        }
    }

    fn lines(&self) -> Vec<Line<'static>> {
        let mut lines = Vec::new();
        if let Some(e) = &self.error {
            lines.push(Line::styled(e.clone(), theme::bad()));
        }
        let Some(t) = &self.today else {
            lines.push(Line::styled("u chooses a user · Esc monitor", theme::dim()));
            return lines;
        };
        lines.push(Line::from(vec![
            Span::styled(format!("{}  ", t.user), theme::title()),
            Span::raw(format!("today {}", t.date)),
        ]));
        lines.push(Line::raw(""));
        let next = t.next_step();
        // `step` is the checklist index, or `None` for an occasional step that is never "next".
        let item = |step: Option<usize>, done: bool, key: &str, text: &str, detail: String| {
            let (mark, style) = if done {
                ("[x]", theme::good())
            } else if step.is_some() && step == next {
                ("[>]", theme::key())
            } else {
                ("[ ]", theme::dim())
            };
            Line::from(vec![
                Span::styled(format!(" {mark} "), style),
                Span::styled(format!("{key} "), theme::key()),
                Span::raw(text.to_string()),
                Span::styled(format!("  {detail}"), theme::dim()),
            ])
        };
        lines.push(item(
            Some(0),
            t.donning_done,
            "o",
            "Donning",
            if t.donning_done {
                "done: collection allowed".into()
            } else if t.donnings > 0 {
                format!("{} recorded, none allows collection", t.donnings)
            } else {
                "not done today".into()
            },
        ));
        lines.push(item(
            Some(1),
            t.mvc_done(),
            "m",
            "MVC",
            if t.mvc_done() {
                "references for every gesture".into()
            } else {
                format!("not done: {} missing", t.mvc_missing.len())
            },
        ));
        lines.push(item(
            Some(2),
            t.collections_completed > 0,
            "c",
            "Collection sessions",
            format!(
                "{} completed today{}",
                t.collections_completed,
                if t.collections_in_progress > 0 {
                    format!(", {} in progress (c resumes)", t.collections_in_progress)
                } else {
                    String::new()
                }
            ),
        ));
        lines.push(item(
            None,
            t.screenings_completed > 0,
            "s",
            "Screening",
            if t.screenings_completed > 0 {
                format!("{} completed today", t.screenings_completed)
            } else {
                "every catalog gesture, to choose a vocabulary".into()
            },
        ));
        lines.push(item(
            None,
            t.vocab_decisions > 0,
            "v",
            "Vocabulary",
            if t.vocab_decisions > 0 {
                format!("{} decision(s) recorded today", t.vocab_decisions)
            } else {
                "from screening data".into()
            },
        ));
        lines.push(item(
            Some(3),
            t.training_done(),
            "t",
            "Training",
            t.training_detail(),
        ));
        lines.push(item(
            Some(4),
            t.motion_tests > 0,
            "e",
            "Motion Test",
            match t.motion_accuracy {
                Some(a) => format!(
                    "{} today, the latest {:.0} % real-time accuracy",
                    t.motion_tests,
                    a * 100.0
                ),
                None => "online accuracy with the live decoder".into(),
            },
        ));
        lines.push(item(
            Some(5),
            t.task_trials > 0,
            "l",
            "Live control",
            if t.task_trials > 0 {
                format!(
                    "{} task trial(s) today, {} completed",
                    t.task_trials, t.tasks_completed
                )
            } else {
                "a task with the robot, driven by the scripted pilot".into()
            },
        ));
        lines.push(Line::raw(""));
        lines.push(Line::styled(
            "o donning · m MVC · c collection · s screening · v vocabulary · t training · e Motion Test · l live · r review · u users · Esc · ? help",
            theme::dim(),
        ));
        lines
    }
}

impl Screen for DashboardScreen {
    fn title(&self) -> &'static str {
        "Today"
    }

    fn draw(&self, frame: &mut Frame, area: Rect) {
        let block = Block::bordered().title(Line::styled(" Today ", theme::title()));
        let inner = block.inner(area);
        frame.render_widget(block, area);
        frame.render_widget(
            Paragraph::new(self.lines()).wrap(Wrap { trim: false }),
            inner,
        );
        if let Some(selected) = self.picker {
            frame.render_widget(
                TaskPicker {
                    selected,
                    autonomy: self.autonomy,
                },
                inner,
            );
        }
    }

    fn on_key(&self, key: KeyEvent) -> Option<Message> {
        Some(Message::Screen(key))
    }

    fn help(&self) -> &'static [(&'static str, &'static str)] {
        KEYS
    }
}
