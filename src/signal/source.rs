//! The one trait every signal source implements, so the pipeline never knows whether samples
//! come from simulated sleeves, an Intan recording or a raw file.

use super::SignalError;

/// What a stream is: its rate, its width and a human label for the status bar.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamInfo {
    /// Samples per second per channel.
    pub sample_rate_hz: f64,
    /// Channels per frame (256 for two sleeves).
    pub n_channels: usize,
    /// Short description shown to the clinician, e.g. "sim (seed 7)" or a file name.
    pub label: String,
}

/// A source of multichannel EMG in microvolts.
///
/// Frames are sample-major and interleaved: frame `s` is `n_channels` consecutive values
/// (s·C + 0, s·C + 1, …). This is the layout of Intan's amplifier block after transposition and
/// of raw f32 files, and it lets the filter bank run across channels with SIMD.
pub trait SignalSource: Send {
    /// Rate, width and label of the stream.
    fn info(&self) -> &StreamInfo;

    /// Appends up to `max_frames` frames to `out` and returns how many were appended.
    /// `Ok(0)` means the stream has ended (files); live sources always produce frames.
    fn read_frames(&mut self, out: &mut Vec<f32>, max_frames: usize) -> Result<usize, SignalError>;
}
