//! A one-line bar for an arm's effort (90th percentile of its channel RMS) with its value in µV.
//!
//! The bar spans the heatmap's colour scale, so a full bar and a yellow grid mean the same level.

use std::fmt::Write;

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::widgets::Widget;

use crate::tui::theme;

/// Partial blocks, in eighths of a cell.
const EIGHTHS: [char; 8] = [' ', '▏', '▎', '▍', '▌', '▋', '▊', '▉'];

/// Effort of one arm.
#[derive(Debug, Clone, Copy)]
pub struct EffortBar<'a> {
    /// Text before the bar, e.g. "effort".
    pub label: &'a str,
    /// Effort, µV; `None` before the first window.
    pub value_uv: Option<f32>,
    /// Effort at a full bar, µV.
    pub full_scale_uv: f32,
}

impl Widget for EffortBar<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let area = area.intersection(buf.area);
        if area.is_empty() {
            return;
        }
        let mut value = String::with_capacity(16);
        match self.value_uv {
            Some(v) if v.is_finite() => {
                let _ = write!(value, " {v:>6.1} µV");
            }
            _ => value.push_str("      – µV"),
        }
        let (x, y) = (area.x, area.y);
        let (x, _) = buf.set_stringn(x, y, self.label, area.width as usize, theme::dim());
        let label_end = if self.label.is_empty() { x } else { x + 1 };
        let value_w = value.chars().count() as u16;
        let right = area.right();
        let bar_w = right.saturating_sub(label_end).saturating_sub(value_w);
        if bar_w >= 3 {
            let frac = match self.value_uv {
                Some(v) if v.is_finite() && self.full_scale_uv > 0.0 => {
                    (v / self.full_scale_uv).clamp(0.0, 1.0)
                }
                _ => 0.0,
            };
            let eighths = (frac * f32::from(bar_w) * 8.0).round() as u32;
            for i in 0..bar_w {
                let filled = eighths.saturating_sub(u32::from(i) * 8).min(8);
                let (ch, style) = match filled {
                    8 => ('█', theme::bar_fill()),
                    0 => ('░', theme::bar_empty()),
                    n => (EIGHTHS[n as usize], theme::bar_fill()),
                };
                if let Some(c) = buf.cell_mut((label_end + i, y)) {
                    c.set_char(ch).set_style(style);
                }
            }
        }
        let over = matches!(self.value_uv, Some(v) if v > self.full_scale_uv);
        let style = if over { theme::warn() } else { theme::title() };
        let vx = right.saturating_sub(value_w).max(label_end);
        buf.set_stringn(vx, y, &value, (right - vx) as usize, style);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(buf: &Buffer) -> String {
        buf.content().iter().map(|c| c.symbol()).collect()
    }

    #[test]
    fn the_bar_fills_in_proportion_and_shows_the_value() {
        let area = Rect::new(0, 0, 30, 1);
        let mut buf = Buffer::empty(area);
        EffortBar {
            label: "effort",
            value_uv: Some(50.0),
            full_scale_uv: 100.0,
        }
        .render(area, &mut buf);
        let s = line(&buf);
        // 13 bar cells at 50 %: six full, a half, six empty
        assert!(s.starts_with("effort ██████▌░░░░░░ "), "{s}");
        assert!(s.ends_with("  50.0 µV"), "{s}");

        let mut buf = Buffer::empty(area);
        EffortBar {
            label: "effort",
            value_uv: None,
            full_scale_uv: 100.0,
        }
        .render(area, &mut buf);
        assert!(line(&buf).ends_with("– µV"));
    }
}
