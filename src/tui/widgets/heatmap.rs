//! One sleeve's 8x16 electrode grid as a colour heatmap, with contact-verdict marks.
//!
//! It writes straight into the [`Buffer`] (no `String` per cell): at 200x60 the two grids are
//! ~4,600 cells redrawn 25 times a second. Rows are the sleeve's rows (proximal at the top),
//! columns go around the forearm, as in [`crate::signal::layout`].

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::{Color, Modifier};
use ratatui::widgets::Widget;

use crate::signal::layout::{CHANNELS_PER_ARM, GRID_COLS, GRID_ROWS};
use crate::signal::quality::ContactVerdict;
use crate::tui::theme;

/// The letter that marks a channel's verdict in its cell; `None` for a good contact, so the
/// eye goes to the faults only.
pub fn verdict_mark(v: ContactVerdict) -> Option<char> {
    match v {
        ContactVerdict::Ok => None,
        ContactVerdict::Dead => Some('D'),
        ContactVerdict::Saturated => Some('S'),
        ContactVerdict::Noisy => Some('N'),
        ContactVerdict::Mains => Some('M'),
        ContactVerdict::Invalid => Some('?'),
    }
}

/// Every mark with its meaning, for the legend line.
pub const MARK_LEGEND: [(char, &str); 5] = [
    ('D', "dead"),
    ('S', "saturated"),
    ('N', "noisy"),
    ('M', "mains"),
    ('?', "invalid"),
];

/// Where the grid and its cells sit on screen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HeatmapGeometry {
    /// The whole grid, `GRID_COLS * cell_w` by `GRID_ROWS * cell_h`.
    pub grid: Rect,
    /// Columns per electrode.
    pub cell_w: u16,
    /// Rows per electrode.
    pub cell_h: u16,
}

impl HeatmapGeometry {
    /// The largest cells for which the grid fits in `area`, centred horizontally and at the top.
    /// Cells are about twice as wide as tall, which is square on a typical terminal font.
    /// `None` when not even one character per electrode fits.
    pub fn fit(area: Rect) -> Option<Self> {
        let cw_max = area.width / GRID_COLS as u16;
        let ch_max = area.height / GRID_ROWS as u16;
        if cw_max == 0 || ch_max == 0 {
            return None;
        }
        let cell_h = ch_max.min((cw_max / 2).max(1));
        let cell_w = cw_max.min(2 * cell_h + 1);
        let w = cell_w * GRID_COLS as u16;
        let h = cell_h * GRID_ROWS as u16;
        Some(HeatmapGeometry {
            grid: Rect::new(area.x + (area.width - w) / 2, area.y, w, h),
            cell_w,
            cell_h,
        })
    }

    /// The screen cells of channel `ch` (0..128 on the sleeve).
    pub fn cell(&self, ch: usize) -> Rect {
        let row = (ch / GRID_COLS) as u16;
        let col = (ch % GRID_COLS) as u16;
        Rect::new(
            self.grid.x + col * self.cell_w,
            self.grid.y + row * self.cell_h,
            self.cell_w,
            self.cell_h,
        )
    }

    /// Where channel `ch`'s verdict mark is drawn: the middle of its cell.
    pub fn mark_position(&self, ch: usize) -> (u16, u16) {
        let r = self.cell(ch);
        (r.x + (r.width - 1) / 2, r.y + (r.height - 1) / 2)
    }
}

/// The heatmap of one sleeve. `rms_uv` and `verdicts` hold the sleeve's 128 channels; missing
/// values (before the first window) are drawn as "no data".
#[derive(Debug, Clone, Copy)]
pub struct Heatmap<'a> {
    /// Where to draw (from [`HeatmapGeometry::fit`]).
    pub geometry: HeatmapGeometry,
    /// The sleeve's channel RMS, µV, row-major.
    pub rms_uv: &'a [f32],
    /// The sleeve's latest contact verdicts, once there are any.
    pub verdicts: Option<&'a [ContactVerdict]>,
    /// RMS at the top of the colour scale, µV.
    pub scale_uv: f32,
}

impl Widget for Heatmap<'_> {
    fn render(self, _area: Rect, buf: &mut Buffer) {
        for ch in 0..CHANNELS_PER_ARM {
            let value = self.rms_uv.get(ch).copied().unwrap_or(f32::NAN);
            let (fill, mark_fg) = match theme::heat_step(value, self.scale_uv) {
                Some(s) => (theme::heat_fill(s), theme::heat_mark(s)),
                None => (theme::NO_DATA, Color::White),
            };
            let r = self.geometry.cell(ch).intersection(buf.area);
            for y in r.top()..r.bottom() {
                for x in r.left()..r.right() {
                    if let Some(c) = buf.cell_mut((x, y)) {
                        c.reset();
                        c.bg = fill;
                    }
                }
            }
            let mark = self
                .verdicts
                .and_then(|v| v.get(ch).copied())
                .and_then(verdict_mark);
            if let Some(m) = mark
                && let Some(c) = buf.cell_mut(self.geometry.mark_position(ch))
            {
                c.set_char(m);
                c.fg = mark_fg;
                c.modifier = Modifier::BOLD;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_are_about_square_and_fill_the_space_they_get() {
        let g = HeatmapGeometry::fit(Rect::new(0, 0, 36, 8)).unwrap();
        assert_eq!((g.cell_w, g.cell_h), (2, 1));
        assert_eq!(g.grid, Rect::new(2, 0, 32, 8));
        let g = HeatmapGeometry::fit(Rect::new(0, 0, 96, 46)).unwrap();
        assert_eq!((g.cell_w, g.cell_h), (6, 3));
        let g = HeatmapGeometry::fit(Rect::new(0, 0, 200, 9)).unwrap();
        assert_eq!(
            (g.cell_w, g.cell_h),
            (3, 1),
            "short areas keep cells from getting too wide"
        );
        assert!(HeatmapGeometry::fit(Rect::new(0, 0, 15, 8)).is_none());
        assert!(HeatmapGeometry::fit(Rect::new(0, 0, 32, 7)).is_none());
    }

    #[test]
    fn marks_land_in_their_cells_and_good_contacts_stay_unmarked() {
        let area = Rect::new(0, 0, 32, 8);
        let geometry = HeatmapGeometry::fit(area).unwrap();
        let rms = vec![5.0; CHANNELS_PER_ARM];
        let mut verdicts = vec![ContactVerdict::Ok; CHANNELS_PER_ARM];
        verdicts[0] = ContactVerdict::Dead;
        verdicts[17] = ContactVerdict::Saturated;
        verdicts[127] = ContactVerdict::Invalid;
        let mut buf = Buffer::empty(area);
        Heatmap {
            geometry,
            rms_uv: &rms,
            verdicts: Some(&verdicts),
            scale_uv: 10.0,
        }
        .render(area, &mut buf);
        assert_eq!(buf[(0, 0)].symbol(), "D");
        assert_eq!(buf[(2, 1)].symbol(), "S");
        assert_eq!(buf[(30, 7)].symbol(), "?");
        let marks = buf.content().iter().filter(|c| c.symbol() != " ").count();
        assert_eq!(marks, 3);
        let mid = theme::heat_fill(theme::heat_step(5.0, 10.0).unwrap());
        assert!(buf.content().iter().all(|c| c.bg == mid));
    }
}
