//! The app's state and its one entry point for change, [`App::update`].
//!
//! The app needs no terminal: a test or bench builds one with [`App::new`], feeds it
//! [`AppEvent`]s and renders it with [`App::draw`] into ratatui's `TestBackend`. The run loop in
//! [`crate::tui::run`] does exactly the same with real events and a real terminal.

use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::text::Line;
use ratatui::widgets::{Paragraph, Wrap};

use crate::signal::StreamInfo;
use crate::signal::layout::Arm;
use crate::signal::sim::SimControl;
use crate::tui::event::AppEvent;
use crate::tui::screens::{
    MonitorLayout, MonitorMsg, MonitorScreen, Screen, ScreenId, SimSteering,
};
use crate::tui::stream::StreamView;
use crate::tui::theme;
use crate::tui::widgets::{HelpOverlay, StatusBar};

/// Smallest terminal the app draws in; below it a "terminal too small" notice is shown.
pub const MIN_WIDTH: u16 = 60;
/// See [`MIN_WIDTH`].
pub const MIN_HEIGHT: u16 = 20;

/// Keys that work on every screen.
pub const GLOBAL_KEYS: &[(&str, &str)] = &[
    ("?", "show / hide this help"),
    ("Esc", "close this help"),
    ("q / Ctrl-C", "quit"),
];

/// What the user (through keys) asks the app to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Message {
    /// Leave the TUI.
    Quit,
    /// Show or hide the help overlay.
    ToggleHelp,
    /// Hide the help overlay.
    CloseHelp,
    /// Something for the signal monitor.
    Monitor(MonitorMsg),
}

/// The whole TUI state.
#[derive(Debug)]
pub struct App {
    user: String,
    day: String,
    stream: StreamView,
    active: ScreenId,
    monitor: MonitorScreen,
    help_open: bool,
    quit: bool,
}

impl App {
    /// An app on the signal monitor for a stream described by `info`. With `sim`, the monitor's
    /// keys steer the simulated participant; the simulation is assumed to run on seed 0 with the
    /// demo faults on (see [`App::with_sim_seed`], [`App::with_sim_faults`]).
    pub fn new(
        info: StreamInfo,
        sim: Option<SimControl>,
        user: impl Into<String>,
        day: impl Into<String>,
    ) -> Self {
        let stream = StreamView::new(info);
        App {
            user: user.into(),
            day: day.into(),
            monitor: MonitorScreen::new(stream.clone(), sim.map(|c| SimSteering::new(c, 0, true))),
            stream,
            active: ScreenId::Monitor,
            help_open: false,
            quit: false,
        }
    }

    /// The simulation's seed: re-donning derives new placements from it, and the first fault
    /// toggle keeps the launch placement `Donning::random(seed)`.
    pub fn with_sim_seed(mut self, seed: u64) -> Self {
        if let Some(s) = self.monitor_sim_mut() {
            *s = SimSteering::new(s.control().clone(), seed, s.faults());
        }
        self
    }

    /// Whether the simulated sleeves were launched with the demo contact faults.
    pub fn with_sim_faults(mut self, on: bool) -> Self {
        if let Some(s) = self.monitor_sim_mut() {
            *s = SimSteering::new(s.control().clone(), s.donning_seed(), on);
        }
        self
    }

    fn monitor_sim_mut(&mut self) -> Option<&mut SimSteering> {
        self.monitor.sim_mut()
    }

    /// Takes in one event; `true` when the screen must be redrawn.
    pub fn update(&mut self, ev: AppEvent) -> bool {
        match ev {
            AppEvent::Key(key) => {
                if let Some(msg) = self.on_key(key) {
                    self.apply(msg);
                }
                true
            }
            AppEvent::Tick => {
                let a = self.stream.tick();
                let b = self.monitor.on_tick();
                a || b
            }
            AppEvent::Resize(..) => true,
            AppEvent::Acquisition(ev) => {
                self.stream.apply(&ev);
                self.monitor.on_acquisition(&ev);
                true
            }
            AppEvent::DisplayDropped(n) => {
                self.stream.display_dropped = n;
                self.monitor.on_display_dropped(n);
                true
            }
            // The run loop ends the app on these; nothing to show.
            AppEvent::InputFailed(_) | AppEvent::ThreadPanicked(_) => false,
        }
    }

    /// The message a key means now: global keys first, then the current screen's. While the
    /// help overlay is open only help and quit keys act, so a stray key cannot steer anything
    /// unseen.
    pub fn on_key(&self, key: KeyEvent) -> Option<Message> {
        let ctrl = key.modifiers.contains(KeyModifiers::CONTROL);
        match key.code {
            KeyCode::Char('c') if ctrl => return Some(Message::Quit),
            KeyCode::Char('q') if !ctrl => return Some(Message::Quit),
            KeyCode::Char('?') => return Some(Message::ToggleHelp),
            KeyCode::Esc if self.help_open => return Some(Message::CloseHelp),
            _ => {}
        }
        if self.help_open {
            return None;
        }
        self.screen().on_key(key)
    }

    /// Carries out a message.
    pub fn apply(&mut self, msg: Message) {
        match msg {
            Message::Quit => self.quit = true,
            Message::ToggleHelp => self.help_open = !self.help_open,
            Message::CloseHelp => self.help_open = false,
            Message::Monitor(m) => self.monitor.apply(m),
        }
    }

    /// The screen in front.
    pub fn screen(&self) -> &dyn Screen {
        match self.active {
            ScreenId::Monitor => &self.monitor,
        }
    }

    /// Which screen is in front.
    pub fn active(&self) -> ScreenId {
        self.active
    }

    /// The signal monitor.
    pub fn monitor(&self) -> &MonitorScreen {
        &self.monitor
    }

    /// The stream as the status bar shows it.
    pub fn stream(&self) -> &StreamView {
        &self.stream
    }

    /// Whether the user asked to quit.
    pub fn should_quit(&self) -> bool {
        self.quit
    }

    /// Whether the help overlay is shown.
    pub fn help_open(&self) -> bool {
        self.help_open
    }

    /// Whether `area` is too small to draw the app (a notice is drawn instead).
    pub fn too_small(area: Rect) -> bool {
        area.width < MIN_WIDTH || area.height < MIN_HEIGHT
    }

    /// The status bar's line and the screen's area within the terminal's `area`.
    pub fn split(area: Rect) -> (Rect, Rect) {
        let [status, body] =
            Layout::vertical([Constraint::Length(1), Constraint::Fill(1)]).areas(area);
        (status, body)
    }

    /// Where channel `ch` (0..128) of `arm` is drawn on the monitor in a terminal of `area`
    /// (for mouse hit-testing and tests); `None` if it is not drawn.
    pub fn heatmap_cell(area: Rect, arm: Arm, ch: usize) -> Option<Rect> {
        if Self::too_small(area) {
            return None;
        }
        let (_, body) = Self::split(area);
        MonitorLayout::new(body).grids[arm.index()].map(|g| g.cell(ch))
    }

    /// Draws the whole app into the frame.
    pub fn draw(&self, frame: &mut Frame) {
        let area = frame.area();
        if Self::too_small(area) {
            let text = vec![
                Line::styled("Terminal too small", theme::warn()),
                Line::raw(format!(
                    "{}x{}, needs {MIN_WIDTH}x{MIN_HEIGHT}",
                    area.width, area.height
                )),
                Line::styled("q quits", theme::dim()),
            ];
            let h = (text.len() as u16).min(area.height);
            let y = area.y + (area.height - h) / 2;
            frame.render_widget(
                Paragraph::new(text).centered().wrap(Wrap { trim: true }),
                Rect::new(area.x, y, area.width, area.height - (y - area.y)),
            );
            return;
        }
        let (status, body) = Self::split(area);
        frame.render_widget(
            StatusBar {
                user: &self.user,
                day: &self.day,
                stream: &self.stream,
            },
            status,
        );
        let screen = self.screen();
        screen.draw(frame, body);
        if self.help_open {
            let sections = [(screen.title(), screen.help()), ("Everywhere", GLOBAL_KEYS)];
            frame.render_widget(
                HelpOverlay {
                    title: screen.title(),
                    sections: &sections,
                },
                body,
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ratatui::Terminal;
    use ratatui::backend::TestBackend;

    fn app() -> App {
        App::new(
            StreamInfo {
                sample_rate_hz: 4000.0,
                n_channels: 256,
                label: "sim (seed 7)".into(),
            },
            None,
            "demo",
            "2026-12-14",
        )
    }

    fn key(c: char) -> AppEvent {
        AppEvent::Key(KeyEvent::new(KeyCode::Char(c), KeyModifiers::NONE))
    }

    #[test]
    fn help_swallows_screen_keys_and_esc_closes_it() {
        let mut a = app();
        a.update(key('?'));
        assert!(a.help_open());
        a.update(key('s'));
        assert_eq!(
            a.monitor().scale_mode(),
            crate::tui::screens::monitor::ScaleMode::Auto
        );
        a.update(AppEvent::Key(KeyEvent::new(
            KeyCode::Esc,
            KeyModifiers::NONE,
        )));
        assert!(!a.help_open());
        a.update(key('s'));
        assert_ne!(
            a.monitor().scale_mode(),
            crate::tui::screens::monitor::ScaleMode::Auto
        );
        let ctrl_c = KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL);
        assert_eq!(a.on_key(ctrl_c), Some(Message::Quit));
    }

    #[test]
    fn a_tiny_terminal_gets_a_notice_instead_of_a_squashed_monitor() {
        let a = app();
        let mut t = Terminal::new(TestBackend::new(20, 5)).unwrap();
        t.draw(|f| a.draw(f)).unwrap();
        let text: String = t
            .backend()
            .buffer()
            .content()
            .iter()
            .map(|c| c.symbol())
            .collect();
        assert!(text.contains("Terminal too"), "{text}");
        assert!(App::heatmap_cell(Rect::new(0, 0, 20, 5), Arm::Left, 0).is_none());
    }
}
