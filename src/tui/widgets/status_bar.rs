//! The always-visible status line: who and which day, what the source is, and whether the
//! stream is healthy (rate, dropped and non-finite samples, running/ended/failed).
//!
//! When the line is too narrow, the least important items go first (the help hint, the
//! display-dropped count, the measured rate), then the source label is shortened with "…"; user,
//! day, nominal rate, dropped and non-finite samples and the stream state always stay.

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::Style;
use ratatui::text::{Line, Span};
use ratatui::widgets::Widget;

use crate::tui::stream::{StreamStatus, StreamView};
use crate::tui::theme;

const SEPARATOR: &str = " │ ";
const SEPARATOR_WIDTH: usize = 3;
/// The source label is never shortened below this many characters.
const MIN_LABEL_CHARS: usize = 8;

/// The status line for one user, day and stream.
#[derive(Debug, Clone, Copy)]
pub struct StatusBar<'a> {
    /// Whose session this is.
    pub user: &'a str,
    /// The session's day, e.g. "2026-12-14".
    pub day: &'a str,
    /// Source, rate, health and state of the stream.
    pub stream: &'a StreamView,
}

struct Item {
    text: String,
    style: Style,
    /// 0: never dropped; higher goes first.
    drop_rank: u8,
    /// Follows the previous item after a space instead of a separator.
    glued: bool,
}

impl StatusBar<'_> {
    fn items(&self) -> Vec<Item> {
        let s = self.stream;
        let h = &s.health;
        let mut items = Vec::with_capacity(9);
        let item = |text: String, style: Style, drop_rank: u8| Item {
            text,
            style,
            drop_rank,
            glued: false,
        };
        items.push(item(self.user.to_string(), theme::status_bar_strong(), 0));
        items.push(item(self.day.to_string(), theme::status_bar(), 0));
        items.push(item(s.info.label.clone(), theme::status_bar(), 0));
        items.push(item(
            format!("{:.0} Hz", h.nominal_rate_hz),
            theme::status_bar(),
            0,
        ));
        if let Some(m) = s.measured_rate_hz() {
            let mut style = theme::status_bar();
            if (m - h.nominal_rate_hz).abs() > 0.02 * h.nominal_rate_hz {
                style = style.patch(theme::warn());
            }
            items.push(Item {
                glued: true,
                ..item(format!("(meas {m:.0})"), style, 1)
            });
        }
        let dropped_style = if h.dropped_samples > 0 {
            theme::status_bar().patch(theme::warn())
        } else {
            theme::status_bar()
        };
        items.push(item(
            format!("dropped {}", h.dropped_samples),
            dropped_style,
            0,
        ));
        if h.nonfinite_samples > 0 {
            items.push(item(
                format!("non-finite {}", h.nonfinite_samples),
                theme::status_bar().patch(theme::bad()),
                0,
            ));
        }
        if s.display_dropped > 0 {
            items.push(item(
                format!("display dropped {}", s.display_dropped),
                theme::status_bar(),
                2,
            ));
        }
        let (badge, style) = match (&s.status, s.stalled_s()) {
            (_, Some(secs)) => (format!("no data {secs} s"), theme::warn()),
            (StreamStatus::Waiting, None) => ("waiting".into(), theme::status_bar()),
            (StreamStatus::Running, None) => ("● live".into(), theme::status_bar_strong()),
            (StreamStatus::Ended, None) => ("stream ended".into(), theme::warn()),
            (StreamStatus::Failed(_), None) => ("FAILED".into(), theme::failure_banner()),
        };
        items.push(item(badge, theme::status_bar().patch(style), 0));
        items.push(item("? help".into(), theme::status_bar(), 3));
        items
    }
}

fn width(items: &[Item]) -> usize {
    let text: usize = items
        .iter()
        .map(|i| Span::raw(i.text.as_str()).width())
        .sum();
    let gaps: usize = items
        .iter()
        .skip(1)
        .map(|i| if i.glued { 1 } else { SEPARATOR_WIDTH })
        .sum();
    1 + text + gaps
}

impl Widget for StatusBar<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let area = area.intersection(buf.area);
        if area.is_empty() {
            return;
        }
        buf.set_style(area, theme::status_bar());
        let max = area.width as usize;
        let mut items = self.items();
        while width(&items) > max {
            let Some((i, _)) = items
                .iter()
                .enumerate()
                .filter(|(_, it)| it.drop_rank > 0)
                .max_by_key(|(_, it)| it.drop_rank)
            else {
                break;
            };
            items.remove(i);
        }
        let over = width(&items).saturating_sub(max);
        if over > 0 {
            let label = &mut items[2].text;
            let keep = label
                .chars()
                .count()
                .saturating_sub(over + 1)
                .max(MIN_LABEL_CHARS);
            if keep < label.chars().count() {
                *label = label.chars().take(keep).chain(['…']).collect();
            }
        }
        let mut spans = Vec::with_capacity(items.len() * 2 + 1);
        spans.push(Span::styled(" ", theme::status_bar()));
        for (i, it) in items.iter().enumerate() {
            if i > 0 {
                let gap = if it.glued { " " } else { SEPARATOR };
                spans.push(Span::styled(gap, theme::status_bar()));
            }
            spans.push(Span::styled(it.text.as_str(), it.style));
        }
        buf.set_line(area.x, area.y, &Line::from(spans), area.width);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::signal::StreamInfo;

    fn render(stream: &StreamView, w: u16) -> String {
        let area = Rect::new(0, 0, w, 1);
        let mut buf = Buffer::empty(area);
        StatusBar {
            user: "demo",
            day: "2026-12-14",
            stream,
        }
        .render(area, &mut buf);
        buf.content().iter().map(|c| c.symbol()).collect()
    }

    #[test]
    fn a_long_source_label_is_shortened_before_anything_important_goes() {
        let mut s = StreamView::new(StreamInfo {
            sample_rate_hz: 4000.0,
            n_channels: 256,
            label: "session_2026-12-14_left_and_right_sleeves_take_3.rhd (Intan RHD 3.0)".into(),
        });
        s.health.nonfinite_samples = 12;
        s.display_dropped = 3;
        let line = render(&s, 80);
        for want in [
            "demo",
            "2026-12-14",
            "session_",
            "…",
            "4000 Hz",
            "dropped 0",
            "non-finite 12",
        ] {
            assert!(line.contains(want), "{want:?} missing in {line:?}");
        }
        assert!(!line.contains("help"));
        s.health.nonfinite_samples = 0;
        let line = render(&s, 64);
        assert!(
            line.contains("dropped 0") && line.contains("waiting"),
            "{line:?}"
        );
        s.health.nonfinite_samples = 12;
        let line = render(&s, 200);
        assert!(
            line.contains("take_3.rhd")
                && line.contains("display dropped 3")
                && line.contains("? help")
        );
    }
}
