//! The dashboard's task picker: the eleven tasks with their completion criteria, the selected
//! one highlighted, as a popup over the dashboard.

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::Modifier;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Clear, Padding, Paragraph, Widget, Wrap};

use crate::autonomy::Condition;
use crate::robot::tasks::TaskId;
use crate::tui::theme;

/// The picker with `selected` (an index into [`TaskId::ALL`]) highlighted.
#[derive(Debug, Clone, Copy)]
pub struct TaskPicker {
    pub selected: usize,
    /// The shared autonomy the trial will run with.
    pub autonomy: Condition,
}

impl Widget for TaskPicker {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let area = area.intersection(buf.area);
        let w = area.width.min(100);
        // one line per task, the selected task's criterion (up to two lines), the border
        let h = area.height.min(TaskId::ALL.len() as u16 + 4);
        let popup = Rect::new(
            area.x + (area.width - w) / 2,
            area.y + (area.height - h) / 2,
            w,
            h,
        );
        Clear.render(popup, buf);
        let mut lines = Vec::new();
        for (i, t) in TaskId::ALL.iter().enumerate() {
            let sel = i == self.selected;
            let name = format!(
                "{} {:<22}{}",
                if sel { "▶" } else { " " },
                t.name(),
                if t.is_practice() { " practice" } else { "" }
            );
            lines.push(Line::from(Span::styled(
                name,
                if sel {
                    theme::key().add_modifier(Modifier::REVERSED)
                } else {
                    theme::title()
                },
            )));
            if sel {
                lines.push(Line::styled(format!("    {}", t.criterion()), theme::dim()));
            }
        }
        let block = Block::bordered()
            .border_style(theme::overlay_border())
            .padding(Padding::horizontal(1))
            .title(Line::styled(
                format!(" Live task: choose · autonomy {} ", self.autonomy),
                theme::title(),
            ))
            .title_bottom(
                Line::styled(
                    " ↑/↓ choose · a autonomy · Enter start · Esc close ",
                    theme::dim(),
                )
                .right_aligned(),
            );
        Paragraph::new(lines)
            .wrap(Wrap { trim: false })
            .block(block)
            .render(popup, buf);
    }
}
