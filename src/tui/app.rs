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
use std::sync::mpsc::SyncSender;

use crate::store::Store;
use crate::tui::calib::{CalibSetup, Ctx};
use crate::tui::screens::{
    DashboardScreen, DonningScreen, LiveScreen, MonitorLayout, MonitorMsg, MonitorScreen,
    MotionTestScreen, Nav, QuestionnaireScreen, ReviewScreen, Screen, ScreenId, SessionScreen,
    SimSteering, TrainingScreen, UsersScreen, VocabularyScreen,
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
    ("q / Ctrl-C", "quit (Ctrl-C only while typing)"),
];

/// Keys of the monitor that open the calibration screens.
pub const CALIBRATION_KEYS: &[(&str, &str)] = &[
    ("u", "users: choose or create"),
    ("d", "today's dashboard of the selected user"),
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
    /// A key for the calibration screen in front (users, dashboard, donning, session).
    Screen(KeyEvent),
    /// Bring a screen to the front.
    Go(ScreenId),
}

/// The whole TUI state.
#[derive(Debug)]
pub struct App {
    user: String,
    day: String,
    stream: StreamView,
    active: ScreenId,
    monitor: MonitorScreen,
    ctx: Ctx,
    users: UsersScreen,
    dashboard: DashboardScreen,
    donning: DonningScreen,
    session: SessionScreen,
    vocabulary: VocabularyScreen,
    training: TrainingScreen,
    motion: MotionTestScreen,
    live: LiveScreen,
    questionnaire: QuestionnaireScreen,
    review: ReviewScreen,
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
        let day: String = day.into();
        let today = chrono::NaiveDate::parse_from_str(&day, "%Y-%m-%d")
            .unwrap_or_else(|_| chrono::Local::now().date_naive());
        App {
            user: user.into(),
            day,
            ctx: Ctx::new(CalibSetup::new(None, None, today)),
            users: UsersScreen::default(),
            dashboard: DashboardScreen::default(),
            donning: DonningScreen::default(),
            session: SessionScreen::default(),
            vocabulary: VocabularyScreen::default(),
            training: TrainingScreen::default(),
            motion: MotionTestScreen::default(),
            live: LiveScreen::default(),
            questionnaire: QuestionnaireScreen::default(),
            review: ReviewScreen::default(),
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

    /// The database, fresh streams, protocols and day of the calibration screens.
    pub fn with_calibration(mut self, setup: CalibSetup) -> Self {
        self.day = setup.today.to_string();
        self.ctx.setup = setup;
        self
    }

    /// The channel background threads (donning stream, session runner) report into. Without
    /// it (tests) those screens start no threads and are driven by the events fed to
    /// [`App::update`].
    pub fn with_events(mut self, tx: SyncSender<AppEvent>) -> Self {
        self.ctx.tx = Some(tx);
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
            AppEvent::Donning(generation, ev) => {
                if generation != self.donning.generation() {
                    return false; // from a stream that has been stopped
                }
                self.donning.on_event(&ev);
                self.active == ScreenId::Donning
            }
            AppEvent::Runner(u) => {
                let ended = matches!(u, crate::protocol::runner::RunnerUpdate::Ended { .. });
                self.session.on_update(u);
                if ended {
                    // an MVC session changed the user's references
                    let _ = self.ctx.reload_user();
                }
                self.active == ScreenId::Session
            }
            AppEvent::Training(e) => {
                let finished = matches!(e, crate::learn::job::JobEvent::Finished(_));
                self.training.on_event(e);
                if finished {
                    let _ = self.ctx.reload_user();
                }
                self.active == ScreenId::Training
            }
            AppEvent::Motion(u) => {
                self.motion.on_update(u);
                self.active == ScreenId::MotionTest
            }
            AppEvent::Live(u) => {
                self.live.on_update(u);
                self.active == ScreenId::Live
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
        if self.screen().captures_text() && !self.help_open {
            if key.code == KeyCode::Char('c') && ctrl {
                return Some(Message::Quit);
            }
            return self.screen().on_key(key);
        }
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
        if self.active == ScreenId::Monitor {
            match key.code {
                KeyCode::Char('u') if !ctrl => return Some(Message::Go(ScreenId::Users)),
                KeyCode::Char('d') if !ctrl => return Some(Message::Go(ScreenId::Dashboard)),
                _ => {}
            }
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
            Message::Go(id) => self.navigate(Nav::Go(id)),
            Message::Screen(key) => {
                let nav = match self.active {
                    ScreenId::Monitor => Nav::Stay,
                    ScreenId::Users => {
                        let before = self.ctx.user.as_ref().map(|u| u.id.clone());
                        let nav = self.users.handle_key(key, &mut self.ctx);
                        let after = self.ctx.user.as_ref().map(|u| u.id.clone());
                        if after != before
                            && let Some(id) = after
                        {
                            self.user = id;
                        }
                        nav
                    }
                    ScreenId::Dashboard => self.dashboard.handle_key(key, &mut self.ctx),
                    ScreenId::Donning => self.donning.handle_key(key, &mut self.ctx),
                    ScreenId::Session => self.session.handle_key(key, &mut self.ctx),
                    ScreenId::Vocabulary => self.vocabulary.handle_key(key, &mut self.ctx),
                    ScreenId::Training => self.training.handle_key(key, &mut self.ctx),
                    ScreenId::MotionTest => self.motion.handle_key(key, &mut self.ctx),
                    ScreenId::Live => self.live.handle_key(key, &mut self.ctx),
                    ScreenId::Questionnaire => self.questionnaire.handle_key(key, &mut self.ctx),
                    ScreenId::Review => self.review.handle_key(key, &mut self.ctx),
                };
                self.navigate(nav);
            }
        }
    }

    /// Leaves the screen in front (stopping its stream or session) and enters another.
    fn navigate(&mut self, nav: Nav) {
        let target = match nav {
            Nav::Stay => return,
            Nav::Go(id) => id,
            Nav::Session(_) => ScreenId::Session,
            Nav::Live(..) => ScreenId::Live,
        };
        match self.active {
            ScreenId::Donning if target != ScreenId::Donning => self.donning.stop(),
            ScreenId::Session if target != ScreenId::Session => self.session.leave(&mut self.ctx),
            ScreenId::Training if target != ScreenId::Training => self.training.leave(),
            ScreenId::MotionTest if target != ScreenId::MotionTest => {
                self.motion.leave(&mut self.ctx)
            }
            ScreenId::Live if target != ScreenId::Live => self.live.leave(&mut self.ctx),
            // the live screen says what became of the answers
            ScreenId::Questionnaire if target != ScreenId::Questionnaire => {
                if let Some((line, saved)) = self.questionnaire.take_outcome() {
                    self.live.set_note(line, saved);
                }
            }
            _ => {}
        }
        match nav {
            Nav::Go(ScreenId::Users) => self.users.refresh(&mut self.ctx),
            Nav::Go(ScreenId::Dashboard) => self.dashboard.refresh(&mut self.ctx),
            Nav::Go(ScreenId::Donning) => self.donning.enter(&mut self.ctx),
            Nav::Go(ScreenId::Vocabulary) => self.vocabulary.enter(&mut self.ctx),
            Nav::Go(ScreenId::Training) => self.training.enter(&mut self.ctx),
            Nav::Go(ScreenId::MotionTest) => self.motion.enter(&mut self.ctx),
            Nav::Go(ScreenId::Review) => self.review.enter(&mut self.ctx),
            Nav::Session(kind) => self.session.enter(kind, &mut self.ctx),
            Nav::Live(task, autonomy) => self.live.enter(task, autonomy, &mut self.ctx),
            Nav::Go(ScreenId::Questionnaire) => match self.live.ended_trial() {
                Some((trial, seq)) => self.questionnaire.enter(Box::new(trial.clone()), seq),
                None => self.questionnaire.enter_without_trial(),
            },
            _ => {}
        }
        self.active = target;
    }

    /// The screen in front.
    pub fn screen(&self) -> &dyn Screen {
        match self.active {
            ScreenId::Monitor => &self.monitor,
            ScreenId::Users => &self.users,
            ScreenId::Dashboard => &self.dashboard,
            ScreenId::Donning => &self.donning,
            ScreenId::Session => &self.session,
            ScreenId::Vocabulary => &self.vocabulary,
            ScreenId::Training => &self.training,
            ScreenId::MotionTest => &self.motion,
            ScreenId::Live => &self.live,
            ScreenId::Questionnaire => &self.questionnaire,
            ScreenId::Review => &self.review,
        }
    }

    /// The user screen.
    pub fn users(&self) -> &UsersScreen {
        &self.users
    }

    /// Today's dashboard.
    pub fn dashboard(&self) -> &DashboardScreen {
        &self.dashboard
    }

    /// The donning screen.
    pub fn donning(&self) -> &DonningScreen {
        &self.donning
    }

    /// The session screen.
    pub fn session(&self) -> &SessionScreen {
        &self.session
    }

    /// The vocabulary screen.
    pub fn vocabulary(&self) -> &VocabularyScreen {
        &self.vocabulary
    }

    /// The training screen.
    pub fn training(&self) -> &TrainingScreen {
        &self.training
    }

    /// The Motion Test screen.
    pub fn motion_test(&self) -> &MotionTestScreen {
        &self.motion
    }

    /// The live-control screen.
    pub fn live(&self) -> &LiveScreen {
        &self.live
    }

    /// The questionnaire screen.
    pub fn questionnaire(&self) -> &QuestionnaireScreen {
        &self.questionnaire
    }

    /// The review screen.
    pub fn review(&self) -> &ReviewScreen {
        &self.review
    }

    /// The database, once a screen has opened it.
    pub fn store(&self) -> Option<&Store> {
        self.ctx.opened_store()
    }

    /// The selected user's id, as the status bar shows it.
    pub fn user(&self) -> &str {
        &self.user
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
            let mut sections = vec![(screen.title(), screen.help())];
            if self.active == ScreenId::Monitor {
                sections.push(("Calibration", CALIBRATION_KEYS));
            }
            sections.push(("Everywhere", GLOBAL_KEYS));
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
