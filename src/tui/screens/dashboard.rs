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
use crate::store::{SessionKind, SessionStatus, User};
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
}

impl Today {
    pub fn mvc_done(&self) -> bool {
        self.mvc_missing.is_empty()
    }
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
            Ok((d, sessions))
        });
        match result {
            Ok((d, sessions)) => {
                let coll = |st: SessionStatus| {
                    sessions
                        .iter()
                        .filter(|s| s.kind == SessionKind::Collection && s.status == st)
                        .count()
                };
                self.today = Some(Today {
                    user: user.id.clone(),
                    date: date.to_string(),
                    donning_done: d.iter().any(|r| r.passed || r.override_reason.is_some()),
                    donnings: d.len(),
                    mvc_missing: mvc_missing(&user),
                    collections_completed: coll(SessionStatus::Completed),
                    collections_in_progress: coll(SessionStatus::InProgress),
                    mvc_sessions_today: sessions
                        .iter()
                        .filter(|s| s.kind == SessionKind::Mvc)
                        .count(),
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
        let next = if !t.donning_done {
            0
        } else if !t.mvc_done() {
            1
        } else {
            2
        };
        let item = |i: usize, done: bool, key: &str, text: String, detail: String| {
            let (mark, style) = if done {
                ("[x]", theme::good())
            } else if i == next {
                ("[>]", theme::key())
            } else {
                ("[ ]", theme::dim())
            };
            Line::from(vec![
                Span::styled(format!(" {mark} "), style),
                Span::styled(format!("{key} "), theme::key()),
                Span::raw(text),
                Span::styled(format!("  {detail}"), theme::dim()),
            ])
        };
        lines.push(item(
            0,
            t.donning_done,
            "o",
            "Donning".into(),
            if t.donning_done {
                "done: collection allowed".into()
            } else if t.donnings > 0 {
                format!("{} recorded, none allows collection", t.donnings)
            } else {
                "not done today".into()
            },
        ));
        lines.push(item(
            1,
            t.mvc_done(),
            "m",
            "MVC".into(),
            if t.mvc_done() {
                "references for every gesture".into()
            } else {
                format!("not done: {} missing", t.mvc_missing.len())
            },
        ));
        lines.push(item(
            2,
            false,
            "c",
            "Collection sessions".into(),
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
        lines.push(Line::from(vec![
            Span::styled(" [ ] ", theme::dim()),
            Span::styled("s ", theme::key()),
            Span::raw("Screening"),
            Span::styled("  every catalog gesture, both arms", theme::dim()),
        ]));
        lines.push(Line::from(vec![
            Span::styled(" [ ] ", theme::dim()),
            Span::styled("v ", theme::key()),
            Span::raw("Vocabulary"),
            Span::styled("  from screening data", theme::dim()),
        ]));
        lines.push(item(
            3,
            false,
            "t",
            "Training".into(),
            "per-arm CNNs from today's collections".into(),
        ));
        lines.push(item(
            4,
            false,
            "e",
            "Motion Test".into(),
            "online accuracy with the live decoder".into(),
        ));
        lines.push(item(
            5,
            false,
            "l",
            "Live control".into(),
            "a task with the robot, driven by the scripted pilot".into(),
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
