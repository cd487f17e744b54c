//! The side view of the manipulator: base, mast, lift carriage, telescoping arm, wrist and
//! gripper, each link's box projected on the base's (y, z) plane, seen from the front with the
//! arm reaching to the right. Lift height, extension, wrist angles and aperture are printed
//! beside it, because a clinician judges "is the cup high enough" in numbers as well as shapes.

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::{Color, Style};
use ratatui::symbols::Marker;
use ratatui::text::Span;
use ratatui::widgets::Widget;
use ratatui::widgets::canvas::{Canvas, Line, Rectangle};

use crate::robot::drawing::side_profile;
use crate::robot::{BasePose, JointState, LinkId, LinkPoses};

/// Bounds around `extent` (m) widened so a metre is as long across as down in `area`
/// (terminal cells are about twice as tall as wide).
fn fit_bounds(extent: ([f64; 2], [f64; 2]), area: Rect) -> ([f64; 2], [f64; 2]) {
    let ([x0, x1], [y0, y1]) = extent;
    let (w, h) = (f64::from(area.width.max(1)), f64::from(area.height.max(1)));
    let (dx, dy) = ((x1 - x0).max(1e-3), (y1 - y0).max(1e-3));
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let (dx, dy) = if dx / w > dy / (2.0 * h) {
        (dx, dx * 2.0 * h / w)
    } else {
        (dy * w / (2.0 * h), dy)
    };
    (
        [cx - dx / 2.0, cx + dx / 2.0],
        [cy - dy / 2.0, cy + dy / 2.0],
    )
}

/// What the side view shows, in metres: across from behind the mast to beyond full reach, up
/// from the floor to above the mast.
const EXTENT: ([f64; 2], [f64; 2]) = ([-0.35, 0.95], [0.0, 1.45]);

fn link_colour(l: LinkId) -> Color {
    match l {
        LinkId::Base | LinkId::Mast => Color::Gray,
        LinkId::Head => Color::LightBlue,
        LinkId::LiftCarriage => Color::Cyan,
        LinkId::ArmTube0
        | LinkId::ArmTube1
        | LinkId::ArmTube2
        | LinkId::ArmTube3
        | LinkId::ArmTube4 => Color::LightCyan,
        LinkId::WristYaw | LinkId::GripperBody => Color::Yellow,
        LinkId::FingerLeft | LinkId::FingerRight => Color::LightYellow,
    }
}

/// The side view.
#[derive(Debug, Clone, Copy)]
pub struct SideView<'a> {
    pub base: &'a BasePose,
    pub links: &'a LinkPoses,
    pub joints: &'a JointState,
}

impl Widget for SideView<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let (xb, yb) = fit_bounds(EXTENT, area);
        // the arm runs to −y in the base frame: mirror so that it reaches right
        let boxes: Vec<(LinkId, [f64; 4])> = side_profile(self.base, self.links)
            .into_iter()
            .map(|(l, pts)| {
                let (mut x0, mut x1, mut z0, mut z1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
                for (y, z) in pts {
                    x0 = x0.min(-y);
                    x1 = x1.max(-y);
                    z0 = z0.min(z);
                    z1 = z1.max(z);
                }
                (l, [x0, z0, x1 - x0, z1 - z0])
            })
            .collect();
        let j = *self.joints;
        Canvas::default()
            .marker(Marker::Braille)
            .x_bounds(xb)
            .y_bounds(yb)
            .paint(move |ctx| {
                ctx.draw(&Line::new(xb[0], 0.0, xb[1], 0.0, Color::DarkGray));
                for (l, [x, y, w, h]) in &boxes {
                    ctx.draw(&Rectangle {
                        x: *x,
                        y: *y,
                        width: *w,
                        height: *h,
                        color: link_colour(*l),
                    });
                }
                let dim = Style::new().fg(Color::Gray);
                let top = yb[1] - 0.02;
                let row = (yb[1] - yb[0]) / f64::from(area.height.max(1));
                let left = xb[0] + 0.02;
                for (k, text) in [
                    format!("lift {:.2} m", j.lift_m),
                    format!("arm  {:.2} m", j.arm_m),
                    format!("grip {:.3} m", j.gripper_m),
                    format!(
                        "yaw {:+.2} pitch {:+.2} roll {:+.2}",
                        j.wrist_yaw_rad, j.wrist_pitch_rad, j.wrist_roll_rad
                    ),
                ]
                .into_iter()
                .enumerate()
                {
                    ctx.print(left, top - k as f64 * row, Span::styled(text, dim));
                }
            })
            .render(area, buf);
    }
}
