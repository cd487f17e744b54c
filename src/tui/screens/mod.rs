//! Screens: each maps part of the app's state to widgets and keys to [`Message`]s.
//!
//! A screen draws from `&self` only and turns keys into messages without acting on them; the
//! [`crate::tui::App`] applies messages. That keeps every state change in `App::update`/`apply`,
//! where tests can drive it without a terminal. Later screens (user select, donning, MVC,
//! collection, training, live control, review) implement [`Screen`] and get a [`ScreenId`].

pub mod monitor;

use crossterm::event::KeyEvent;
use ratatui::Frame;
use ratatui::layout::Rect;

use crate::tui::app::Message;

pub use monitor::{MonitorLayout, MonitorMsg, MonitorScreen, ScaleMode, SimSteering};

/// Which screen is in front.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ScreenId {
    /// The live signal monitor (heatmaps, contact quality, effort, stream health).
    Monitor,
}

/// A screen of the TUI.
pub trait Screen {
    /// Name shown in the help overlay.
    fn title(&self) -> &'static str;
    /// Draws the screen into `area` (everything but the status bar).
    fn draw(&self, frame: &mut Frame, area: Rect);
    /// The message a key means on this screen, if any. Global keys never reach here.
    fn on_key(&self, key: KeyEvent) -> Option<Message>;
    /// This screen's keys, `(key, what it does)`, for the help overlay.
    fn help(&self) -> &'static [(&'static str, &'static str)];
}
