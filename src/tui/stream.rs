//! What the TUI knows about the stream as a whole: its label and rate, its health and whether
//! it is running, has ended or has failed. Every screen's status bar shows it.

use crate::signal::StreamInfo;
use crate::signal::acquisition::{AcquisitionEvent, StreamHealth};
use crate::tui::event::TICK_PERIOD;

/// Seconds without a window after which a running stream counts as stalled.
pub const STALL_AFTER_S: f64 = 1.0;

/// Where the stream is in its life.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum StreamStatus {
    /// Opened, no window yet.
    Waiting,
    /// Windows are arriving.
    Running,
    /// The source had no more frames (end of a recording).
    Ended,
    /// The source or pipeline failed, with the reason.
    Failed(String),
}

/// The stream as the status bar and monitor show it.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamView {
    /// Label, rate and width, from the source (updated by `Started`).
    pub info: StreamInfo,
    /// Health as of the latest window (or the end of the stream).
    pub health: StreamHealth,
    /// Running, ended or failed.
    pub status: StreamStatus,
    /// Windows the display dropped because the UI fell behind (not lost from the stream).
    pub display_dropped: u64,
    /// Ticks since the last window, to show a stall.
    pub ticks_since_window: u32,
    /// Windows received.
    pub windows: u64,
}

impl StreamView {
    /// A stream that has not delivered anything yet.
    pub fn new(info: StreamInfo) -> Self {
        StreamView {
            health: StreamHealth {
                nominal_rate_hz: info.sample_rate_hz,
                ..Default::default()
            },
            info,
            status: StreamStatus::Waiting,
            display_dropped: 0,
            ticks_since_window: 0,
            windows: 0,
        }
    }

    /// Takes in one acquisition event.
    pub fn apply(&mut self, ev: &AcquisitionEvent) {
        match ev {
            AcquisitionEvent::Started(info) => {
                self.info = info.clone();
                self.health.nominal_rate_hz = info.sample_rate_hz;
            }
            AcquisitionEvent::Window(f) => {
                self.health = f.health;
                self.windows += 1;
                self.ticks_since_window = 0;
                if self.status == StreamStatus::Waiting {
                    self.status = StreamStatus::Running;
                }
            }
            AcquisitionEvent::Quality(_) | AcquisitionEvent::Frames { .. } => {}
            AcquisitionEvent::Ended(h) => {
                self.health = *h;
                self.status = StreamStatus::Ended;
            }
            AcquisitionEvent::Failed(reason) => self.status = StreamStatus::Failed(reason.clone()),
        }
    }

    /// Counts a tick; `true` when the shown stall time changed (a redraw is due).
    pub fn tick(&mut self) -> bool {
        let before = self.stalled_s();
        self.ticks_since_window = self.ticks_since_window.saturating_add(1);
        self.stalled_s() != before
    }

    /// Whole seconds without a window while the stream should be running, if past the threshold.
    pub fn stalled_s(&self) -> Option<u32> {
        if !matches!(self.status, StreamStatus::Running | StreamStatus::Waiting) {
            return None;
        }
        let s = f64::from(self.ticks_since_window) * TICK_PERIOD.as_secs_f64();
        (s >= STALL_AFTER_S).then_some(s as u32)
    }

    /// Measured rate once windows arrive.
    pub fn measured_rate_hz(&self) -> Option<f64> {
        (self.windows > 0 && self.health.measured_rate_hz > 0.0)
            .then_some(self.health.measured_rate_hz)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stream_without_windows_for_a_second_shows_as_stalled_until_one_arrives() {
        let mut s = StreamView::new(StreamInfo {
            sample_rate_hz: 4000.0,
            n_channels: 256,
            label: "x".into(),
        });
        let mut changes = 0;
        for _ in 0..25 {
            changes += usize::from(s.tick());
        }
        assert_eq!(s.stalled_s(), Some(1));
        assert_eq!(changes, 1);
        s.apply(&AcquisitionEvent::Failed("gone".into()));
        assert_eq!(
            s.stalled_s(),
            None,
            "a failed stream is failed, not stalled"
        );
    }
}
