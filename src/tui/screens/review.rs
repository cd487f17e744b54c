//! The clinician's review of the selected user's study days, in six tabs: held-out accuracy
//! per day and hand with the phase change marked, the day's confusion matrices, task times
//! with their trends, teleoperation vs shared autonomy, Motion Tests and recalibrations, and
//! the questionnaires. The [`Review`] is loaded once when the screen opens (a few fast prefix
//! scans); drawing only reads it.

use crossterm::event::{KeyCode, KeyEvent};
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::Style;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph, Tabs, Wrap};

use crate::review::Review;
use crate::review::report::{DayReview, Headline, ModelRow, phase_name};
use crate::review::text::{self, TextTable, mean_sd};
use crate::store::Phase;
use crate::tui::app::Message;
use crate::tui::calib::Ctx;
use crate::tui::screens::{Nav, Screen, ScreenId};
use crate::tui::theme;

const KEYS: &[(&str, &str)] = &[
    ("←/→, 1–6", "choose the tab"),
    ("↑/↓", "the day (accuracy, confusion tabs) or scroll"),
    ("r", "reload the records"),
    ("Esc", "back to today's dashboard"),
];

/// The tabs, in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Tab {
    #[default]
    Accuracy,
    Confusion,
    Tasks,
    Autonomy,
    Motion,
    Questionnaires,
}

impl Tab {
    pub const ALL: [Tab; 6] = [
        Tab::Accuracy,
        Tab::Confusion,
        Tab::Tasks,
        Tab::Autonomy,
        Tab::Motion,
        Tab::Questionnaires,
    ];

    fn title(self) -> &'static str {
        match self {
            Tab::Accuracy => "1 Accuracy",
            Tab::Confusion => "2 Confusion",
            Tab::Tasks => "3 Tasks",
            Tab::Autonomy => "4 Autonomy",
            Tab::Motion => "5 Motion",
            Tab::Questionnaires => "6 SUS/TLX",
        }
    }

    fn index(self) -> usize {
        Tab::ALL.iter().position(|t| *t == self).unwrap_or(0)
    }

    /// Tabs where ↑/↓ choose a day rather than scroll.
    fn picks_day(self) -> bool {
        matches!(self, Tab::Accuracy | Tab::Confusion)
    }
}

/// The review screen.
#[derive(Debug, Default)]
pub struct ReviewScreen {
    review: Option<Review>,
    error: Option<String>,
    tab: Tab,
    /// Position of the chosen day in `review.days`.
    day: usize,
    /// First line shown on the scrolling tabs.
    scroll: usize,
}

impl ReviewScreen {
    /// Opens on the accuracy tab and the latest day, the one the clinician most likely asks
    /// about.
    pub fn enter(&mut self, ctx: &mut Ctx) {
        self.tab = Tab::Accuracy;
        self.day = usize::MAX;
        self.load(ctx);
    }

    /// Loads the selected user's review; a missing user or day becomes the screen's message.
    fn load(&mut self, ctx: &mut Ctx) {
        self.review = None;
        self.error = None;
        self.scroll = 0;
        let Some(user) = ctx.user.as_ref().map(|u| u.id.clone()) else {
            self.day = 0;
            self.error = Some("no user selected: u on the dashboard chooses one".into());
            return;
        };
        match ctx
            .store()
            .and_then(|s| Review::load(&s, &user).map_err(|e| e.to_string()))
        {
            Ok(r) => {
                self.day = self.day.min(r.days.len().saturating_sub(1));
                self.review = Some(r);
            }
            Err(e) => {
                self.day = 0;
                self.error = Some(e);
            }
        }
    }

    pub fn review(&self) -> Option<&Review> {
        self.review.as_ref()
    }

    pub fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }

    pub fn tab(&self) -> Tab {
        self.tab
    }

    /// The chosen day.
    pub fn selected_day(&self) -> Option<&DayReview> {
        self.review.as_ref()?.days.get(self.day)
    }

    pub fn handle_key(&mut self, key: KeyEvent, ctx: &mut Ctx) -> Nav {
        let n_days = self.review.as_ref().map_or(0, |r| r.days.len());
        let set_tab = |s: &mut Self, t: Tab| {
            s.tab = t;
            s.scroll = 0;
        };
        match key.code {
            KeyCode::Esc => return Nav::Go(ScreenId::Dashboard),
            KeyCode::Char('r') => self.load(ctx),
            KeyCode::Left | KeyCode::Char('h') => {
                set_tab(self, Tab::ALL[(self.tab.index() + 5) % 6]);
            }
            KeyCode::Right | KeyCode::Char('l') | KeyCode::Tab => {
                set_tab(self, Tab::ALL[(self.tab.index() + 1) % 6]);
            }
            KeyCode::Char(c @ '1'..='6') => {
                set_tab(self, Tab::ALL[c as usize - '1' as usize]);
            }
            KeyCode::Up | KeyCode::Char('k') => {
                if self.tab.picks_day() {
                    self.day = self.day.saturating_sub(1);
                } else {
                    self.scroll = self.scroll.saturating_sub(1);
                }
            }
            KeyCode::Down | KeyCode::Char('j') => {
                if self.tab.picks_day() {
                    self.day = self.day.saturating_add(1).min(n_days.saturating_sub(1));
                } else {
                    self.scroll = self
                        .scroll
                        .saturating_add(1)
                        .min(self.body_lines().len().saturating_sub(1));
                }
            }
            _ => {}
        }
        Nav::Stay
    }

    /// The lines of a scrolling tab.
    fn body_lines(&self) -> Vec<Line<'static>> {
        let Some(r) = &self.review else {
            return Vec::new();
        };
        let tables: Vec<TextTable> = match self.tab {
            Tab::Accuracy | Tab::Confusion => return Vec::new(),
            Tab::Tasks => vec![text::trends(r), text::trials(r)],
            Tab::Autonomy => vec![text::autonomy(r)],
            Tab::Motion => vec![text::motion_tests(r), text::recalibrations(r)],
            Tab::Questionnaires => vec![text::survey_days(r), text::questionnaires(r)],
        };
        let mut out = Vec::new();
        for (i, t) in tables.iter().enumerate() {
            if i > 0 {
                out.push(Line::raw(""));
            }
            out.push(Line::styled(t.title.clone(), theme::title()));
            if t.rows.is_empty() {
                out.push(Line::styled("none recorded", theme::dim()));
                continue;
            }
            for (j, l) in t.lines().into_iter().enumerate() {
                out.push(if j == 0 {
                    Line::styled(l, theme::dim())
                } else {
                    Line::raw(l)
                });
            }
        }
        out
    }

    fn accuracy_lines(&self, r: &Review, area: Rect) -> Vec<Line<'static>> {
        let arms = &r.arms;
        // day, date and phase take 29 columns, the recalibrations 6; each arm a bar and its
        // value (8)
        let fixed = 35u16;
        let per_arm = (area.width.saturating_sub(fixed) / arms.len().max(1) as u16).max(8);
        let bar_w = per_arm.saturating_sub(8) as usize;
        let mut lines = Vec::new();
        let mut head = format!("{:>3} {:<11} {:<12} ", "day", "date", "phase");
        for a in arms {
            head.push_str(&format!(
                "{:<w$}",
                format!("{} hand %", a.name()),
                w = per_arm as usize
            ));
        }
        head.push_str("recal.");
        lines.push(Line::styled(head.trim_end().to_string(), theme::dim()));
        let boundary = r.phase_boundary();
        let mut rows: Vec<Line<'static>> = Vec::new();
        let mut selected_row = 0;
        for (i, d) in r.days.iter().enumerate() {
            if Some(d.index) == boundary {
                rows.push(Line::styled(
                    format!("── standardized phase from day {} ──", d.index),
                    theme::warn(),
                ));
            }
            let sel = i == self.day;
            if sel {
                selected_row = rows.len();
            }
            let base = if sel { theme::key() } else { Style::new() };
            let mut spans = vec![Span::styled(
                format!("{:>3} {:<11} {:<12} ", d.index, d.date, phase_name(d.phase)),
                base,
            )];
            for &a in arms {
                let acc = d.arm(a).and_then(|x| x.test_accuracy_pct);
                let filled = acc.map_or(0, |v| ((v / 100.0) * bar_w as f64).round() as usize);
                let style = match acc {
                    Some(v) if v >= 90.0 => theme::good(),
                    Some(v) if v >= 75.0 => theme::warn(),
                    Some(_) => theme::bad(),
                    None => theme::dim(),
                };
                spans.push(Span::styled("█".repeat(filled.min(bar_w)), style));
                spans.push(Span::styled(
                    "·".repeat(bar_w - filled.min(bar_w)),
                    theme::bar_empty(),
                ));
                spans.push(Span::styled(
                    format!(" {:>5}  ", crate::review::report::dash(acc, 1)),
                    base,
                ));
            }
            spans.push(Span::styled(format!("{:>5}", d.recalibrations.len()), base));
            rows.push(Line::from(spans));
        }
        // keep the chosen day in view above the phase summary
        let summary = self.phase_summary(r);
        let room = (area.height as usize).saturating_sub(1 + summary.len() + 1);
        let skip = (selected_row + 1).saturating_sub(room.max(1));
        lines.extend(rows.into_iter().skip(skip).take(room.max(1)));
        lines.push(Line::raw(""));
        lines.extend(summary);
        lines
    }

    fn phase_summary(&self, r: &Review) -> Vec<Line<'static>> {
        [Phase::Exploratory, Phase::Standardized]
            .into_iter()
            .filter_map(|p| {
                let parts: Vec<String> = r
                    .accuracy_by_phase
                    .iter()
                    .filter(|x| x.phase == p)
                    .map(|x| format!("{} {} %", x.arm.name(), mean_sd(x.accuracy_pct, 1)))
                    .collect();
                (!parts.is_empty()).then(|| {
                    Line::from(vec![
                        Span::styled(format!("{:<13}", phase_name(Some(p))), theme::title()),
                        Span::raw(parts.join(" · ")),
                    ])
                })
            })
            .collect()
    }

    fn confusion_lines(&self, r: &Review, area: Rect) -> Vec<(Rect, Vec<Line<'static>>)> {
        let Some(d) = r.days.get(self.day) else {
            return Vec::new();
        };
        let [title, body] =
            Layout::vertical([Constraint::Length(2), Constraint::Fill(1)]).areas(area);
        let mut out = vec![(
            title,
            vec![Line::from(vec![
                Span::styled(
                    format!("day {} · {} · {}", d.index, d.date, phase_name(d.phase)),
                    theme::title(),
                ),
                Span::styled("  (↑/↓ another day)", theme::dim()),
            ])],
        )];
        let side_by_side = body.width >= 2 * 44;
        let panels: Vec<Rect> = if side_by_side {
            Layout::horizontal([Constraint::Ratio(1, 2), Constraint::Ratio(1, 2)])
                .split(body)
                .to_vec()
        } else {
            Layout::vertical([Constraint::Ratio(1, 2), Constraint::Ratio(1, 2)])
                .split(body)
                .to_vec()
        };
        for (a, panel) in d.arms.iter().zip(panels) {
            let mut l = Vec::new();
            match (a.model_id, a.test_accuracy_pct) {
                (Some(id), acc) => {
                    l.push(Line::from(vec![
                        Span::styled(format!("{} arm ", a.arm.name()), theme::title()),
                        Span::raw(format!(
                            "model {id}: {} % held-out",
                            crate::review::report::dash(acc, 1)
                        )),
                    ]));
                    for (i, row) in text::confusion(a).into_iter().enumerate() {
                        l.push(if i == 0 {
                            Line::styled(row, theme::dim())
                        } else {
                            Line::raw(row)
                        });
                    }
                    if a.models.len() > 1 {
                        let others: Vec<String> = a
                            .models
                            .iter()
                            .filter(|m| Some(m.id) != a.model_id)
                            .map(model_brief)
                            .collect();
                        l.push(Line::styled(
                            format!("also that day: {}", others.join(", ")),
                            theme::dim(),
                        ));
                    }
                }
                (None, _) => {
                    l.push(Line::styled(
                        format!("{} arm", a.arm.name()),
                        theme::title(),
                    ));
                    let why = match a.headline {
                        Headline::EarlierDaysModel => {
                            "— the arm decoded with an earlier day's model (rolled back)"
                        }
                        Headline::NoneActivated if !a.models.is_empty() => {
                            "— none of this day's models was activated: an earlier day's decoded"
                        }
                        _ => "— no model trained on this day's data",
                    };
                    l.push(Line::styled(why, theme::dim()));
                    if !a.models.is_empty() {
                        let list: Vec<String> = a.models.iter().map(model_brief).collect();
                        l.push(Line::styled(
                            format!("trained that day: {}", list.join(", ")),
                            theme::dim(),
                        ));
                    }
                }
            }
            out.push((panel, l));
        }
        out
    }
}

/// "#4 today 77.5 % (rolled back)": one model of a day with what became of it.
fn model_brief(m: &ModelRow) -> String {
    let fate = m
        .fate
        .map(|f| format!(" ({})", f.name()))
        .unwrap_or_default();
    format!(
        "#{} {} {} %{fate}",
        m.id,
        m.scope.name(),
        crate::review::report::dash(m.test_accuracy_pct, 1)
    )
}

impl Screen for ReviewScreen {
    fn title(&self) -> &'static str {
        "Review"
    }

    fn draw(&self, frame: &mut Frame, area: Rect) {
        let user = self.review.as_ref().map_or("", |r| r.user.as_str());
        let block =
            Block::bordered().title(Line::styled(format!(" Review {user} "), theme::title()));
        let inner = block.inner(area);
        frame.render_widget(block, area);
        let [tabs, body, keys] = Layout::vertical([
            Constraint::Length(1),
            Constraint::Fill(1),
            Constraint::Length(1),
        ])
        .areas(inner);
        frame.render_widget(
            Tabs::new(Tab::ALL.iter().map(|t| t.title()))
                .select(self.tab.index())
                .highlight_style(theme::key()),
            tabs,
        );
        frame.render_widget(
            Paragraph::new(Line::styled(
                "←/→ tab · ↑/↓ day or scroll · r reload · Esc dashboard · ? help",
                theme::dim(),
            )),
            keys,
        );
        let Some(r) = &self.review else {
            let msg = self.error.clone().unwrap_or_else(|| "loading…".into());
            frame.render_widget(Paragraph::new(Line::styled(msg, theme::bad())), body);
            return;
        };
        match self.tab {
            Tab::Accuracy => {
                frame.render_widget(Paragraph::new(self.accuracy_lines(r, body)), body);
            }
            Tab::Confusion => {
                for (rect, lines) in self.confusion_lines(r, body) {
                    // the list of the day's other models can be longer than a panel is wide
                    let p = Paragraph::new(lines).wrap(Wrap { trim: false });
                    frame.render_widget(p, rect);
                }
            }
            _ => {
                let lines: Vec<Line> = self.body_lines().into_iter().skip(self.scroll).collect();
                frame.render_widget(Paragraph::new(lines), body);
            }
        }
    }

    fn on_key(&self, key: KeyEvent) -> Option<Message> {
        Some(Message::Screen(key))
    }

    fn help(&self) -> &'static [(&'static str, &'static str)] {
        KEYS
    }
}
