//! Vocabulary selection for the selected user: per arm, the cosine-similarity matrix of the
//! latest screening day's average heatmaps as a coloured grid, those heatmaps, the most
//! separable set of size K, and the clinician's override; Enter stores the decision and makes
//! the set the arm's vocabulary.
//!
//! The screening windows are read from the database when the screen is entered (or on `r`),
//! never while drawing; changing K re-runs the subset search on the stored matrix (microseconds).

use crossterm::event::{KeyCode, KeyEvent};
use ratatui::Frame;
use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph, Widget, Wrap};

use crate::gesture::Gesture;
use crate::learn::vocabulary::{Analysis, Choice, DecisionContext, evaluate_override};
use crate::profile::ProfileTemplate;
use crate::signal::Arm;
use crate::signal::layout::{GRID_COLS, GRID_ROWS};
use crate::store::{SessionId, VocabDecision};
use crate::tui::app::Message;
use crate::tui::calib::{Ctx, now_utc};
use crate::tui::screens::{Nav, Screen, ScreenId};
use crate::tui::theme;
use crate::tui::widgets::{Heatmap, HeatmapGeometry, TextInput};

const KEYS: &[(&str, &str)] = &[
    ("Left / Right", "arm"),
    ("Up / Down", "move the cursor over the gestures"),
    ("+ / -", "vocabulary size K (rest counts)"),
    ("Space", "override: add / remove the gesture at the cursor"),
    ("a", "back to the automatic choice"),
    (
        "Enter",
        "accept: store the decision, set the arm's vocabulary",
    ),
    (
        "m",
        "after a refused set: apply it with the offered template's mode mapping",
    ),
    ("r", "reload the screening data"),
    ("Esc", "back to the dashboard (cancels typing a reason)"),
];

/// Two-letter column heads: initials of hyphenated names, else the first two letters.
pub fn short_name(g: Gesture) -> String {
    let parts: Vec<&str> = g.name().split('-').collect();
    if parts.len() > 1 {
        parts.iter().filter_map(|p| p.chars().next()).collect()
    } else {
        g.name().chars().take(2).collect()
    }
}

/// One arm's analysis and the clinician's current set.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmView {
    pub analysis: Analysis,
    /// The set Enter would accept (starts as the automatic choice).
    pub chosen: Vec<Gesture>,
}

/// Loaded screening day.
#[derive(Debug, Clone, PartialEq)]
pub struct Loaded {
    pub user: String,
    pub date: chrono::NaiveDate,
    pub sessions: Vec<SessionId>,
    /// Per arm (index = `Arm::index`): the analysis, or why there is none.
    pub arms: [Result<ArmView, String>; 2],
}

/// The vocabulary screen.
#[derive(Debug)]
pub struct VocabularyScreen {
    loaded: Option<Loaded>,
    error: Option<String>,
    notice: Option<String>,
    arm: Arm,
    k: usize,
    cursor: usize,
    /// Typing the reason of an override.
    reason: Option<TextInput>,
    /// A stored decision the user's mode mapping did not fit, and the built-in template made
    /// for its set that `m` applies it with.
    offer: Option<(VocabDecision, ProfileTemplate)>,
}

impl Default for VocabularyScreen {
    fn default() -> Self {
        VocabularyScreen {
            loaded: None,
            error: None,
            notice: None,
            arm: Arm::Left,
            k: 3,
            cursor: 0,
            reason: None,
            offer: None,
        }
    }
}

impl VocabularyScreen {
    /// Loads the selected user's latest screening day from the database and analyses both arms.
    pub fn enter(&mut self, ctx: &mut Ctx) {
        self.loaded = None;
        self.error = None;
        self.notice = None;
        self.reason = None;
        self.offer = None;
        self.cursor = 0;
        match load(ctx, self.k) {
            Ok(l) => {
                if let Some(u) = &ctx.user {
                    // start on an arm in use, K as the arm's current vocabulary
                    if let Some(arm) = u.arms.first() {
                        self.arm = *arm;
                    }
                    if let Some(v) = u.vocabulary.get(&self.arm) {
                        self.k = v.len().max(2);
                    }
                }
                self.loaded = Some(l);
                self.resize_all();
            }
            Err(e) => self.error = Some(e),
        }
    }

    pub fn loaded(&self) -> Option<&Loaded> {
        self.loaded.as_ref()
    }

    pub fn arm(&self) -> Arm {
        self.arm
    }

    pub fn k(&self) -> usize {
        self.k
    }

    /// The arm in front's analysis, if it has one.
    pub fn view(&self) -> Option<&ArmView> {
        self.loaded.as_ref()?.arms[self.arm.index()].as_ref().ok()
    }

    fn view_mut(&mut self) -> Option<&mut ArmView> {
        self.loaded.as_mut()?.arms[self.arm.index()].as_mut().ok()
    }

    /// Re-runs the search on both arms for the current K, resetting overrides.
    fn resize_all(&mut self) {
        let k = self.k;
        let mut problem = None;
        if let Some(l) = &mut self.loaded {
            for v in l.arms.iter_mut().flatten() {
                let n = v.analysis.means.gestures.len();
                match v.analysis.resize(k.min(n)) {
                    Ok(()) => v.chosen = v.analysis.choice.gestures.clone(),
                    Err(e) => problem = Some(e.to_string()),
                }
            }
        }
        self.notice = problem;
    }

    fn candidates(&self) -> usize {
        self.view().map_or(0, |v| v.analysis.means.gestures.len())
    }

    pub fn handle_key(&mut self, key: KeyEvent, ctx: &mut Ctx) -> Nav {
        if let Some(input) = &mut self.reason {
            match key.code {
                KeyCode::Esc => self.reason = None,
                KeyCode::Enter => {
                    let r = input.value.trim().to_string();
                    if r.is_empty() {
                        self.notice = Some("an override needs a reason".into());
                    } else {
                        self.accept(ctx, Some(r));
                    }
                }
                _ => {
                    input.handle(key);
                }
            }
            return Nav::Stay;
        }
        match key.code {
            KeyCode::Esc => return Nav::Go(ScreenId::Dashboard),
            KeyCode::Char('r') => self.enter(ctx),
            KeyCode::Char('m') => self.apply_offer(ctx),
            KeyCode::Left | KeyCode::Right | KeyCode::Tab => {
                self.arm = if self.arm == Arm::Left {
                    Arm::Right
                } else {
                    Arm::Left
                };
                self.cursor = self.cursor.min(self.candidates().saturating_sub(1));
            }
            KeyCode::Up => self.cursor = self.cursor.saturating_sub(1),
            KeyCode::Down => {
                self.cursor = (self.cursor + 1).min(self.candidates().saturating_sub(1))
            }
            KeyCode::Char('+') | KeyCode::Char('=') => {
                let max = self
                    .loaded
                    .as_ref()
                    .map(|l| {
                        l.arms
                            .iter()
                            .flatten()
                            .map(|v| v.analysis.means.gestures.len())
                            .max()
                            .unwrap_or(2)
                    })
                    .unwrap_or(2);
                if self.k < max {
                    self.k += 1;
                    self.resize_all();
                }
            }
            KeyCode::Char('-') if self.k > 2 => {
                self.k -= 1;
                self.resize_all();
            }
            KeyCode::Char('a') => {
                if let Some(v) = self.view_mut() {
                    v.chosen = v.analysis.choice.gestures.clone();
                }
            }
            KeyCode::Char(' ') => {
                let cursor = self.cursor;
                let mut notice = None;
                if let Some(v) = self.view_mut()
                    && let Some(g) = v.analysis.means.gestures.get(cursor).copied()
                {
                    if g == Gesture::Rest {
                        notice = Some("rest is always in the vocabulary".to_string());
                    } else if let Some(i) = v.chosen.iter().position(|c| *c == g) {
                        v.chosen.remove(i);
                    } else {
                        v.chosen.push(g);
                        v.chosen.sort();
                    }
                }
                self.notice = notice;
            }
            KeyCode::Enter => {
                if let Some(v) = self.view() {
                    if v.chosen == v.analysis.choice.gestures {
                        self.accept(ctx, None);
                    } else if v.chosen.len() < 2 {
                        self.notice = Some("choose at least one gesture besides rest".into());
                    } else {
                        self.reason = Some(TextInput::new(120));
                    }
                }
            }
            _ => {}
        }
        Nav::Stay
    }

    /// Stores the decision for the arm in front and applies it to the user.
    fn accept(&mut self, ctx: &mut Ctx, reason: Option<String>) {
        self.reason = None;
        self.offer = None;
        let Some(l) = &self.loaded else { return };
        let Ok(v) = &l.arms[self.arm.index()] else {
            return;
        };
        let a = &v.analysis;
        let chosen = match evaluate_override(&a.means.gestures, &a.similarity, &v.chosen) {
            Ok(c) => c,
            Err(e) => {
                self.notice = Some(e.to_string());
                return;
            }
        };
        let d = a.decision(
            DecisionContext {
                user: l.user.clone(),
                date: l.date,
                arm: self.arm,
                sessions: l.sessions.clone(),
                at_utc: now_utc(),
            },
            &chosen,
            reason,
        );
        let stored = ctx
            .store()
            .and_then(|s| s.add_vocab_decision(&d).map_err(|e| e.to_string()));
        if let Err(e) = stored {
            self.notice = Some(e);
            return;
        }
        // the decision is on record; the vocabulary changes only if the mapping fits it
        match ctx
            .store()
            .and_then(|s| s.apply_vocab_decision(&d, None).map_err(|e| e.to_string()))
        {
            Ok(u) => {
                self.notice = Some(format!(
                    "stored: the {} arm's vocabulary is now {}",
                    self.arm.name(),
                    Gesture::list(&chosen.gestures)
                ));
                ctx.user = Some(u);
            }
            Err(e) => {
                let mut after = ctx
                    .user
                    .as_ref()
                    .map(|u| u.vocabulary.clone())
                    .unwrap_or_default();
                after.insert(self.arm, chosen.gestures.clone());
                match ProfileTemplate::builtins_for(&after).into_iter().next() {
                    Some(t) => {
                        self.notice = Some(format!(
                            "decision stored, vocabulary not changed: {e}. Template {} is made \
                             for this set: m applies it with that template's mode mapping",
                            t.name
                        ));
                        self.offer = Some((d, t));
                    }
                    None => {
                        self.notice = Some(format!(
                            "decision stored, vocabulary not changed: {e} (no built-in template \
                             is made for this set: `myoteleop vocab --apply --mapping-from FILE`)"
                        ))
                    }
                }
            }
        }
    }

    /// Applies the refused decision with the offered template's mode mapping.
    fn apply_offer(&mut self, ctx: &mut Ctx) {
        let Some((d, t)) = self.offer.take() else {
            self.notice = Some("nothing to apply: m follows a set the mode mapping refused".into());
            return;
        };
        match ctx.store().and_then(|s| {
            s.apply_vocab_decision(&d, Some(&t.mapping))
                .map_err(|e| e.to_string())
        }) {
            Ok(u) => {
                self.notice = Some(format!(
                    "stored: the {} arm's vocabulary is now {}, with the mode mapping of template {}",
                    d.arm.name(),
                    Gesture::list(&d.chosen),
                    t.name
                ));
                ctx.user = Some(u);
            }
            Err(e) => self.notice = Some(e),
        }
    }

    /// Whether a reason is being typed.
    pub fn typing_reason(&self) -> bool {
        self.reason.is_some()
    }

    pub fn notice(&self) -> Option<&str> {
        self.notice.as_deref()
    }

    fn header(&self, l: &Loaded) -> Line<'static> {
        let mut spans = Vec::new();
        for arm in Arm::BOTH {
            let style = if arm == self.arm {
                theme::title().add_modifier(Modifier::REVERSED)
            } else {
                theme::dim()
            };
            spans.push(Span::styled(format!(" {} ", arm.name()), style));
            spans.push(Span::raw(" "));
        }
        spans.push(Span::raw(format!(
            " {} · screening {} · K {} (rest counts)",
            l.user, l.date, self.k
        )));
        Line::from(spans)
    }

    fn footer(&self, v: Option<&ArmView>) -> Vec<Line<'static>> {
        let mut lines = Vec::new();
        if let Some(v) = v {
            let c = &v.analysis.choice;
            lines.push(Line::from(vec![
                Span::styled(
                    format!(
                        "automatic (max {:.2}, mean {:.2}) ",
                        c.max_similarity, c.mean_similarity
                    ),
                    theme::dim(),
                ),
                Span::raw(Gesture::list(&c.gestures)),
            ]));
            let over = v.chosen != c.gestures;
            let score = evaluate_override(
                &v.analysis.means.gestures,
                &v.analysis.similarity,
                &v.chosen,
            )
            .ok();
            let label = if over { "override" } else { "chosen" };
            lines.push(Line::from(vec![
                Span::styled(
                    score.map_or(format!("{label} "), |s: Choice| {
                        format!(
                            "{label} (max {:.2}, mean {:.2}) ",
                            s.max_similarity, s.mean_similarity
                        )
                    }),
                    if over { theme::warn() } else { theme::good() },
                ),
                Span::styled(Gesture::list(&v.chosen), theme::good()),
            ]));
        }
        if let Some(n) = &self.notice {
            lines.push(Line::styled(n.clone(), theme::warn()));
        }
        match &self.reason {
            Some(r) => lines.push(r.line("reason for the override (Enter stores)", true)),
            None => lines.push(Line::styled(
                "←→ arm · ↑↓ gesture · +/- K · Space override · Enter accept · ? help",
                theme::dim(),
            )),
        }
        lines
    }
}

fn load(ctx: &mut Ctx, k: usize) -> Result<Loaded, String> {
    ctx.reload_user()?;
    let user = ctx
        .user
        .clone()
        .ok_or("no user selected: u on the dashboard chooses one")?;
    let store = ctx.store()?;
    let days = store.screening_days(&user.id).map_err(|e| e.to_string())?;
    let Some(date) = days.last().copied() else {
        return Err(format!(
            "{} has no screening data yet: run sessions/screening.toml (myoteleop collect --protocol sessions/screening.toml)",
            user.id
        ));
    };
    let data = store
        .screening_windows(&user.id, date)
        .map_err(|e| e.to_string())?;
    let arms = Arm::BOTH.map(|arm| {
        let n = data
            .pairs(arm)
            .map(|(g, _)| g)
            .collect::<std::collections::BTreeSet<_>>()
            .len();
        Analysis::new(data.pairs(arm), k.clamp(2, n.max(2)))
            .map(|analysis| ArmView {
                chosen: analysis.choice.gestures.clone(),
                analysis,
            })
            .map_err(|e| format!("{} arm: {e}", arm.name()))
    });
    Ok(Loaded {
        user: user.id,
        date,
        sessions: data.sessions,
        arms,
    })
}

/// Width of the row heads: marker, name.
const HEAD_W: u16 = 19;
/// Width of one matrix cell.
const CELL_W: u16 = 4;

/// The similarity matrix: rows with names (chosen ones marked), columns with two-letter heads,
/// cells coloured by similarity (viridis, 0 → dark, 1 → yellow).
struct MatrixGrid<'a> {
    view: &'a ArmView,
    cursor: usize,
}

impl Widget for MatrixGrid<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let g = &self.view.analysis.means.gestures;
        let sim = &self.view.analysis.similarity;
        let chosen = |x: Gesture| self.view.chosen.contains(&x);
        let mut x = area.x + HEAD_W;
        for c in g {
            let style = if chosen(*c) {
                theme::good()
            } else {
                theme::dim()
            };
            buf.set_stringn(x + 1, area.y, format!("{:>3}", short_name(*c)), 3, style);
            x += CELL_W;
        }
        for (i, row) in g.iter().enumerate() {
            let y = area.y + 1 + i as u16;
            if y >= area.bottom() {
                break;
            }
            let mark = match (i == self.cursor, chosen(*row)) {
                (true, true) => "▸●",
                (true, false) => "▸ ",
                (false, true) => " ●",
                (false, false) => "  ",
            };
            let style = if chosen(*row) {
                theme::good()
            } else {
                Style::default()
            };
            let style = if i == self.cursor {
                style.add_modifier(Modifier::BOLD)
            } else {
                style
            };
            buf.set_stringn(
                area.x,
                y,
                format!("{mark}{:<16}", row.name()),
                HEAD_W as usize,
                style,
            );
            for (j, v) in sim[i].iter().enumerate() {
                let cx = area.x + HEAD_W + j as u16 * CELL_W;
                if cx + CELL_W > area.right() {
                    break;
                }
                let text = if i == j {
                    "  · ".to_string()
                } else {
                    let t = format!("{v:.2}");
                    format!("{:>4}", t.trim_start_matches('0').replace("-0.", "-."))
                };
                let step = theme::heat_step(*v as f32, 1.0).unwrap_or(0);
                let mut st = Style::default()
                    .bg(theme::heat_fill(step))
                    .fg(theme::heat_mark(step));
                if chosen(*row) && chosen(g[j]) && i != j {
                    st = st.add_modifier(Modifier::BOLD | Modifier::UNDERLINED);
                }
                buf.set_stringn(cx, y, text, CELL_W as usize, st);
            }
        }
    }
}

impl Screen for VocabularyScreen {
    fn title(&self) -> &'static str {
        "Vocabulary"
    }

    fn draw(&self, frame: &mut Frame, area: Rect) {
        let block = Block::bordered().title(Line::styled(" Vocabulary ", theme::title()));
        let inner = block.inner(area);
        frame.render_widget(block, area);
        let Some(l) = &self.loaded else {
            let mut lines = Vec::new();
            if let Some(e) = &self.error {
                lines.push(Line::styled(e.clone(), theme::bad()));
            }
            lines.push(Line::styled("r reloads · Esc dashboard", theme::dim()));
            frame.render_widget(Paragraph::new(lines).wrap(Wrap { trim: false }), inner);
            return;
        };
        let view = l.arms[self.arm.index()].as_ref();
        let footer = self.footer(view.ok());
        // a wrapped line takes about ceil(width / inner width) rows; word breaks may need one more
        let w = usize::from(inner.width.max(1));
        let rows: usize = footer
            .iter()
            .map(|l| match l.width() {
                n if n <= w => 1,
                n => n.div_ceil(w) + 1,
            })
            .sum();
        let [head, body, foot] = Layout::vertical([
            Constraint::Length(1),
            Constraint::Fill(1),
            Constraint::Length(u16::try_from(rows).unwrap_or(u16::MAX)),
        ])
        .areas(inner);
        frame.render_widget(Paragraph::new(self.header(l)), head);
        frame.render_widget(Paragraph::new(footer).wrap(Wrap { trim: false }), foot);
        let v = match view {
            Ok(v) => v,
            Err(e) => {
                frame.render_widget(Paragraph::new(Line::styled(e.clone(), theme::bad())), body);
                return;
            }
        };
        let n = v.analysis.means.gestures.len() as u16;
        let matrix_w = (HEAD_W + n * CELL_W).min(body.width);
        let [matrix, _, maps] = Layout::horizontal([
            Constraint::Length(matrix_w),
            Constraint::Length(1),
            Constraint::Fill(1),
        ])
        .areas(body);
        frame.render_widget(
            MatrixGrid {
                view: v,
                cursor: self.cursor,
            },
            matrix,
        );
        draw_heatmaps(frame, maps, v, self.cursor);
    }

    fn on_key(&self, key: KeyEvent) -> Option<Message> {
        Some(Message::Screen(key))
    }

    fn help(&self) -> &'static [(&'static str, &'static str)] {
        KEYS
    }

    fn captures_text(&self) -> bool {
        self.reason.is_some()
    }
}

/// A tile's title, the gesture's name shortened so that its peak (µV) and a space before the
/// next tile always fit in `tile_w` columns (clipped, "wrist-extension 24" ran into the next
/// tile's "pronation 18µV").
fn tile_title(name: &str, peak_uv: f32, tile_w: u16) -> String {
    let peak = format!(" {peak_uv:.0}µV");
    let room = (tile_w as usize).saturating_sub(1 + peak.chars().count());
    let name: String = if name.chars().count() > room {
        let mut short: String = name.chars().take(room.saturating_sub(1)).collect();
        short.push('…');
        short
    } else {
        name.to_string()
    };
    format!("{name}{peak}")
}

/// Average heatmaps as tiles (title line + 8x16 grid), as many as fit, the cursor's first.
fn draw_heatmaps(frame: &mut Frame, area: Rect, v: &ArmView, cursor: usize) {
    let tile_w = GRID_COLS as u16 + 2;
    let tile_h = GRID_ROWS as u16 + 1;
    let cols = (area.width / tile_w).max(1);
    let rows = (area.height / tile_h).max(1);
    let g = &v.analysis.means;
    let n = g.gestures.len();
    let fit = (cols * rows) as usize;
    let start = if n <= fit {
        0
    } else {
        cursor.min(n - fit.min(n))
    };
    for (slot, i) in (start..n).take(fit).enumerate() {
        let (c, r) = (slot as u16 % cols, slot as u16 / cols);
        let tile = Rect::new(
            area.x + c * tile_w,
            area.y + r * tile_h,
            tile_w.min(area.width),
            tile_h.min(area.height),
        );
        let [title, grid] =
            Layout::vertical([Constraint::Length(1), Constraint::Fill(1)]).areas(tile);
        let values = &g.means_uv[i];
        let scale = values.iter().copied().fold(0.0f32, f32::max);
        let style = if i == cursor {
            theme::title()
        } else {
            theme::dim()
        };
        frame.render_widget(
            Paragraph::new(Line::styled(
                tile_title(g.gestures[i].name(), scale, tile_w),
                style,
            )),
            title,
        );
        if let Some(geometry) = HeatmapGeometry::fit(grid) {
            frame.render_widget(
                Heatmap {
                    geometry,
                    rms_uv: values,
                    verdicts: None,
                    scale_uv: scale,
                },
                grid,
            );
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_tile_title_keeps_its_peak_and_a_gap_before_the_next_tile() {
        assert_eq!(super::tile_title("rest", 6.0, 18), "rest 6µV");
        let t = super::tile_title("wrist-extension", 24.0, 18);
        assert_eq!(t, "wrist-exten… 24µV");
        assert_eq!(t.chars().count(), 17);
    }
}
