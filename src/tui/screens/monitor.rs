//! The signal monitor: what the sleeves pick up right now.
//!
//! Per arm an 8x16 heatmap of channel RMS (refreshed with every 40 ms window) with each
//! electrode's latest contact verdict marked in its cell, the arm's effort as a bar, and below
//! them the stream's health, the colour scale, the mark legend and — with simulated sleeves — the
//! simulated participant's current gesture and effort, which keys here steer.
//!
//! The colour scale is shared by both arms so they can be compared. In auto mode it follows a
//! smoothed maximum over the channels with good contact (a dead or noisy electrode would
//! otherwise set the scale for everyone): it rises quickly so strong activity does not clip for
//! long and falls slowly so the picture does not pump. A fixed scale (`s`, adjusted with `[`/`]`)
//! lets a clinician compare gestures at one gain.

use std::fmt::Write;

use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use ratatui::Frame;
use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::Style;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph, Widget, Wrap};

use crate::gesture::Gesture;
use crate::signal::acquisition::AcquisitionEvent;
use crate::signal::layout::{Arm, GRID_ROWS};
use crate::signal::quality::ContactVerdict;
use crate::signal::sim::{ArmCommand, Donning, SimControl};
use crate::tui::app::Message;
use crate::tui::screens::Screen;
use crate::tui::stream::{StreamStatus, StreamView};
use crate::tui::theme;
use crate::tui::widgets::{EffortBar, Heatmap, HeatmapGeometry, MARK_LEGEND};

/// Lowest top of the auto colour scale, µV: a resting arm (a few µV of amplifier and electrode
/// noise) then stays dark instead of being stretched to look active.
pub const AUTO_SCALE_FLOOR_UV: f32 = 10.0;
/// Share of the gap closed per window when the maximum rises (fast: ~2 windows).
const AUTO_ATTACK: f32 = 0.5;
/// Share of the gap closed per window when the maximum falls (slow: ~1 s at 25 windows/s).
const AUTO_RELEASE: f32 = 0.04;
/// Fixed scales offered by `[` and `]`, µV.
pub const FIXED_SCALES_UV: [f32; 11] = [
    5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0, 2000.0, 5000.0, 10000.0,
];
/// Effort step of the `+`/`-` keys, % MVC.
pub const EFFORT_STEP_PCT: f64 = 5.0;
/// Effort a simulated gesture starts at when cycled to from 0 % (otherwise nothing would show).
pub const DEFAULT_GESTURE_EFFORT_PCT: f64 = 30.0;

/// Rows of the info panel below the heatmaps, borders included, when there is room.
const INFO_HEIGHT: u16 = 8;
/// Lines of an arm panel besides the grid: two borders, the proximal and distal labels, effort.
const PANEL_EXTRA_ROWS: u16 = 5;
/// Columns left of the grid for row numbers.
const ROW_LABEL_COLS: u16 = 2;

/// Keys of the monitor with real sleeves or a recording.
const KEYS: &[(&str, &str)] = &[
    ("s", "switch colour scale: auto (smoothed max) / fixed"),
    ("[ ]", "lower / raise the fixed scale"),
];

/// Keys of the monitor with simulated sleeves.
const SIM_KEYS: &[(&str, &str)] = &[
    ("s", "switch colour scale: auto (smoothed max) / fixed"),
    ("[ ]", "lower / raise the fixed scale"),
    ("g / G", "simulated gesture: next / previous (both arms)"),
    ("+ / -", "simulated effort ±5 % MVC"),
    ("r", "re-don the sleeves (new random shift)"),
    ("f", "demo contact faults on / off"),
];

/// What the monitor's keys ask for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MonitorMsg {
    /// Auto scale ↔ fixed scale.
    ToggleScale,
    /// Next fixed scale up (switches to fixed).
    ScaleUp,
    /// Next fixed scale down (switches to fixed).
    ScaleDown,
    /// Simulated participant: next gesture in the catalog.
    NextGesture,
    /// Simulated participant: previous gesture.
    PrevGesture,
    /// Simulated effort +5 % MVC.
    EffortUp,
    /// Simulated effort −5 % MVC.
    EffortDown,
    /// Simulated sleeves taken off and put on again, landing differently.
    Redon,
    /// Simulated demo contact faults on/off (same placement).
    ToggleFaults,
}

/// How RMS maps to colour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ScaleMode {
    /// Top of the scale follows the smoothed maximum.
    Auto,
    /// Top of the scale fixed at this many µV.
    Fixed(f32),
}

/// Steering of the simulated participant and sleeves from the monitor's keys.
///
/// The control is shared with the simulated source on the acquisition thread; setting it takes
/// effect from the source's next block.
#[derive(Debug, Clone)]
pub struct SimSteering {
    control: SimControl,
    launch_seed: u64,
    donning_seed: u64,
    donnings: u32,
    faults: bool,
}

impl SimSteering {
    /// `seed` is the simulation's seed; the sleeves are assumed donned with
    /// `Donning::random(seed)` and, if `faults`, its demo faults (as the CLI does).
    pub fn new(control: SimControl, seed: u64, faults: bool) -> Self {
        SimSteering {
            control,
            launch_seed: seed,
            donning_seed: seed,
            donnings: 0,
            faults,
        }
    }

    /// The shared control (for tests and other screens).
    pub fn control(&self) -> &SimControl {
        &self.control
    }

    /// Whether the demo contact faults are on.
    pub fn faults(&self) -> bool {
        self.faults
    }

    /// Re-donnings since launch.
    pub fn donnings(&self) -> u32 {
        self.donnings
    }

    /// Seed of the current donning.
    pub fn donning_seed(&self) -> u64 {
        self.donning_seed
    }

    fn cycle_gesture(&self, forward: bool) {
        let cmd = self.control.get(Arm::Left);
        let n = Gesture::ALL.len();
        let i = cmd.gesture.index();
        let gesture = Gesture::ALL[if forward {
            (i + 1) % n
        } else {
            (i + n - 1) % n
        }];
        let effort_pct = if cmd.effort_pct <= 0.0 && gesture != Gesture::Rest {
            DEFAULT_GESTURE_EFFORT_PCT
        } else {
            cmd.effort_pct
        };
        self.control.set_both(ArmCommand {
            gesture,
            effort_pct,
        });
    }

    fn change_effort(&self, delta: f64) {
        let cmd = self.control.get(Arm::Left);
        self.control.set_both(ArmCommand {
            gesture: cmd.gesture,
            effort_pct: (cmd.effort_pct + delta).clamp(0.0, 100.0),
        });
    }

    fn donning(&self) -> Donning {
        let d = Donning::random(self.donning_seed);
        if self.faults {
            d.with_demo_faults(self.donning_seed)
        } else {
            d
        }
    }

    fn redon(&mut self) {
        self.donnings += 1;
        self.donning_seed = mix_seed(self.launch_seed, self.donnings);
        self.control.redon(self.donning());
    }

    fn toggle_faults(&mut self) {
        self.faults = !self.faults;
        self.control.redon(self.donning());
    }
}

/// A well-spread seed for the `n`-th re-donning (splitmix64 finaliser).
fn mix_seed(seed: u64, n: u32) -> u64 {
    let mut z = seed.wrapping_add(u64::from(n).wrapping_mul(0x9e37_79b9_7f4a_7c15));
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Where the monitor's parts go in its area.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MonitorLayout {
    /// The left and right arm panels (borders included), in [`Arm::index`] order.
    pub panels: [Rect; 2],
    /// Each arm's grid, when it fits.
    pub grids: [Option<HeatmapGeometry>; 2],
    /// Stream health, scale, legend, simulation and keys.
    pub info: Rect,
}

impl MonitorLayout {
    /// Splits `area`: two arm panels side by side (left arm left), the info panel below.
    /// Cells grow with the area (staying about square); the info panel gets what the panels
    /// leave, up to the lines it can use.
    pub fn new(area: Rect) -> Self {
        let [left, right] =
            Layout::horizontal([Constraint::Ratio(1, 2), Constraint::Ratio(1, 2)]).areas(area);
        let grid_w = left
            .width
            .min(right.width)
            .saturating_sub(2 + ROW_LABEL_COLS);
        let grid_h_max = area
            .height
            .saturating_sub(INFO_HEIGHT + PANEL_EXTRA_ROWS)
            .max(GRID_ROWS as u16);
        let probe = HeatmapGeometry::fit(Rect::new(0, 0, grid_w, grid_h_max));
        let grid_h = probe.map_or(GRID_ROWS as u16, |g| g.grid.height);
        let panel_h = (grid_h + PANEL_EXTRA_ROWS).min(area.height);
        let panels = [left, right].map(|p| Rect {
            height: panel_h,
            ..p
        });
        let grids = panels.map(|p| {
            let inner = Rect::new(
                p.x + 1 + ROW_LABEL_COLS,
                p.y + 2,
                p.width.saturating_sub(2 + ROW_LABEL_COLS),
                grid_h.min(p.height.saturating_sub(PANEL_EXTRA_ROWS)),
            );
            HeatmapGeometry::fit(inner)
        });
        // Room for a wrapped failure message; more would only be blank on a big terminal.
        let info_h = (area.height - panel_h).min(INFO_HEIGHT + 2);
        let info = Rect::new(area.x, area.y + panel_h, area.width, info_h);
        MonitorLayout {
            panels,
            grids,
            info,
        }
    }
}

/// The signal monitor's state: the latest window, verdicts, stream view and colour scale.
#[derive(Debug, Clone)]
pub struct MonitorScreen {
    stream: StreamView,
    /// Latest window's RMS, 256 channels (left arm first); empty before the first window.
    rms_uv: Vec<f32>,
    effort_uv: [Option<f32>; 2],
    verdicts: Option<Vec<ContactVerdict>>,
    scale: ScaleMode,
    auto_scale_uv: f32,
    sim: Option<SimSteering>,
}

impl MonitorScreen {
    /// A monitor with no window yet; `sim` enables the simulation keys.
    pub fn new(stream: StreamView, sim: Option<SimSteering>) -> Self {
        MonitorScreen {
            stream,
            rms_uv: Vec::new(),
            effort_uv: [None; 2],
            verdicts: None,
            scale: ScaleMode::Auto,
            auto_scale_uv: AUTO_SCALE_FLOOR_UV,
            sim,
        }
    }

    /// Takes in one acquisition event.
    pub fn on_acquisition(&mut self, ev: &AcquisitionEvent) {
        self.stream.apply(ev);
        match ev {
            AcquisitionEvent::Window(f) => {
                self.rms_uv.clear();
                self.rms_uv.extend_from_slice(&f.window.rms_uv);
                for arm in Arm::BOTH {
                    self.effort_uv[arm.index()] = f.effort_uv.get(arm.index()).copied();
                }
                self.follow_max();
            }
            AcquisitionEvent::Quality(v) => {
                let first = self.verdicts.is_none();
                self.verdicts = Some(v.clone());
                if first {
                    // Until now bad contacts (and filter start-up) could hold the scale up.
                    self.auto_scale_uv = self.good_max_uv().max(AUTO_SCALE_FLOOR_UV);
                }
            }
            _ => {}
        }
    }

    /// Counts a tick; `true` when something shown changed.
    pub fn on_tick(&mut self) -> bool {
        self.stream.tick()
    }

    /// Records how many windows the display dropped.
    pub fn on_display_dropped(&mut self, n: u64) {
        self.stream.display_dropped = n;
    }

    /// Acts on a monitor message.
    pub fn apply(&mut self, msg: MonitorMsg) {
        match msg {
            MonitorMsg::ToggleScale => {
                self.scale = match self.scale {
                    ScaleMode::Auto => ScaleMode::Fixed(nearest_fixed(self.auto_scale_uv)),
                    ScaleMode::Fixed(_) => ScaleMode::Auto,
                }
            }
            MonitorMsg::ScaleUp | MonitorMsg::ScaleDown => {
                let up = msg == MonitorMsg::ScaleUp;
                let from = self.scale_uv();
                let next = if up {
                    FIXED_SCALES_UV.iter().copied().find(|&s| s > from * 1.001)
                } else {
                    FIXED_SCALES_UV
                        .iter()
                        .rev()
                        .copied()
                        .find(|&s| s < from * 0.999)
                };
                let fallback = if up {
                    FIXED_SCALES_UV[FIXED_SCALES_UV.len() - 1]
                } else {
                    FIXED_SCALES_UV[0]
                };
                self.scale = ScaleMode::Fixed(next.unwrap_or(fallback));
            }
            MonitorMsg::NextGesture => self.with_sim(|s| s.cycle_gesture(true)),
            MonitorMsg::PrevGesture => self.with_sim(|s| s.cycle_gesture(false)),
            MonitorMsg::EffortUp => self.with_sim(|s| s.change_effort(EFFORT_STEP_PCT)),
            MonitorMsg::EffortDown => self.with_sim(|s| s.change_effort(-EFFORT_STEP_PCT)),
            MonitorMsg::Redon => self.with_sim(SimSteering::redon),
            MonitorMsg::ToggleFaults => self.with_sim(SimSteering::toggle_faults),
        }
    }

    fn with_sim(&mut self, f: impl FnOnce(&mut SimSteering)) {
        if let Some(s) = self.sim.as_mut() {
            f(s);
        }
    }

    /// The simulation steering, when the source is simulated.
    pub fn sim(&self) -> Option<&SimSteering> {
        self.sim.as_ref()
    }

    pub(crate) fn sim_mut(&mut self) -> Option<&mut SimSteering> {
        self.sim.as_mut()
    }

    /// How RMS maps to colour now.
    pub fn scale_mode(&self) -> ScaleMode {
        self.scale
    }

    /// Top of the colour scale now, µV.
    pub fn scale_uv(&self) -> f32 {
        match self.scale {
            ScaleMode::Auto => self.auto_scale_uv,
            ScaleMode::Fixed(v) => v,
        }
    }

    /// The stream as this screen shows it.
    pub fn stream(&self) -> &StreamView {
        &self.stream
    }

    /// Channels of `arm` whose latest verdict is not ok; `None` before the first verdict.
    pub fn non_ok(&self, arm: Arm) -> Option<usize> {
        let v = self.verdicts.as_ref()?;
        Some(v.get(arm.channels()).map_or(0, |s| {
            s.iter().filter(|v| **v != ContactVerdict::Ok).count()
        }))
    }

    /// Moves the auto scale towards this window's maximum over good contacts.
    fn follow_max(&mut self) {
        let target = self.good_max_uv().max(AUTO_SCALE_FLOOR_UV);
        let a = if target > self.auto_scale_uv {
            AUTO_ATTACK
        } else {
            AUTO_RELEASE
        };
        self.auto_scale_uv += a * (target - self.auto_scale_uv);
    }

    /// Largest RMS of the latest window over channels not judged bad (all before any verdict).
    fn good_max_uv(&self) -> f32 {
        let mut max = 0.0f32;
        for (ch, &v) in self.rms_uv.iter().enumerate() {
            let good = self
                .verdicts
                .as_ref()
                .and_then(|vs| vs.get(ch))
                .is_none_or(|v| *v == ContactVerdict::Ok);
            if good && v.is_finite() {
                max = max.max(v);
            }
        }
        max
    }

    fn draw_arm(&self, buf: &mut Buffer, arm: Arm, panel: Rect, geometry: Option<HeatmapGeometry>) {
        let name = match arm {
            Arm::Left => " Left arm ",
            Arm::Right => " Right arm ",
        };
        let (count, count_style) = match self.non_ok(arm) {
            None => ("contacts: checking… ".to_string(), theme::dim()),
            Some(0) => ("all contacts ok ".to_string(), theme::good()),
            Some(n) => (format!("{n} non-ok "), theme::bad()),
        };
        let block = Block::bordered().title(Line::from(vec![
            Span::styled(name, theme::title()),
            Span::styled("· ", theme::dim()),
            Span::styled(count, count_style),
        ]));
        let inner = block.inner(panel);
        block.render(panel, buf);
        if inner.is_empty() {
            return;
        }
        let line = |y: u16| Rect::new(inner.x, y, inner.width, 1).intersection(inner);
        let header = line(inner.y);
        Line::styled("↑ proximal", theme::dim()).render(header, buf);
        if header.width >= 30 {
            Line::styled("col 0 → 15 around", theme::dim())
                .right_aligned()
                .render(header, buf);
        }
        let Some(g) = geometry else {
            return;
        };
        let channels = arm.channels();
        let rms = self.rms_uv.get(channels.clone()).unwrap_or(&[]);
        let verdicts = self.verdicts.as_ref().and_then(|v| v.get(channels));
        Heatmap {
            geometry: g,
            rms_uv: rms,
            verdicts,
            scale_uv: self.scale_uv(),
        }
        .render(g.grid, buf);
        if g.grid.x >= inner.x + ROW_LABEL_COLS {
            for row in 0..GRID_ROWS {
                let y = g.grid.y + row as u16 * g.cell_h + (g.cell_h - 1) / 2;
                if let Some(c) = buf.cell_mut((g.grid.x - ROW_LABEL_COLS, y)) {
                    c.set_char(char::from(b'0' + row as u8))
                        .set_style(theme::dim());
                }
            }
        }
        if rms.is_empty() {
            let msg = match self.stream.status {
                StreamStatus::Failed(_) => " no data: stream failed ",
                _ => " waiting for the stream… ",
            };
            let y = g.grid.y + g.grid.height / 2;
            Line::styled(msg, theme::warn())
                .centered()
                .render(Rect::new(g.grid.x, y, g.grid.width, 1), buf);
        }
        let footer = line(g.grid.bottom());
        Line::styled("↓ distal", theme::dim()).render(footer, buf);
        let effort = line(g.grid.bottom() + 1);
        EffortBar {
            label: "effort p90",
            value_uv: self.effort_uv[arm.index()],
            full_scale_uv: self.scale_uv(),
        }
        .render(effort, buf);
    }

    fn info_lines(&self) -> Vec<Line<'static>> {
        let mut lines = Vec::with_capacity(8);
        let s = &self.stream;
        let h = &s.health;
        let mut state: Vec<Span<'static>> = Vec::with_capacity(4);
        match (&s.status, s.stalled_s()) {
            (StreamStatus::Failed(reason), _) => {
                lines.push(Line::styled(
                    format!(" ✖ STREAM FAILED: {reason} "),
                    theme::failure_banner(),
                ));
            }
            (StreamStatus::Ended, _) => {
                lines.push(Line::styled(
                    " ■ STREAM ENDED: the source has no more samples ",
                    theme::warn(),
                ));
            }
            (_, Some(secs)) => {
                state.push(Span::styled(format!("no data for {secs} s"), theme::warn()))
            }
            (StreamStatus::Waiting, None) => {
                state.push(Span::styled("waiting for the first window", theme::dim()))
            }
            (StreamStatus::Running, None) => state.push(Span::styled("● live", theme::good())),
        }
        let mut rate = String::with_capacity(64);
        let _ = write!(rate, "{:.0} Hz nominal", h.nominal_rate_hz);
        match s.measured_rate_hz() {
            Some(m) => {
                let _ = write!(rate, ", {m:.1} Hz measured");
            }
            None => rate.push_str(", measured –"),
        }
        if !state.is_empty() {
            state.push(Span::styled(" · ", theme::dim()));
        }
        state.push(Span::raw(rate));
        state.push(Span::raw(format!(" · {} samples", h.samples)));
        lines.push(Line::from(state));
        let count = |label: &'static str, n: u64, bad: Style| -> [Span<'static>; 2] {
            [
                Span::styled(label, theme::dim()),
                Span::styled(n.to_string(), if n > 0 { bad } else { Style::new() }),
            ]
        };
        let mut counts = Vec::with_capacity(8);
        counts.extend(count("dropped ", h.dropped_samples, theme::warn()));
        counts.push(Span::raw(" · "));
        counts.extend(count("non-finite ", h.nonfinite_samples, theme::bad()));
        counts.push(Span::raw(" · "));
        counts.extend(count("display dropped ", s.display_dropped, theme::warn()));
        lines.push(Line::from(counts));

        let mut scale = vec![Span::styled("colour 0 ", theme::dim())];
        for i in 0..12 {
            let step = i * (theme::HEAT_STEPS - 1) / 11;
            scale.push(Span::styled(" ", Style::new().bg(theme::heat_fill(step))));
        }
        let mode = match self.scale {
            ScaleMode::Auto => "auto, smoothed max (s: fixed)",
            ScaleMode::Fixed(_) => "fixed ([ ] adjust, s: auto)",
        };
        scale.push(Span::styled(
            format!(" {:.0} µV", self.scale_uv()),
            theme::title(),
        ));
        scale.push(Span::styled(format!("  {mode}"), theme::dim()));
        lines.push(Line::from(scale));

        let mut legend = vec![Span::styled("marks ", theme::dim())];
        for (m, what) in MARK_LEGEND {
            legend.push(Span::styled(m.to_string(), theme::key()));
            legend.push(Span::raw(format!(" {what}  ")));
        }
        legend.push(Span::styled("(blank = ok)", theme::dim()));
        lines.push(Line::from(legend));

        if let Some(sim) = &self.sim {
            let (l, r) = (sim.control.get(Arm::Left), sim.control.get(Arm::Right));
            let mut spans = vec![Span::styled("sim participant ", theme::dim())];
            let cmd = |c: ArmCommand| format!("{} {:.0} % MVC", c.gesture.name(), c.effort_pct);
            if l == r {
                spans.push(Span::styled(cmd(l), theme::title()));
            } else {
                spans.push(Span::styled(
                    format!("L {} / R {}", cmd(l), cmd(r)),
                    theme::title(),
                ));
            }
            spans.push(Span::raw(format!(
                " · faults {} · donning #{}",
                if sim.faults { "on" } else { "off" },
                sim.donnings
            )));
            lines.push(Line::from(spans));
        }

        let hints: &[(&str, &str)] = if self.sim.is_some() {
            &[
                ("g/G", "gesture"),
                ("+/-", "effort"),
                ("r", "re-don"),
                ("f", "faults"),
                ("s", "scale"),
                ("?", "help"),
                ("q", "quit"),
            ]
        } else {
            &[
                ("s", "scale"),
                ("[ ]", "adjust"),
                ("?", "help"),
                ("q", "quit"),
            ]
        };
        let mut keys = Vec::with_capacity(hints.len() * 2);
        for (k, what) in hints {
            keys.push(Span::styled(*k, theme::key()));
            keys.push(Span::styled(format!(" {what}  "), theme::dim()));
        }
        lines.push(Line::from(keys));
        lines
    }
}

/// The smallest fixed scale at or above `uv` (the largest if none is).
fn nearest_fixed(uv: f32) -> f32 {
    FIXED_SCALES_UV
        .iter()
        .copied()
        .find(|&s| s >= uv * 0.999)
        .unwrap_or(FIXED_SCALES_UV[FIXED_SCALES_UV.len() - 1])
}

impl Screen for MonitorScreen {
    fn title(&self) -> &'static str {
        "Signal monitor"
    }

    fn draw(&self, frame: &mut Frame, area: Rect) {
        let layout = MonitorLayout::new(area);
        let buf = frame.buffer_mut();
        for arm in Arm::BOTH {
            let i = arm.index();
            self.draw_arm(buf, arm, layout.panels[i], layout.grids[i]);
        }
        let block = Block::bordered().title(Span::styled(" Stream ", theme::title()));
        Paragraph::new(self.info_lines())
            .wrap(Wrap { trim: false })
            .block(block)
            .render(layout.info, buf);
    }

    fn on_key(&self, key: KeyEvent) -> Option<Message> {
        if key
            .modifiers
            .intersects(KeyModifiers::CONTROL | KeyModifiers::ALT)
        {
            return None;
        }
        let msg = match key.code {
            KeyCode::Char('s') => MonitorMsg::ToggleScale,
            KeyCode::Char(']') => MonitorMsg::ScaleUp,
            KeyCode::Char('[') => MonitorMsg::ScaleDown,
            _ if self.sim.is_none() => return None,
            KeyCode::Char('g') => MonitorMsg::NextGesture,
            KeyCode::Char('G') => MonitorMsg::PrevGesture,
            KeyCode::Char('+' | '=') => MonitorMsg::EffortUp,
            KeyCode::Char('-' | '_') => MonitorMsg::EffortDown,
            KeyCode::Char('r') => MonitorMsg::Redon,
            KeyCode::Char('f') => MonitorMsg::ToggleFaults,
            _ => return None,
        };
        Some(Message::Monitor(msg))
    }

    fn help(&self) -> &'static [(&'static str, &'static str)] {
        if self.sim.is_some() { SIM_KEYS } else { KEYS }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::signal::StreamInfo;
    use crate::signal::acquisition::{MonitorFrame, StreamHealth};
    use crate::signal::window::RmsWindow;

    fn screen() -> MonitorScreen {
        MonitorScreen::new(
            StreamView::new(StreamInfo {
                sample_rate_hz: 4000.0,
                n_channels: 256,
                label: "t".into(),
            }),
            None,
        )
    }

    fn frame(rms: Vec<f32>) -> AcquisitionEvent {
        AcquisitionEvent::Window(MonitorFrame {
            window: RmsWindow {
                index: 0,
                start_sample: 0,
                rms_uv: rms,
            },
            effort_uv: vec![1.0, 1.0],
            health: StreamHealth::default(),
        })
    }

    #[test]
    fn the_auto_scale_rises_fast_falls_slowly_and_ignores_bad_contacts() {
        let mut m = screen();
        let mut rms = vec![5.0f32; 256];
        rms[3] = 100.0;
        for _ in 0..10 {
            m.on_acquisition(&frame(rms.clone()));
        }
        assert!((m.scale_uv() - 100.0).abs() < 1.0, "{}", m.scale_uv());
        m.on_acquisition(&frame(vec![5.0; 256]));
        assert!(m.scale_uv() > 90.0, "falls slowly: {}", m.scale_uv());
        // channel 3 judged noisy: it no longer holds the scale up
        let mut v = vec![ContactVerdict::Ok; 256];
        v[3] = ContactVerdict::Noisy;
        m.on_acquisition(&AcquisitionEvent::Quality(v));
        assert_eq!(
            m.scale_uv(),
            AUTO_SCALE_FLOOR_UV,
            "the first verdict snaps the scale"
        );
        for _ in 0..200 {
            m.on_acquisition(&frame(rms.clone()));
        }
        assert!(
            (m.scale_uv() - AUTO_SCALE_FLOOR_UV).abs() < 0.5,
            "{}",
            m.scale_uv()
        );
        assert_eq!(m.non_ok(Arm::Left), Some(1));
        assert_eq!(m.non_ok(Arm::Right), Some(0));
    }

    #[test]
    fn fixed_scales_step_through_the_ladder_and_stop_at_its_ends() {
        let mut m = screen();
        m.apply(MonitorMsg::ToggleScale);
        assert_eq!(m.scale_mode(), ScaleMode::Fixed(10.0));
        m.apply(MonitorMsg::ScaleUp);
        assert_eq!(m.scale_uv(), 20.0);
        for _ in 0..20 {
            m.apply(MonitorMsg::ScaleDown);
        }
        assert_eq!(m.scale_uv(), 5.0);
        m.apply(MonitorMsg::ToggleScale);
        assert_eq!(m.scale_mode(), ScaleMode::Auto);
    }

    #[test]
    fn layout_grows_cells_with_the_terminal_and_keeps_the_left_arm_left() {
        let small = MonitorLayout::new(Rect::new(0, 1, 80, 23));
        let g = small.grids[0].unwrap();
        assert_eq!((g.cell_w, g.cell_h), (2, 1));
        assert!(small.panels[0].x < small.panels[1].x);
        assert!(small.info.height >= INFO_HEIGHT);
        let big = MonitorLayout::new(Rect::new(0, 1, 200, 59));
        let g = big.grids[1].unwrap();
        assert!(g.cell_w >= 5 && g.cell_h >= 2, "{g:?}");
        assert!(big.panels[1].contains(g.grid.as_position()));
    }

    #[test]
    fn redonning_changes_the_seed_and_fault_toggling_keeps_it() {
        let sim =
            crate::signal::sim::SimulatedSleeves::new(crate::signal::sim::SleevesConfig::demo(7))
                .unwrap();
        let mut s = SimSteering::new(sim.control(), 7, true);
        s.toggle_faults();
        assert_eq!((s.donning_seed(), s.faults()), (7, false));
        s.redon();
        s.redon();
        assert_eq!(s.donnings(), 2);
        assert_ne!(s.donning_seed(), 7);
        assert_ne!(mix_seed(7, 1), mix_seed(7, 2));
    }
}
