//! The `?` overlay: every key of the current screen, then the keys that work everywhere.
//!
//! Screens list their keys as static `(key, what it does)` pairs, so the overlay and the screen's
//! key handling are written side by side and cannot drift far apart.

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Clear, Padding, Paragraph, Widget, Wrap};

use crate::tui::theme;

/// A titled group of key bindings.
pub type KeySection<'a> = (&'a str, &'a [(&'static str, &'static str)]);

/// The help overlay, centred over whatever is below.
#[derive(Debug, Clone, Copy)]
pub struct HelpOverlay<'a> {
    /// The screen's name.
    pub title: &'a str,
    /// The screen's keys first, then the global ones.
    pub sections: &'a [KeySection<'a>],
}

impl Widget for HelpOverlay<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let area = area.intersection(buf.area);
        let key_w = self
            .sections
            .iter()
            .flat_map(|(_, keys)| keys.iter())
            .map(|(k, _)| Span::raw(*k).width())
            .max()
            .unwrap_or(0);
        let mut lines = Vec::new();
        let mut text_w = 0;
        for (i, (heading, keys)) in self.sections.iter().enumerate() {
            if i > 0 {
                lines.push(Line::raw(""));
            }
            lines.push(Line::styled(*heading, theme::title()));
            text_w = text_w.max(Span::raw(*heading).width());
            for (k, what) in keys.iter() {
                let pad = key_w - Span::raw(*k).width();
                text_w = text_w.max(2 + key_w + 2 + Span::raw(*what).width());
                lines.push(Line::from(vec![
                    Span::raw("  "),
                    Span::styled(*k, theme::key()),
                    Span::raw(" ".repeat(pad + 2)),
                    Span::raw(*what),
                ]));
            }
        }
        let w = (text_w as u16 + 4).min(area.width);
        let h = (lines.len() as u16 + 2).min(area.height);
        let popup = Rect::new(
            area.x + (area.width - w) / 2,
            area.y + (area.height - h) / 2,
            w,
            h,
        );
        Clear.render(popup, buf);
        let block = Block::bordered()
            .border_style(theme::overlay_border())
            .padding(Padding::horizontal(1))
            .title(Line::styled(
                format!(" Help: {} ", self.title),
                theme::title(),
            ))
            .title_bottom(Line::styled(" Esc or ? closes ", theme::dim()).right_aligned());
        Paragraph::new(lines)
            .wrap(Wrap { trim: false })
            .block(block)
            .render(popup, buf);
    }
}
