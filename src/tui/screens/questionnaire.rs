//! The questionnaire screen: after a live trial, the clinician enters the participant's answers
//! to the SUS (ten items, 1–5) and the 7-point NASA-TLX (six subscales) for that trial, one item
//! at a time with its text and scale anchors, and saves them as one record linked to the trial's
//! seq. Either questionnaire may be skipped, not both. The form's rules live in
//! [`QuestionnaireForm`], a plain value that tests drive without a terminal; scoring is
//! [`crate::review::questionnaire`]'s.

use crossterm::event::{KeyCode, KeyEvent};
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph, Wrap};

use crate::review::questionnaire::{SUS_ITEMS, SusAnswers, TLX_ITEMS, TlxAnswers, sus_grade};
use crate::store::{QuestionnaireRecord, Respondent, TaskTrialRecord};
use crate::tui::app::Message;
use crate::tui::calib::{Ctx, now_utc};
use crate::tui::screens::{Nav, Screen, ScreenId};
use crate::tui::theme;

const KEYS: &[(&str, &str)] = &[
    (
        "1–5 / 1–7",
        "answer the item (SUS 1–5, NASA-TLX 1–7) and go to the next",
    ),
    ("← / →", "lower / raise the item's answer"),
    ("↑ / ↓  Tab", "previous / next item (to change an answer)"),
    ("Backspace", "clear the item's answer"),
    ("s", "skip this questionnaire, or take it back (not both)"),
    ("Enter", "save, once every item not skipped is answered"),
    (
        "Esc",
        "cancel: nothing is stored (asks first if answers were entered)",
    ),
];

/// The footer: the keys, short enough for two lines at 80 columns.
const FOOTER: &str = "digits answer · ←/→ change · ↑/↓ Tab item · Backspace clear · s skip this questionnaire · Enter save · Esc cancel · ? help";

/// Items of the form: the SUS's ten, then the TLX's six.
pub const ITEMS: usize = SUS_ITEMS.len() + TLX_ITEMS.len();

/// Which questionnaire an item belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    Sus,
    Tlx,
}

impl Part {
    /// Highest answer of the part's scale (both start at 1).
    pub fn max(self) -> u8 {
        match self {
            Part::Sus => 5,
            Part::Tlx => 7,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Part::Sus => "SUS",
            Part::Tlx => "NASA-TLX",
        }
    }

    /// The form index of the part's first item.
    fn first(self) -> usize {
        match self {
            Part::Sus => 0,
            Part::Tlx => SUS_ITEMS.len(),
        }
    }

    fn other(self) -> Part {
        match self {
            Part::Sus => Part::Tlx,
            Part::Tlx => Part::Sus,
        }
    }
}

/// The part of form item `i` and the item's index within it.
pub fn part_of(i: usize) -> (Part, usize) {
    if i < SUS_ITEMS.len() {
        (Part::Sus, i)
    } else {
        (Part::Tlx, i - SUS_ITEMS.len())
    }
}

/// The words at the two ends of item `i`'s scale, as on the paper forms.
pub fn anchors(i: usize) -> (&'static str, &'static str) {
    match part_of(i) {
        (Part::Sus, _) => ("strongly disagree", "strongly agree"),
        // performance is the one subscale where low is good
        (Part::Tlx, k) if TLX_ITEMS[k].0 == "performance" => ("perfect", "failure"),
        (Part::Tlx, _) => ("very low", "very high"),
    }
}

/// The answers being entered, the item in focus and what is skipped. Every change goes through
/// its methods, which keep each answer on its item's scale.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct QuestionnaireForm {
    answers: [Option<u8>; ITEMS],
    skipped: [bool; 2],
    cursor: usize,
}

impl QuestionnaireForm {
    /// The item in focus (index into the form: SUS items, then TLX).
    pub fn cursor(&self) -> usize {
        self.cursor
    }

    pub fn answer(&self, i: usize) -> Option<u8> {
        self.answers.get(i).copied().flatten()
    }

    pub fn is_skipped(&self, p: Part) -> bool {
        self.skipped[p as usize]
    }

    /// Whether anything has been answered (cancelling then asks first).
    pub fn any_answer(&self) -> bool {
        self.answers.iter().any(Option::is_some)
    }

    /// Answers the item in focus with `v` and moves on; refused (with the reason) outside the
    /// item's scale or in a skipped questionnaire.
    pub fn answer_and_advance(&mut self, v: u8) -> Result<(), String> {
        self.set(v)?;
        self.next();
        Ok(())
    }

    /// Answers the item in focus with `v` (the focus stays).
    pub fn set(&mut self, v: u8) -> Result<(), String> {
        let (part, _) = part_of(self.cursor);
        if self.is_skipped(part) {
            return Err(format!("the {} is skipped: s answers it", part.name()));
        }
        if !(1..=part.max()).contains(&v) {
            return Err(format!("{} answers are 1–{}", part.name(), part.max()));
        }
        self.answers[self.cursor] = Some(v);
        Ok(())
    }

    /// One step along the scale (`up`: towards the high end); an unanswered item enters the
    /// scale at the end it is moved from, so no answer is ever made up in the middle.
    pub fn step(&mut self, up: bool) -> Result<(), String> {
        let max = part_of(self.cursor).0.max();
        let v = match (self.answer(self.cursor), up) {
            (None, true) => 1,
            (None, false) => max,
            (Some(v), true) => (v + 1).min(max),
            (Some(v), false) => v.saturating_sub(1).max(1),
        };
        self.set(v)
    }

    /// Clears the item in focus.
    pub fn clear(&mut self) {
        self.answers[self.cursor] = None;
    }

    pub fn next(&mut self) {
        self.cursor = (self.cursor + 1).min(ITEMS - 1);
    }

    pub fn prev(&mut self) {
        self.cursor = self.cursor.saturating_sub(1);
    }

    /// Skips the questionnaire in focus, or takes a skipped one back. Refused when the other is
    /// skipped already: a record needs one of the two. Skipping moves to the other's first item.
    pub fn toggle_skip(&mut self) -> Result<(), String> {
        let (part, _) = part_of(self.cursor);
        if self.is_skipped(part) {
            self.skipped[part as usize] = false;
            return Ok(());
        }
        if self.is_skipped(part.other()) {
            return Err(format!(
                "the {} is skipped already: one questionnaire must be answered",
                part.other().name()
            ));
        }
        self.skipped[part as usize] = true;
        self.cursor = part.other().first();
        Ok(())
    }

    /// The first unanswered item of a questionnaire that is not skipped.
    pub fn first_missing(&self) -> Option<usize> {
        (0..ITEMS).find(|&i| !self.is_skipped(part_of(i).0) && self.answers[i].is_none())
    }

    /// The SUS answers when all ten are in.
    pub fn sus(&self) -> Option<SusAnswers> {
        let mut a = [0u8; 10];
        for (slot, v) in a.iter_mut().zip(&self.answers[..SUS_ITEMS.len()]) {
            *slot = (*v)?;
        }
        SusAnswers::new(a).ok()
    }

    /// The TLX answers when all six are in.
    pub fn tlx(&self) -> Option<TlxAnswers> {
        let mut a = [0u8; 6];
        for (slot, v) in a.iter_mut().zip(&self.answers[SUS_ITEMS.len()..]) {
            *slot = (*v)?;
        }
        TlxAnswers::new(a).ok()
    }

    /// What is saved: the questionnaires not skipped, each complete. Otherwise why not, and the
    /// item to go to.
    pub fn complete(&self) -> Result<(Option<SusAnswers>, Option<TlxAnswers>), (String, usize)> {
        if let Some(i) = self.first_missing() {
            let (part, k) = part_of(i);
            let item = match part {
                Part::Sus => format!("SUS item {}", k + 1),
                Part::Tlx => format!("NASA-TLX {}", TLX_ITEMS[k].0),
            };
            return Err((
                format!("{item} has no answer (s skips the {})", part.name()),
                i,
            ));
        }
        let sus = (!self.is_skipped(Part::Sus)).then(|| self.sus()).flatten();
        let tlx = (!self.is_skipped(Part::Tlx)).then(|| self.tlx()).flatten();
        if sus.is_none() && tlx.is_none() {
            return Err(("neither questionnaire is answered".into(), 0));
        }
        Ok((sus, tlx))
    }
}

/// The SUS score and grade as shown: `75.0 (good)`.
pub fn sus_text(s: &SusAnswers) -> String {
    let score = s.score();
    format!("{score:.1} ({})", sus_grade(score))
}

/// The screen.
#[derive(Debug, Default)]
pub struct QuestionnaireScreen {
    /// The trial answered about and its seq in the day's task-trial log.
    trial: Option<(Box<TaskTrialRecord>, u32)>,
    form: QuestionnaireForm,
    /// Esc was pressed with answers entered: waiting for y / n.
    confirm_cancel: bool,
    error: Option<String>,
    /// For the live screen on leaving: what was saved, or that nothing was (`true`: saved).
    outcome: Option<(String, bool)>,
}

impl QuestionnaireScreen {
    /// A blank form for `trial`, stored as `seq` of its day.
    pub fn enter(&mut self, trial: Box<TaskTrialRecord>, seq: u32) {
        *self = QuestionnaireScreen {
            trial: Some((trial, seq)),
            ..QuestionnaireScreen::default()
        };
    }

    /// Opened without an ended trial (should not happen): the screen says so and Esc leaves.
    pub fn enter_without_trial(&mut self) {
        *self = QuestionnaireScreen {
            error: Some("no ended trial to answer about: Esc goes back".into()),
            ..QuestionnaireScreen::default()
        };
    }

    pub fn form(&self) -> &QuestionnaireForm {
        &self.form
    }

    pub fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }

    pub fn confirming_cancel(&self) -> bool {
        self.confirm_cancel
    }

    /// The line for the live screen and whether anything was saved, once (taken when the
    /// screen is left).
    pub fn take_outcome(&mut self) -> Option<(String, bool)> {
        self.outcome.take()
    }

    pub fn handle_key(&mut self, key: KeyEvent, ctx: &mut Ctx) -> Nav {
        if self.confirm_cancel {
            match key.code {
                KeyCode::Char('y') => return self.cancel(),
                KeyCode::Char('n') | KeyCode::Esc => self.confirm_cancel = false,
                _ => {}
            }
            return Nav::Stay;
        }
        if self.trial.is_none() {
            return match key.code {
                KeyCode::Esc => Nav::Go(ScreenId::Live),
                _ => Nav::Stay,
            };
        }
        let f = &mut self.form;
        let result = match key.code {
            KeyCode::Char(c @ '0'..='9') => f.answer_and_advance(c as u8 - b'0'),
            KeyCode::Left => f.step(false),
            KeyCode::Right => f.step(true),
            KeyCode::Up | KeyCode::BackTab => {
                f.prev();
                Ok(())
            }
            KeyCode::Down | KeyCode::Tab => {
                f.next();
                Ok(())
            }
            KeyCode::Backspace | KeyCode::Delete => {
                f.clear();
                Ok(())
            }
            KeyCode::Char('s') => f.toggle_skip(),
            KeyCode::Enter => return self.save(ctx),
            KeyCode::Esc if f.any_answer() => {
                self.confirm_cancel = true;
                Ok(())
            }
            KeyCode::Esc => return self.cancel(),
            _ => return Nav::Stay,
        };
        self.error = result.err();
        Nav::Stay
    }

    fn cancel(&mut self) -> Nav {
        self.confirm_cancel = false;
        self.outcome = Some(("questionnaire cancelled: nothing stored".into(), false));
        Nav::Go(ScreenId::Live)
    }

    fn save(&mut self, ctx: &mut Ctx) -> Nav {
        let Some((trial, seq)) = &self.trial else {
            return Nav::Stay;
        };
        let (sus, tlx) = match self.form.complete() {
            Ok(a) => a,
            Err((why, item)) => {
                self.error = Some(why);
                self.form.cursor = item;
                return Nav::Stay;
            }
        };
        let record = QuestionnaireRecord {
            user: trial.user.clone(),
            date: trial.date,
            at_utc: now_utc(),
            task_trial_seq: Some(*seq),
            task: trial.task.clone(),
            autonomy: trial.autonomy,
            respondent: Respondent::Participant,
            sus,
            tlx,
        };
        match ctx
            .store()
            .and_then(|s| s.add_questionnaire(&record).map_err(|e| e.to_string()))
        {
            Ok(q) => {
                let line = format!(
                    "questionnaire {q} saved for trial {seq}: SUS {} · NASA-TLX median {}",
                    sus.as_ref().map_or("skipped".into(), sus_text),
                    tlx.map_or("skipped".into(), |t| format!("{:.1}", t.median())),
                );
                self.outcome = Some((line, true));
                Nav::Go(ScreenId::Live)
            }
            Err(e) => {
                self.error = Some(format!("not saved: {e}"));
                Nav::Stay
            }
        }
    }

    /// The item in focus: which questionnaire, its position and text.
    fn item_lines(&self) -> Vec<Line<'static>> {
        let i = self.form.cursor;
        let (part, k) = part_of(i);
        let (where_, text) = match part {
            Part::Sus => (
                format!("SUS · System Usability Scale   item {} of 10", k + 1),
                SUS_ITEMS[k],
            ),
            Part::Tlx => (
                format!("NASA-TLX · workload   {} ({} of 6)", TLX_ITEMS[k].0, k + 1),
                TLX_ITEMS[k].1,
            ),
        };
        let mut head = vec![Span::styled(where_, theme::title())];
        if self.form.is_skipped(part) {
            head.push(Span::styled("   skipped (s answers it)", theme::warn()));
        }
        vec![Line::from(head), Line::raw(text)]
    }

    /// The item's scale with its anchors, the answer highlighted.
    fn scale_line(&self) -> Line<'static> {
        let i = self.form.cursor;
        let (part, _) = part_of(i);
        let (low, high) = anchors(i);
        let chosen = self.form.answer(i);
        let skipped = self.form.is_skipped(part);
        let mut spans = vec![Span::styled(format!("{low}  "), theme::dim())];
        for v in 1..=part.max() {
            let style = if chosen == Some(v) && !skipped {
                theme::key().add_modifier(Modifier::REVERSED)
            } else if skipped {
                theme::dim()
            } else {
                Style::new()
            };
            spans.push(Span::styled(format!(" {v} "), style));
            spans.push(Span::raw(" "));
        }
        spans.push(Span::styled(format!(" {high}"), theme::dim()));
        Line::from(spans)
    }

    /// A questionnaire's answers in a row, the focus marked, and its score when complete.
    fn overview(&self, part: Part) -> Vec<Line<'static>> {
        let (n, width, label): (usize, usize, fn(usize) -> String) = match part {
            Part::Sus => (SUS_ITEMS.len(), 3, |k| format!("{}", k + 1)),
            Part::Tlx => (TLX_ITEMS.len(), 5, |k| {
                TLX_ITEMS[k].0.chars().take(4).collect()
            }),
        };
        let skipped = self.form.is_skipped(part);
        let mut heads = vec![Span::styled(format!("{:<9}", part.name()), theme::title())];
        let mut values = vec![Span::raw(" ".repeat(9))];
        for k in 0..n {
            let i = part.first() + k;
            let focus = i == self.form.cursor;
            let head_style = if focus {
                theme::key().add_modifier(Modifier::REVERSED)
            } else {
                theme::dim()
            };
            heads.push(Span::styled(format!("{:>width$}", label(k)), head_style));
            let v = self
                .form
                .answer(i)
                .map_or("·".to_string(), |v| v.to_string());
            let style = if skipped { theme::dim() } else { Style::new() };
            values.push(Span::styled(format!("{v:>width$}"), style));
        }
        let score = match (skipped, part) {
            (true, _) => Span::styled("   skipped", theme::warn()),
            (false, Part::Sus) => match self.form.sus() {
                Some(s) => Span::styled(format!("   score {}", sus_text(&s)), theme::good()),
                None => Span::styled(
                    format!("   score when complete ({} of 10)", self.answered(part)),
                    theme::dim(),
                ),
            },
            (false, Part::Tlx) => match self.form.tlx() {
                Some(t) => Span::styled(format!("   median {:.1}", t.median()), theme::good()),
                None => Span::styled(
                    format!("   median when complete ({} of 6)", self.answered(part)),
                    theme::dim(),
                ),
            },
        };
        heads.push(score);
        vec![Line::from(heads), Line::from(values)]
    }

    fn answered(&self, part: Part) -> usize {
        let n = match part {
            Part::Sus => SUS_ITEMS.len(),
            Part::Tlx => TLX_ITEMS.len(),
        };
        (part.first()..part.first() + n)
            .filter(|&i| self.form.answer(i).is_some())
            .count()
    }

    fn message(&self) -> Option<Line<'static>> {
        if self.confirm_cancel {
            return Some(Line::styled(
                "Discard the answers entered? y discards them · n or Esc keeps answering",
                theme::warn(),
            ));
        }
        if let Some(e) = &self.error {
            return Some(Line::styled(e.clone(), theme::bad()));
        }
        match self.form.complete() {
            Ok(_) => Some(Line::styled("complete: Enter saves", theme::good())),
            Err(_) => None,
        }
    }
}

impl Screen for QuestionnaireScreen {
    fn title(&self) -> &'static str {
        "Questionnaires"
    }

    fn draw(&self, frame: &mut Frame, area: Rect) {
        let title = match &self.trial {
            Some((t, seq)) => format!(
                " Questionnaires: trial {seq} of {}, {} ({}) ",
                t.date, t.task, t.autonomy
            ),
            None => " Questionnaires ".into(),
        };
        let block = Block::bordered().title(Line::styled(title, theme::title()));
        let inner = block.inner(area);
        frame.render_widget(block, area);
        let [item, scale, _, sus, tlx, _, message, _, footer] = Layout::vertical([
            Constraint::Length(4),
            Constraint::Length(1),
            Constraint::Length(1),
            Constraint::Length(2),
            Constraint::Length(2),
            Constraint::Length(1),
            Constraint::Length(2),
            Constraint::Fill(1),
            Constraint::Length(2),
        ])
        .areas(inner);
        let wrap = |lines: Vec<Line<'static>>| Paragraph::new(lines).wrap(Wrap { trim: false });
        frame.render_widget(wrap(vec![Line::styled(FOOTER, theme::dim())]), footer);
        if let Some(m) = self.message() {
            frame.render_widget(wrap(vec![m]), message);
        }
        if self.trial.is_none() {
            return;
        }
        frame.render_widget(wrap(self.item_lines()), item);
        frame.render_widget(Paragraph::new(self.scale_line()), scale);
        frame.render_widget(Paragraph::new(self.overview(Part::Sus)), sus);
        frame.render_widget(Paragraph::new(self.overview(Part::Tlx)), tlx);
    }

    fn on_key(&self, key: KeyEvent) -> Option<Message> {
        Some(Message::Screen(key))
    }

    fn help(&self) -> &'static [(&'static str, &'static str)] {
        KEYS
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fill(f: &mut QuestionnaireForm, answers: &[u8]) {
        for &a in answers {
            f.answer_and_advance(a).unwrap();
        }
    }

    #[test]
    fn a_full_form_scores_and_answers_stay_on_their_scale() {
        let mut f = QuestionnaireForm::default();
        assert!(!f.any_answer());
        fill(&mut f, &[4, 2, 4, 2, 4, 2, 4, 2, 4, 2]);
        assert_eq!(f.cursor(), 10, "on to the TLX");
        assert_eq!(f.sus().unwrap().score(), 75.0);
        assert!(f.tlx().is_none());
        // 6 and 7 are TLX answers, not SUS ones; 0 is neither
        assert!(f.set(7).is_ok());
        f.prev();
        assert_eq!(f.set(6).unwrap_err(), "SUS answers are 1–5");
        assert!(f.set(0).is_err());
        f.next();
        assert!(f.answer_and_advance(8).is_err());
        fill(&mut f, &[3, 2, 2, 2, 3, 1]);
        assert_eq!(f.cursor(), ITEMS - 1, "the focus stops on the last item");
        let (sus, tlx) = f.complete().unwrap();
        assert_eq!(sus.unwrap().score(), 75.0);
        assert_eq!(tlx.unwrap().values(), [3, 2, 2, 2, 3, 1]);
        assert_eq!(tlx.unwrap().median(), 2.0);
    }

    #[test]
    fn arrows_enter_the_scale_at_an_end_and_stop_at_its_ends() {
        let mut f = QuestionnaireForm::default();
        f.step(true).unwrap();
        assert_eq!(f.answer(0), Some(1));
        for _ in 0..9 {
            f.step(true).unwrap();
        }
        assert_eq!(f.answer(0), Some(5));
        f.step(false).unwrap();
        assert_eq!(f.answer(0), Some(4));
        f.next();
        f.step(false).unwrap();
        assert_eq!(f.answer(1), Some(5));
        for _ in 0..9 {
            f.step(false).unwrap();
        }
        assert_eq!(f.answer(1), Some(1));
        f.clear();
        assert_eq!(f.answer(1), None);
        // a TLX item's scale ends at 7
        for _ in 0..9 {
            f.next();
        }
        f.step(false).unwrap();
        assert_eq!(f.answer(10), Some(7));
        // moving never leaves the form
        for _ in 0..40 {
            f.prev();
        }
        assert_eq!(f.cursor(), 0);
    }

    #[test]
    fn either_questionnaire_may_be_skipped_but_not_both() {
        let mut f = QuestionnaireForm::default();
        let (why, item) = f.complete().unwrap_err();
        assert_eq!(
            (why.as_str(), item),
            ("SUS item 1 has no answer (s skips the SUS)", 0)
        );
        // TLX only: skipping the SUS moves to the TLX
        f.toggle_skip().unwrap();
        assert!(f.is_skipped(Part::Sus));
        assert_eq!(f.cursor(), 10);
        assert!(
            f.toggle_skip()
                .unwrap_err()
                .contains("one questionnaire must be answered")
        );
        assert!(!f.is_skipped(Part::Tlx));
        fill(&mut f, &[3, 2, 2]);
        let (why, item) = f.complete().unwrap_err();
        assert_eq!(
            (why.as_str(), item),
            (
                "NASA-TLX performance has no answer (s skips the NASA-TLX)",
                13
            )
        );
        fill(&mut f, &[2, 3, 1]);
        let (sus, tlx) = f.complete().unwrap();
        assert!(sus.is_none() && tlx.is_some());
        // a skipped questionnaire takes no answers until it is taken back
        f.prev();
        for _ in 0..15 {
            f.prev();
        }
        assert!(f.set(3).unwrap_err().contains("skipped"));
        f.toggle_skip().unwrap();
        assert!(!f.is_skipped(Part::Sus));
        assert_eq!(f.first_missing(), Some(0));
        // SUS only
        let mut f = QuestionnaireForm::default();
        fill(&mut f, &[5, 1, 5, 1, 5, 1, 5, 1, 5, 1]);
        f.toggle_skip().unwrap();
        assert!(f.is_skipped(Part::Tlx));
        assert_eq!(f.cursor(), 0);
        let (sus, tlx) = f.complete().unwrap();
        assert_eq!(sus.unwrap().score(), 100.0);
        assert!(tlx.is_none());
    }

    #[test]
    fn anchors_follow_the_forms() {
        assert_eq!(anchors(0), ("strongly disagree", "strongly agree"));
        assert_eq!(anchors(10), ("very low", "very high"));
        let perf = 10
            + TLX_ITEMS
                .iter()
                .position(|(n, _)| *n == "performance")
                .unwrap();
        assert_eq!(anchors(perf), ("perfect", "failure"));
        assert_eq!(
            sus_text(&SusAnswers::new([4, 2, 4, 2, 4, 2, 4, 2, 4, 2]).unwrap()),
            "75.0 (good)"
        );
    }
}
