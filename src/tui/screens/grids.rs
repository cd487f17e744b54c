//! The two sleeves' heatmaps stacked in a side panel, for the donning and session screens.

use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::text::Line;
use ratatui::widgets::Paragraph;

use crate::signal::CHANNELS_PER_ARM;
use crate::signal::layout::Arm;
use crate::signal::quality::ContactVerdict;
use crate::tui::screens::monitor::AUTO_SCALE_FLOOR_UV;
use crate::tui::theme;
use crate::tui::widgets::{Heatmap, HeatmapGeometry};

/// Columns the panel wants: a 16-column grid at two columns per electrode, plus a margin.
pub const PANEL_WIDTH: u16 = 34;

/// Top of the colour scale for `rms`: its largest finite value, at least the monitor's floor.
pub fn scale_for(rms: &[f32]) -> f32 {
    rms.iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(AUTO_SCALE_FLOOR_UV, f32::max)
}

/// Draws the left arm's grid above the right arm's in `area`, each under a title line.
pub fn draw_arm_grids(frame: &mut Frame, area: Rect, rms: &[f32], verdicts: &[ContactVerdict]) {
    let scale = scale_for(rms);
    let half = area.height / 2;
    for (i, arm) in [Arm::Left, Arm::Right].into_iter().enumerate() {
        let panel = Rect::new(area.x, area.y + i as u16 * half, area.width, half);
        if panel.height < 2 {
            continue;
        }
        let range = arm.index() * CHANNELS_PER_ARM..(arm.index() + 1) * CHANNELS_PER_ARM;
        let bad = verdicts
            .get(range.clone())
            .map(|v| v.iter().filter(|v| **v != ContactVerdict::Ok).count());
        let title = match bad {
            Some(n) => format!("{} arm · {n} faulty", arm.name()),
            None => format!("{} arm", arm.name()),
        };
        frame.render_widget(
            Paragraph::new(Line::styled(title, theme::title())).centered(),
            Rect::new(panel.x, panel.y, panel.width, 1),
        );
        let grid_area = Rect::new(panel.x, panel.y + 1, panel.width, panel.height - 1);
        if let Some(geometry) = HeatmapGeometry::fit(grid_area) {
            frame.render_widget(
                Heatmap {
                    geometry,
                    rms_uv: rms.get(range.clone()).unwrap_or(&[]),
                    verdicts: verdicts.get(range),
                    scale_uv: scale,
                },
                grid_area,
            );
        }
    }
}
