//! Screens: each maps part of the app's state to widgets and keys to [`Message`]s.
//!
//! A screen draws from `&self` only and turns keys into messages without acting on them; the
//! [`crate::tui::App`] applies messages. That keeps every state change in `App::update`/`apply`,
//! where tests can drive it without a terminal. Later screens (user select, donning, MVC,
//! collection, training, Motion Test, live control, questionnaires) implement [`Screen`] and get a [`ScreenId`].

pub mod dashboard;
pub mod donning;
pub mod grids;
pub mod live;
pub mod monitor;
pub mod motion_test;
pub mod questionnaire;
pub mod review;
pub mod session;
pub mod training;
pub mod users;
pub mod vocabulary;

use crossterm::event::KeyEvent;
use ratatui::Frame;
use ratatui::layout::Rect;

use crate::tui::app::Message;

pub use dashboard::DashboardScreen;
pub use donning::DonningScreen;
pub use live::LiveScreen;
pub use monitor::{MonitorLayout, MonitorMsg, MonitorScreen, ScaleMode, SimSteering};
pub use motion_test::MotionTestScreen;
pub use questionnaire::QuestionnaireScreen;
pub use review::ReviewScreen;
pub use session::SessionScreen;
pub use training::TrainingScreen;
pub use users::UsersScreen;
pub use vocabulary::VocabularyScreen;

/// Which screen is in front.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ScreenId {
    /// The live signal monitor (heatmaps, contact quality, effort, stream health).
    Monitor,
    /// Choose or create the user.
    Users,
    /// Today's done / next list of the selected user.
    Dashboard,
    /// Donning checklist and contact check.
    Donning,
    /// An MVC or collection session.
    Session,
    /// Choosing an arm's vocabulary from screening data.
    Vocabulary,
    /// Training the day's models.
    Training,
    /// The Motion Test (online accuracy).
    MotionTest,
    /// A live-control task trial.
    Live,
    /// SUS and NASA-TLX answers for the trial that just ended on the live screen.
    Questionnaire,
    /// The review of the user's study days.
    Review,
}

/// Which session the dashboard starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SessionKindChoice {
    /// `sessions/mvc.toml`.
    Mvc,
    /// `sessions/daily-calibration.toml`.
    Collection,
    /// `sessions/screening.toml`.
    Screening,
}

/// Where a calibration screen sends the app after a key.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Nav {
    Stay,
    Go(ScreenId),
    /// Open the session screen on a session of this kind.
    Session(SessionKindChoice),
    /// Open the live screen on a trial of this task.
    Live(crate::robot::tasks::TaskId, crate::autonomy::Condition),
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
    /// Whether a text field has the keys: then only Ctrl-C acts globally, so `q` and `?` can be
    /// typed.
    fn captures_text(&self) -> bool {
        false
    }
}
