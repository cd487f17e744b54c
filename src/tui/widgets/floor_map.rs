//! The top-down map of the home: every footprint (walls, furniture, the user, fixtures, objects,
//! the robot's links) outlined on a braille `Canvas`, the robot's heading as an arrow, and the
//! movable objects named. The home is drawn at one scale in x and y (a cell is about twice as
//! tall as wide), so distances on screen are true.

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::Color;
use ratatui::symbols::Marker;
use ratatui::text::Span;
use ratatui::widgets::Widget;
use ratatui::widgets::canvas::{Canvas, Context, Line};

use crate::robot::drawing::Footprint;
use crate::robot::{BasePose, Kind};

/// Length of the heading arrow (m).
const ARROW_M: f64 = 0.45;

/// The map, filling its area.
#[derive(Debug, Clone, Copy)]
pub struct FloorMap<'a> {
    pub footprints: &'a [Footprint],
    pub base: BasePose,
    /// Lidar hits, world (x, y) metres.
    pub lidar: &'a [(f64, f64)],
    /// Room navigation's path ahead, world (x, y) metres (empty: none).
    pub path: &'a [(f64, f64)],
    /// The collision monitor's zones (world corners) with their colours.
    pub zones: &'a [([(f64, f64); 4], Color)],
}

/// Outline colour of a kind of thing.
pub fn kind_colour(kind: Kind) -> Color {
    match kind {
        Kind::Wall => Color::Gray,
        Kind::Furniture => Color::Yellow,
        Kind::Wheelchair => Color::Magenta,
        Kind::User => Color::LightMagenta,
        Kind::Door => Color::LightYellow,
        Kind::Fixture => Color::Green,
        Kind::Object => Color::LightRed,
        Kind::Tape => Color::White,
        Kind::Robot => Color::LightCyan,
        Kind::Floor => Color::DarkGray,
    }
}

/// World bounds `([x0, x1], [y0, y1])` that show `footprints` whole at equal scale in an area
/// of `w`×`h` cells (a cell counts as 1 wide and 2 tall).
pub fn fit_bounds(footprints: &[Footprint], w: u16, h: u16) -> ([f64; 2], [f64; 2]) {
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for (x, y) in footprints.iter().flat_map(|f| f.polygon.iter()) {
        x0 = x0.min(*x);
        x1 = x1.max(*x);
        y0 = y0.min(*y);
        y1 = y1.max(*y);
    }
    if x0 > x1 {
        return ([0.0, 1.0], [0.0, 1.0]);
    }
    let (cw, ch) = (f64::from(w.max(1)), 2.0 * f64::from(h.max(1)));
    let m_per_unit = ((x1 - x0) / cw).max((y1 - y0) / ch).max(1e-6);
    let (mx, my) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let (hx, hy) = (cw * m_per_unit / 2.0, ch * m_per_unit / 2.0);
    ([mx - hx, mx + hx], [my - hy, my + hy])
}

fn outline(ctx: &mut Context, f: &Footprint) {
    let c = kind_colour(f.kind);
    let n = f.polygon.len();
    for i in 0..n {
        let (a, b) = (f.polygon[i], f.polygon[(i + 1) % n]);
        ctx.draw(&Line::new(a.0, a.1, b.0, b.1, c));
    }
}

fn centre(f: &Footprint) -> (f64, f64) {
    let n = f.polygon.len().max(1) as f64;
    let (sx, sy) = f
        .polygon
        .iter()
        .fold((0.0, 0.0), |(sx, sy), (x, y)| (sx + x, sy + y));
    (sx / n, sy / n)
}

impl Widget for FloorMap<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let (xb, yb) = fit_bounds(self.footprints, area.width, area.height);
        Canvas::default()
            .marker(Marker::Braille)
            .x_bounds(xb)
            .y_bounds(yb)
            .paint(|ctx| {
                // the home first, the robot drawn last so nothing hides it
                for f in self.footprints.iter().filter(|f| f.kind != Kind::Robot) {
                    outline(ctx, f);
                }
                ctx.draw(&ratatui::widgets::canvas::Points {
                    coords: self.lidar,
                    color: Color::Red,
                });
                for w in self.path.windows(2) {
                    ctx.draw(&Line::new(w[0].0, w[0].1, w[1].0, w[1].1, Color::Cyan));
                }
                for (corners, colour) in self.zones {
                    for i in 0..4 {
                        let (a, b) = (corners[i], corners[(i + 1) % 4]);
                        ctx.draw(&Line::new(a.0, a.1, b.0, b.1, *colour));
                    }
                }
                ctx.layer();
                for f in self.footprints.iter().filter(|f| f.kind == Kind::Robot) {
                    outline(ctx, f);
                }
                let b = self.base;
                let (hx, hy) = (b.heading_rad.cos(), b.heading_rad.sin());
                let (tx, ty) = (b.x_m + ARROW_M * hx, b.y_m + ARROW_M * hy);
                ctx.draw(&Line::new(b.x_m, b.y_m, tx, ty, Color::LightGreen));
                for side in [-0.5f64, 0.5] {
                    let a = b.heading_rad + std::f64::consts::PI + side;
                    let (ax, ay) = (tx + 0.15 * a.cos(), ty + 0.15 * a.sin());
                    ctx.draw(&Line::new(tx, ty, ax, ay, Color::LightGreen));
                }
                for f in self.footprints {
                    if matches!(f.kind, Kind::Object) || f.name == "user-head" {
                        let (x, y) = centre(f);
                        let label = if f.kind == Kind::User {
                            "user"
                        } else {
                            &f.name
                        };
                        ctx.print(x, y, Span::styled(label.to_string(), kind_colour(f.kind)));
                    }
                }
            })
            .render(area, buf);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(x: f64, y: f64, s: f64) -> Footprint {
        Footprint {
            name: "wall".into(),
            kind: Kind::Wall,
            polygon: vec![(x, y), (x + s, y), (x + s, y + s / 2.0), (x, y + s / 2.0)],
            z_m: (0.0, 2.5),
        }
    }

    #[test]
    fn bounds_keep_one_scale_and_contain_the_home() {
        let home = [square(0.0, 0.0, 10.0)];
        let (xb, yb) = fit_bounds(&home, 80, 20);
        assert!(xb[0] <= 0.0 && xb[1] >= 10.0 && yb[0] <= 0.0 && yb[1] >= 5.0);
        let per_col = (xb[1] - xb[0]) / 80.0;
        let per_half_row = (yb[1] - yb[0]) / 40.0;
        assert!((per_col - per_half_row).abs() < 1e-9);
        assert_eq!(fit_bounds(&[], 10, 10), ([0.0, 1.0], [0.0, 1.0]));
    }
}
