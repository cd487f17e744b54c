//! A depth camera image drawn with half blocks: each cell shows two pixels, the upper as the
//! foreground of `▀` and the lower as the background, so a 40×12-cell panel shows 40×24 pixels.
//! Near is bright and far is dark, as in the depth feeds the user watches; what a pixel hit
//! tints it (the user magenta, objects amber, the robot cyan), so the clinician can tell a cup
//! from the table it stands on without colour images.

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::Color;
use ratatui::widgets::Widget;

use crate::robot::camera::Hit;
use crate::robot::{DepthImage, Kind};

/// Depth at which shading reaches its darkest (m): a room's far wall.
pub const SHADE_FAR_M: f32 = 4.0;

/// The colour of one pixel: the hit's tint scaled by nearness; black where nothing was hit.
pub fn shade(depth_m: f32, hit: Option<Hit>) -> Color {
    if !depth_m.is_finite() {
        return Color::Rgb(0, 0, 0);
    }
    let (r, g, b) = match hit.map(|h| h.kind) {
        Some(Kind::User) => (235, 110, 210),
        Some(Kind::Object) => (255, 190, 40),
        Some(Kind::Robot) => (80, 200, 255),
        Some(Kind::Tape) => (255, 255, 255),
        Some(Kind::Fixture) => (110, 230, 150),
        Some(Kind::Door) => (210, 150, 90),
        Some(Kind::Furniture) => (200, 170, 130),
        Some(Kind::Wheelchair) => (150, 150, 230),
        Some(Kind::Wall) => (205, 205, 205),
        Some(Kind::Floor) | None => (150, 150, 150),
    };
    // brightness falls linearly with depth, never to black (black means "nothing there")
    let k = 0.18 + 0.82 * (1.0 - (depth_m / SHADE_FAR_M).clamp(0.0, 1.0));
    let f = |c: u8| (f32::from(c) * k).round() as u8;
    Color::Rgb(f(r), f(g), f(b))
}

/// The largest `(cells wide, cells high)` inside `area` that keeps the image's aspect (a cell
/// holds one pixel across and two down, and is about twice as tall as wide).
pub fn fit(image_w: usize, image_h: usize, area: Rect) -> (u16, u16) {
    if image_w == 0 || image_h == 0 || area.is_empty() {
        return (0, 0);
    }
    let aspect = image_w as f64 / image_h as f64; // pixels are square on screen
    let by_width = (
        area.width,
        (f64::from(area.width) / aspect / 2.0).round() as u16,
    );
    if by_width.1 <= area.height {
        return (by_width.0, by_width.1.max(1));
    }
    let w = (f64::from(area.height) * 2.0 * aspect).round() as u16;
    (w.clamp(1, area.width), area.height)
}

/// A depth image scaled (nearest pixel) into its area, centred, aspect kept.
#[derive(Debug, Clone, Copy)]
pub struct DepthView<'a> {
    pub image: &'a DepthImage,
}

impl Widget for DepthView<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let area = area.intersection(buf.area);
        let img = self.image;
        let (w, h) = fit(img.width, img.height, area);
        if w == 0 || h == 0 {
            return;
        }
        let x0 = area.x + (area.width - w) / 2;
        let y0 = area.y + (area.height - h) / 2;
        let rows = usize::from(h) * 2;
        let pixel = |cx: usize, py: usize| {
            let sx = (cx * img.width / usize::from(w)).min(img.width - 1);
            let sy = (py * img.height / rows).min(img.height - 1);
            let i = sy * img.width + sx;
            shade(img.depth_m[i], img.hit[i])
        };
        for cy in 0..usize::from(h) {
            for cx in 0..usize::from(w) {
                let top = pixel(cx, 2 * cy);
                let bottom = pixel(cx, 2 * cy + 1);
                if let Some(cell) = buf.cell_mut((x0 + cx as u16, y0 + cy as u16)) {
                    cell.set_char('▀').set_fg(top).set_bg(bottom);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::CameraId;

    #[test]
    fn near_is_brighter_than_far_nothing_is_black_and_kinds_tint() {
        let obj = Some(Hit {
            kind: Kind::Object,
            object: None,
        });
        let lum = |c: Color| match c {
            Color::Rgb(r, g, b) => u32::from(r) + u32::from(g) + u32::from(b),
            _ => unreachable!(),
        };
        assert!(lum(shade(0.3, obj)) > lum(shade(3.0, obj)));
        assert_eq!(shade(f32::INFINITY, None), Color::Rgb(0, 0, 0));
        assert_ne!(shade(1.0, obj), shade(1.0, None));
        assert!(lum(shade(100.0, None)) > 0);
    }

    #[test]
    fn the_image_keeps_its_aspect_and_fills_half_blocks() {
        let img = DepthImage {
            camera: CameraId::Head,
            width: 40,
            height: 20,
            depth_m: vec![1.0; 800],
            hit: vec![None; 800],
        };
        // 40×20 pixels = 40×10 cells; in a tall area the width limits
        assert_eq!(fit(40, 20, Rect::new(0, 0, 40, 30)), (40, 10));
        // in a flat area the height limits: 5 rows = 10 pixels = 20 wide
        assert_eq!(fit(40, 20, Rect::new(0, 0, 40, 5)), (20, 5));
        let mut buf = Buffer::empty(Rect::new(0, 0, 10, 3));
        DepthView { image: &img }.render(buf.area, &mut buf);
        assert_eq!(buf[(0, 1)].symbol(), "▀");
        assert!(matches!(buf[(5, 1)].bg, Color::Rgb(..)));
        // nothing to draw into: no panic
        DepthView { image: &img }.render(Rect::new(0, 0, 0, 0), &mut buf);
    }
}
