//! A one-line text field: printable characters are typed in, Backspace deletes the last one.

use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use ratatui::text::{Line, Span};

use crate::tui::theme;

/// The text of one field.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct TextInput {
    pub value: String,
    /// Most characters the field takes.
    pub max_chars: usize,
}

impl TextInput {
    pub fn new(max_chars: usize) -> Self {
        TextInput {
            value: String::new(),
            max_chars,
        }
    }

    /// Takes a key; `true` when it was an editing key (typed or deleted).
    pub fn handle(&mut self, key: KeyEvent) -> bool {
        if key.modifiers.contains(KeyModifiers::CONTROL)
            || key.modifiers.contains(KeyModifiers::ALT)
        {
            return false;
        }
        match key.code {
            KeyCode::Char(c) if !c.is_control() => {
                if self.value.chars().count() < self.max_chars {
                    self.value.push(c);
                }
                true
            }
            KeyCode::Backspace => {
                self.value.pop();
                true
            }
            _ => false,
        }
    }

    /// `label: value` with a cursor when focused.
    pub fn line(&self, label: &str, focused: bool) -> Line<'static> {
        let mut spans = vec![
            Span::styled(
                format!("{} {label}: ", if focused { '>' } else { ' ' }),
                if focused {
                    theme::title()
                } else {
                    theme::dim()
                },
            ),
            Span::raw(self.value.clone()),
        ];
        if focused {
            spans.push(Span::styled("_", theme::key()));
        }
        Line::from(spans)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn typing_and_backspace_edit_the_value_within_its_limit() {
        let mut t = TextInput::new(3);
        for c in "abcd".chars() {
            t.handle(KeyEvent::new(KeyCode::Char(c), KeyModifiers::NONE));
        }
        assert_eq!(t.value, "abc");
        assert!(t.handle(KeyEvent::new(KeyCode::Backspace, KeyModifiers::NONE)));
        assert_eq!(t.value, "ab");
        assert!(!t.handle(KeyEvent::new(KeyCode::Enter, KeyModifiers::NONE)));
    }
}
