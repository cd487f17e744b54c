//! Donning: the five checklist steps, then the automatic contact check on a live stream of its
//! own, with the gate (checking, passed, failed) and an override with a recorded reason. `s`
//! saves the donning record once the gate allows collection.

use std::sync::Arc;

use crossterm::event::{KeyCode, KeyEvent};
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph, Wrap};

use crate::clock::SystemClock;
use crate::protocol::donning::{ChecklistItem, DonningCheck, DonningConfig, Gate};
use crate::signal::acquisition::{Acquisition, AcquisitionConfig, AcquisitionEvent};
use crate::signal::quality::ContactVerdict;
use crate::store::DonningRecord;
use crate::tui::app::Message;
use crate::tui::calib::{Ctx, now_utc};
use crate::tui::event::AcquisitionSink;
use crate::tui::screens::grids::{PANEL_WIDTH, draw_arm_grids};
use crate::tui::screens::{Nav, Screen, ScreenId};
use crate::tui::theme;
use crate::tui::widgets::TextInput;

const KEYS: &[(&str, &str)] = &[
    ("1-5", "tick a checklist step off (or on again)"),
    ("r", "restart the contact check"),
    ("o", "override a failed check (asks a reason)"),
    ("Enter", "record the override reason"),
    ("s", "save the donning record (when allowed)"),
    ("Esc", "back to today's dashboard"),
];

/// The donning screen.
#[derive(Debug)]
pub struct DonningScreen {
    check: DonningCheck,
    rms: Vec<f32>,
    latest: Vec<ContactVerdict>,
    reason: Option<TextInput>,
    message: Option<(String, bool)>,
    saved: bool,
    acquisition: Option<Acquisition>,
    /// Bumped on every (re-)entry; tags the events of the stream started then.
    generation: u64,
}

impl Default for DonningScreen {
    fn default() -> Self {
        DonningScreen {
            check: DonningCheck::new(DonningConfig::default()),
            rms: Vec::new(),
            latest: Vec::new(),
            reason: None,
            message: None,
            saved: false,
            acquisition: None,
            generation: 0,
        }
    }
}

impl DonningScreen {
    /// A fresh check; starts the stream when the app has an event channel and a source.
    pub fn enter(&mut self, ctx: &mut Ctx) {
        self.stop();
        let generation = self.generation + 1;
        *self = DonningScreen::default();
        self.generation = generation;
        let (Some(tx), Some(spec)) = (ctx.tx.clone(), ctx.setup.source.clone()) else {
            self.message = Some(("no live stream in this mode".into(), false));
            return;
        };
        let started = spec.open(ctx.setup.today).and_then(|(source, _)| {
            let mut sink = AcquisitionSink::for_donning(tx, generation);
            Ok(Acquisition::spawn(
                source,
                Arc::new(SystemClock::new()),
                AcquisitionConfig {
                    mains_hz: ctx.setup.mains_hz,
                    ..AcquisitionConfig::default()
                },
                move |ev| sink.deliver(ev),
            )?)
        });
        match started {
            Ok(a) => self.acquisition = Some(a),
            Err(e) => self.message = Some((format!("cannot start the stream: {e:#}"), false)),
        }
    }

    /// Which stream the screen listens to; events of other generations are stale.
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// Stops the stream (leaving the screen).
    pub fn stop(&mut self) {
        if let Some(a) = self.acquisition.take() {
            a.stop();
        }
    }

    pub fn check(&self) -> &DonningCheck {
        &self.check
    }

    pub fn is_streaming(&self) -> bool {
        self.acquisition.is_some()
    }

    /// An event of the donning stream.
    pub fn on_event(&mut self, ev: &AcquisitionEvent) {
        match ev {
            AcquisitionEvent::Window(f) => self.rms.clone_from(&f.window.rms_uv),
            AcquisitionEvent::Quality(v) => {
                self.latest.clone_from(v);
                self.check.on_quality(v);
            }
            AcquisitionEvent::Failed(e) => {
                self.message = Some((format!("the stream failed: {e}"), false))
            }
            AcquisitionEvent::Ended(_) => self.message = Some(("the stream ended".into(), false)),
            AcquisitionEvent::Started(_) | AcquisitionEvent::Frames { .. } => {}
        }
    }

    pub fn handle_key(&mut self, key: KeyEvent, ctx: &mut Ctx) -> Nav {
        if let Some(reason) = self.reason.as_mut() {
            match key.code {
                KeyCode::Esc => self.reason = None,
                KeyCode::Enter => match self.check.override_gate(&reason.value) {
                    Ok(()) => {
                        self.reason = None;
                        self.message = Some(("override recorded; s saves".into(), true));
                    }
                    Err(e) => self.message = Some((e.into(), false)),
                },
                _ => {
                    reason.handle(key);
                }
            }
            return Nav::Stay;
        }
        match key.code {
            KeyCode::Char(c @ '1'..='5') => {
                let i = c as usize - '1' as usize;
                self.check.toggle(ChecklistItem::ALL[i]);
                self.saved = false;
            }
            KeyCode::Char('r') => {
                self.check.restart_check();
                self.saved = false;
            }
            KeyCode::Char('o') if matches!(self.check.gate(), Gate::Failed { .. }) => {
                self.reason = Some(TextInput::new(120));
            }
            KeyCode::Char('s') => self.save(ctx),
            KeyCode::Esc => return Nav::Go(ScreenId::Dashboard),
            _ => {}
        }
        Nav::Stay
    }

    fn save(&mut self, ctx: &mut Ctx) {
        if !self.check.gate().allows_collection() {
            self.message = Some((
                "the check has not passed (nor been overridden): nothing to save".into(),
                false,
            ));
            return;
        }
        let Some(user) = ctx.user.as_ref().map(|u| u.id.clone()) else {
            self.message = Some(("no user selected".into(), false));
            return;
        };
        let (passed, override_reason) = match self.check.gate() {
            Gate::Overridden { reason, .. } => (false, Some(reason.clone())),
            _ => (true, None),
        };
        let record = DonningRecord {
            user,
            date: ctx.setup.today,
            at_utc: now_utc(),
            checklist: ChecklistItem::ALL
                .into_iter()
                .filter(|i| self.check.is_confirmed(*i))
                .collect(),
            verdicts: self.check.verdicts().to_vec(),
            bad_per_arm: self.check.bad_per_arm(),
            passed,
            override_reason,
        };
        match ctx.store().and_then(|s| {
            s.add_donning(&record)
                .map(|_| ())
                .map_err(|e| e.to_string())
        }) {
            Ok(()) => {
                self.saved = true;
                self.message = Some(("donning saved; Esc returns to today".into(), true));
            }
            Err(e) => self.message = Some((e, false)),
        }
    }

    fn gate_line(&self) -> Line<'static> {
        let bad = |b: &[usize]| {
            b.iter()
                .map(|n| n.to_string())
                .collect::<Vec<_>>()
                .join(" / ")
        };
        match self.check.gate() {
            Gate::ChecklistIncomplete => {
                Line::styled("Gate: confirm every step first", theme::dim())
            }
            Gate::Checking { have, need } => Line::styled(
                format!("Gate: checking contacts {have}/{need} (keep the arms at rest)"),
                theme::warn(),
            ),
            Gate::Passed => Line::styled(
                format!(
                    "Gate: PASSED (faulty L/R {})",
                    bad(&self.check.bad_per_arm())
                ),
                theme::good(),
            ),
            Gate::Failed { bad_per_arm } => Line::styled(
                format!("Gate: FAILED, faulty L/R {} (max 6)", bad(bad_per_arm)),
                theme::bad(),
            ),
            Gate::Overridden {
                bad_per_arm,
                reason,
            } => Line::styled(
                format!("Gate: OVERRIDDEN ({}): {reason}", bad(bad_per_arm)),
                theme::warn(),
            ),
        }
    }

    fn lines(&self) -> Vec<Line<'static>> {
        let mut lines = vec![Line::styled("Checklist", theme::title())];
        for (i, item) in ChecklistItem::ALL.into_iter().enumerate() {
            let on = self.check.is_confirmed(item);
            lines.push(Line::from(vec![
                Span::styled(format!("{} ", i + 1), theme::key()),
                Span::styled(
                    if on { "[x] " } else { "[ ] " },
                    if on { theme::good() } else { theme::dim() },
                ),
                Span::raw(item.text()),
            ]));
        }
        lines.push(Line::raw(""));
        lines.push(self.gate_line());
        if let Some(r) = &self.reason {
            lines.push(r.line("override reason", true));
            lines.push(Line::styled("Enter records · Esc cancels", theme::dim()));
        }
        if let Some((m, ok)) = &self.message {
            lines.push(Line::styled(
                m.clone(),
                if *ok { theme::good() } else { theme::bad() },
            ));
        }
        if self.saved {
            lines.push(Line::styled("saved", theme::good()));
        }
        lines.push(Line::raw(""));
        let hint = match self.check.gate() {
            Gate::Failed { .. } => "1-5 steps · r recheck · o override · Esc back",
            g if g.allows_collection() => "s save · r recheck · Esc back",
            _ => "1-5 steps · r recheck · Esc back · ? help",
        };
        lines.push(Line::styled(hint, theme::dim()));
        lines
    }
}

impl Drop for DonningScreen {
    fn drop(&mut self) {
        self.stop();
    }
}

impl Screen for DonningScreen {
    fn title(&self) -> &'static str {
        "Donning"
    }

    fn draw(&self, frame: &mut Frame, area: Rect) {
        let [left, right] =
            Layout::horizontal([Constraint::Fill(1), Constraint::Length(PANEL_WIDTH)]).areas(area);
        let block = Block::bordered().title(Line::styled(" Donning ", theme::title()));
        let inner = block.inner(left);
        frame.render_widget(block, left);
        frame.render_widget(
            Paragraph::new(self.lines()).wrap(Wrap { trim: false }),
            inner,
        );
        let verdicts = if self.check.verdicts().is_empty() {
            &self.latest
        } else {
            self.check.verdicts()
        };
        draw_arm_grids(frame, right, &self.rms, verdicts);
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
