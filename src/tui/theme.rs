//! Colours and styles of the whole TUI, in one place so screens stay consistent and a later
//! high-contrast or light theme only touches this file.
//!
//! Text uses the 16 named ANSI colours (they follow the clinician's terminal palette); only the
//! heatmap uses true colour, because a perceptual map needs more than 16 steps.

use std::sync::LazyLock;

use ratatui::style::{Color, Modifier, Style};

/// Number of steps of the heatmap's colour table.
pub const HEAT_STEPS: usize = 256;

/// Viridis sampled at [`HEAT_STEPS`] points, with the mark colour that contrasts with each step.
struct HeatTable {
    fill: [Color; HEAT_STEPS],
    mark: [Color; HEAT_STEPS],
}

static HEAT: LazyLock<HeatTable> = LazyLock::new(|| {
    let mut fill = [Color::Reset; HEAT_STEPS];
    let mut mark = [Color::Reset; HEAT_STEPS];
    for i in 0..HEAT_STEPS {
        let c = colorous::VIRIDIS.eval_rational(i, HEAT_STEPS);
        fill[i] = Color::Rgb(c.r, c.g, c.b);
        // Relative luminance (sRGB weights, good enough for a black/white choice).
        let lum = 0.2126 * f32::from(c.r) + 0.7152 * f32::from(c.g) + 0.0722 * f32::from(c.b);
        mark[i] = if lum > 128.0 {
            Color::Black
        } else {
            Color::White
        };
    }
    HeatTable { fill, mark }
});

/// Heatmap step for `value` on a `0..=scale` colour scale (values above the scale saturate).
/// `None` for non-finite values, which are drawn in [`NO_DATA`] instead.
pub fn heat_step(value: f32, scale: f32) -> Option<usize> {
    if !value.is_finite() {
        return None;
    }
    let t = if scale > 0.0 { value / scale } else { 0.0 };
    Some(((t.clamp(0.0, 1.0) * (HEAT_STEPS - 1) as f32).round()) as usize)
}

/// Fill colour of heatmap step `step` (viridis: dark purple = low, yellow = high).
pub fn heat_fill(step: usize) -> Color {
    HEAT.fill[step.min(HEAT_STEPS - 1)]
}

/// Black or white, whichever reads better on heatmap step `step`.
pub fn heat_mark(step: usize) -> Color {
    HEAT.mark[step.min(HEAT_STEPS - 1)]
}

/// Fill of a cell without a finite value.
pub const NO_DATA: Color = Color::DarkGray;

/// The status bar: always visible, so it is set apart by a background.
pub fn status_bar() -> Style {
    Style::new().fg(Color::White).bg(Color::Blue)
}

/// Emphasised text inside the status bar.
pub fn status_bar_strong() -> Style {
    status_bar().add_modifier(Modifier::BOLD)
}

/// Titles of panels.
pub fn title() -> Style {
    Style::new().add_modifier(Modifier::BOLD)
}

/// Secondary text: units, orientation hints, key hints.
pub fn dim() -> Style {
    Style::new().fg(Color::DarkGray)
}

/// Key names in hints and the help overlay.
pub fn key() -> Style {
    Style::new().fg(Color::Cyan).add_modifier(Modifier::BOLD)
}

/// Something is fine.
pub fn good() -> Style {
    Style::new().fg(Color::Green)
}

/// Something needs attention but the stream still runs.
pub fn warn() -> Style {
    Style::new().fg(Color::Yellow).add_modifier(Modifier::BOLD)
}

/// The stream failed or a channel is unusable.
pub fn bad() -> Style {
    Style::new().fg(Color::Red).add_modifier(Modifier::BOLD)
}

/// Banner for a failed stream: impossible to miss.
pub fn failure_banner() -> Style {
    Style::new()
        .fg(Color::White)
        .bg(Color::Red)
        .add_modifier(Modifier::BOLD)
}

/// The filled part of an effort bar.
pub fn bar_fill() -> Style {
    Style::new().fg(Color::LightGreen)
}

/// The empty part of an effort bar.
pub fn bar_empty() -> Style {
    Style::new().fg(Color::DarkGray)
}

/// Border of the help overlay.
pub fn overlay_border() -> Style {
    Style::new().fg(Color::Cyan)
}

/// The collision monitor's slow-down zone on the map.
pub const ZONE_SLOW: Color = Color::Yellow;
/// The collision monitor's stop zone on the map.
pub const ZONE_STOP: Color = Color::LightRed;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scale_saturates_and_marks_contrast_with_the_ends_of_viridis() {
        assert_eq!(heat_step(0.0, 10.0), Some(0));
        assert_eq!(heat_step(10.0, 10.0), Some(HEAT_STEPS - 1));
        assert_eq!(heat_step(1e9, 10.0), Some(HEAT_STEPS - 1));
        assert_eq!(heat_step(-1.0, 10.0), Some(0));
        assert_eq!(heat_step(f32::NAN, 10.0), None);
        // viridis starts dark purple and ends bright yellow
        assert_eq!(heat_mark(0), Color::White);
        assert_eq!(heat_mark(HEAT_STEPS - 1), Color::Black);
        assert_ne!(heat_fill(0), heat_fill(HEAT_STEPS - 1));
    }
}
