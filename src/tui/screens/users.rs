//! Users: pick whose calibration this is, or create a user from a built-in profile template.

use crossterm::event::{KeyCode, KeyEvent};
use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph, Wrap};

use crate::gesture::Gesture;
use crate::profile::ProfileTemplate;
use crate::profile::template::BUILTIN;
use crate::store::User;
use crate::tui::app::Message;
use crate::tui::calib::{Ctx, now_utc};
use crate::tui::screens::{Nav, Screen, ScreenId};
use crate::tui::theme;
use crate::tui::widgets::TextInput;

const KEYS: &[(&str, &str)] = &[
    ("Up / Down", "move the selection"),
    ("Enter", "select the user (opens today's dashboard)"),
    ("n", "new user: id, name, template"),
    ("Esc", "back to the monitor"),
];

/// One user as the list shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct UserRow {
    pub id: String,
    pub name: String,
    pub template: String,
    /// MVC references stored, over both arms.
    pub mvc_refs: usize,
}

impl UserRow {
    fn of(u: &User) -> Self {
        UserRow {
            id: u.id.clone(),
            name: u.display_name.clone(),
            template: u.template.clone(),
            mvc_refs: u.mvc_reference_uv.values().map(|m| m.len()).sum(),
        }
    }
}

/// The new-user form.
#[derive(Debug, Clone, PartialEq)]
pub struct NewUserForm {
    pub id: TextInput,
    pub name: TextInput,
    /// Index into the built-in templates.
    pub template: usize,
    /// 0 id, 1 name, 2 template.
    pub focus: usize,
    pub error: Option<String>,
}

impl NewUserForm {
    fn new() -> Self {
        NewUserForm {
            id: TextInput::new(32),
            name: TextInput::new(40),
            template: BUILTIN
                .iter()
                .position(|(n, _)| *n == "study-participant")
                .unwrap_or(0),
            focus: 0,
            error: None,
        }
    }
}

/// The user select / create screen.
#[derive(Debug, Default)]
pub struct UsersScreen {
    rows: Vec<UserRow>,
    selected: usize,
    form: Option<NewUserForm>,
    error: Option<String>,
}

impl UsersScreen {
    /// Reloads the list from the database.
    pub fn refresh(&mut self, ctx: &mut Ctx) {
        self.error = None;
        match ctx
            .store()
            .and_then(|s| s.users().map_err(|e| e.to_string()))
        {
            Ok(users) => {
                self.rows = users.iter().map(UserRow::of).collect();
                if let Some(cur) = &ctx.user
                    && let Some(i) = self.rows.iter().position(|r| r.id == cur.id)
                {
                    self.selected = i;
                }
                self.selected = self.selected.min(self.rows.len().saturating_sub(1));
            }
            Err(e) => {
                self.rows.clear();
                self.error = Some(e);
            }
        }
    }

    pub fn rows(&self) -> &[UserRow] {
        &self.rows
    }

    pub fn form(&self) -> Option<&NewUserForm> {
        self.form.as_ref()
    }

    pub fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }

    /// Carries out a key.
    pub fn handle_key(&mut self, key: KeyEvent, ctx: &mut Ctx) -> Nav {
        if let Some(form) = self.form.as_mut() {
            match key.code {
                KeyCode::Esc => self.form = None,
                KeyCode::Tab | KeyCode::Down => form.focus = (form.focus + 1) % 3,
                KeyCode::BackTab | KeyCode::Up => form.focus = (form.focus + 2) % 3,
                KeyCode::Left if form.focus == 2 => {
                    form.template = (form.template + BUILTIN.len() - 1) % BUILTIN.len()
                }
                KeyCode::Right | KeyCode::Char(' ') if form.focus == 2 => {
                    form.template = (form.template + 1) % BUILTIN.len()
                }
                KeyCode::Enter => return self.create(ctx),
                _ => {
                    let field = match form.focus {
                        0 => &mut form.id,
                        1 => &mut form.name,
                        _ => return Nav::Stay,
                    };
                    if field.handle(key) {
                        form.error = None;
                    }
                }
            }
            return Nav::Stay;
        }
        match key.code {
            KeyCode::Up | KeyCode::Char('k') => self.selected = self.selected.saturating_sub(1),
            KeyCode::Down | KeyCode::Char('j') => {
                self.selected = (self.selected + 1).min(self.rows.len().saturating_sub(1))
            }
            KeyCode::Char('n') => self.form = Some(NewUserForm::new()),
            KeyCode::Enter => {
                if let Some(r) = self.rows.get(self.selected) {
                    let id = r.id.clone();
                    match ctx
                        .store()
                        .and_then(|s| s.user(&id).map_err(|e| e.to_string()))
                    {
                        Ok(Some(u)) => {
                            ctx.user = Some(u);
                            return Nav::Go(ScreenId::Dashboard);
                        }
                        Ok(None) => self.error = Some(format!("user '{id}' is gone")),
                        Err(e) => self.error = Some(e),
                    }
                }
            }
            KeyCode::Esc => return Nav::Go(ScreenId::Monitor),
            _ => {}
        }
        Nav::Stay
    }

    fn create(&mut self, ctx: &mut Ctx) -> Nav {
        let Some(form) = self.form.as_mut() else {
            return Nav::Stay;
        };
        let id = form.id.value.trim().to_string();
        let name = match form.name.value.trim() {
            "" => id.clone(),
            n => n.to_string(),
        };
        let tname = BUILTIN[form.template].0;
        let result = (|| {
            let t = ProfileTemplate::builtin(tname)
                .ok_or_else(|| format!("built-in template {tname} is invalid"))?;
            let u = User::from_template(&id, &name, &t, now_utc()).map_err(|e| e.to_string())?;
            let store = ctx.store()?;
            store.create_user(&u).map_err(|e| e.to_string())?;
            Ok::<User, String>(u)
        })();
        match result {
            Ok(u) => {
                self.form = None;
                self.refresh(ctx);
                if let Some(i) = self.rows.iter().position(|r| r.id == u.id) {
                    self.selected = i;
                }
            }
            Err(e) => form.error = Some(e),
        }
        Nav::Stay
    }

    fn form_lines(form: &NewUserForm) -> Vec<Line<'static>> {
        let mut lines = vec![
            Line::styled("New user", theme::title()),
            Line::raw(""),
            form.id.line("id (pseudonym)", form.focus == 0),
            form.name.line("display name", form.focus == 1),
        ];
        let mut t = vec![Span::styled(
            format!("{} template: ", if form.focus == 2 { '>' } else { ' ' }),
            if form.focus == 2 {
                theme::title()
            } else {
                theme::dim()
            },
        )];
        for (i, (n, _)) in BUILTIN.iter().enumerate() {
            let style = if i == form.template {
                theme::key()
            } else {
                theme::dim()
            };
            t.push(Span::styled(
                if i == form.template {
                    format!("[{n}]")
                } else {
                    format!(" {n} ")
                },
                style,
            ));
            t.push(Span::raw(" "));
        }
        lines.push(Line::from(t));
        if let Some(tp) = ProfileTemplate::builtin(BUILTIN[form.template].0) {
            let vocab: Vec<String> = tp
                .vocabulary
                .iter()
                .map(|(arm, v)| {
                    let g: Vec<&str> = v
                        .iter()
                        .filter(|g| **g != Gesture::Rest)
                        .map(|g| g.name())
                        .collect();
                    format!("{}: {}", arm.name(), g.join(", "))
                })
                .collect();
            lines.push(Line::styled(
                format!("   {}", vocab.join("; ")),
                theme::dim(),
            ));
        }
        lines.push(Line::raw(""));
        if let Some(e) = &form.error {
            lines.push(Line::styled(e.clone(), theme::bad()));
        }
        lines.push(Line::styled(
            "Tab next field · ←/→ template · Enter create · Esc cancel",
            theme::dim(),
        ));
        lines
    }
}

impl Screen for UsersScreen {
    fn title(&self) -> &'static str {
        "Users"
    }

    fn draw(&self, frame: &mut Frame, area: Rect) {
        let block = Block::bordered().title(Line::styled(" Users ", theme::title()));
        let inner = block.inner(area);
        frame.render_widget(block, area);
        let lines = if let Some(form) = &self.form {
            Self::form_lines(form)
        } else {
            let mut lines = vec![Line::styled(
                format!(
                    "  {:<16} {:<20} {:<18} {}",
                    "id", "name", "template", "MVC refs"
                ),
                theme::dim(),
            )];
            for (i, r) in self.rows.iter().enumerate() {
                let text = format!(
                    "{} {:<16} {:<20} {:<18} {}",
                    if i == self.selected { '>' } else { ' ' },
                    r.id,
                    r.name,
                    r.template,
                    r.mvc_refs
                );
                lines.push(if i == self.selected {
                    Line::styled(text, theme::key())
                } else {
                    Line::raw(text)
                });
            }
            if self.rows.is_empty() && self.error.is_none() {
                lines.push(Line::styled("  no users yet: n creates one", theme::dim()));
            }
            if let Some(e) = &self.error {
                lines.push(Line::styled(e.clone(), theme::bad()));
            }
            lines.push(Line::raw(""));
            lines.push(Line::styled(
                "↑/↓ select · Enter choose · n new user · Esc monitor · ? help",
                theme::dim(),
            ));
            lines
        };
        frame.render_widget(Paragraph::new(lines).wrap(Wrap { trim: false }), inner);
    }

    fn on_key(&self, key: KeyEvent) -> Option<Message> {
        Some(Message::Screen(key))
    }

    fn help(&self) -> &'static [(&'static str, &'static str)] {
        KEYS
    }

    fn captures_text(&self) -> bool {
        self.form.is_some()
    }
}
