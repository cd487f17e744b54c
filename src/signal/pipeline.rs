//! Electrode samples → cleaned signal → windows → RMS heatmaps, as one streaming object.
//!
//! The same [`Pipeline`] serves files (batch) and live streams: batch processing is streaming
//! with one big chunk, so the two agree to the last bit however a stream is chunked.

use super::SignalError;
use super::filter::{FilterBank, NOTCH_Q, highpass, notch};
use super::quality::QualityAccumulator;
use super::window::{RmsWindow, WindowSpec, Windower};

/// Frames per processing block: 128 frames of 256 channels in f64 are 256 KiB, within L2.
pub const BLOCK_FRAMES: usize = 128;

/// What the pipeline needs to know about a stream.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PipelineConfig {
    pub sample_rate_hz: f64,
    pub n_channels: usize,
    /// Mains frequency to notch (60 Hz in the Americas, 50 Hz elsewhere); `None` = no notch.
    pub mains_hz: Option<f64>,
}

/// Streaming high-pass → notch → windowed RMS over every channel.
#[derive(Debug, Clone)]
pub struct Pipeline {
    config: PipelineConfig,
    /// High-pass sections, followed by the notch's when `notch` is `None` but a mains frequency
    /// is set: without quality taps the whole cascade runs in one pass (faster, same result).
    highpass: FilterBank,
    notch: Option<FilterBank>,
    has_mains: bool,
    windower: Windower,
    quality: Option<QualityAccumulator>,
    scratch: Vec<f64>,
}

impl Pipeline {
    /// Validates the configuration (rate > 0, corners below Nyquist, at least one channel).
    pub fn new(config: PipelineConfig) -> Result<Self, SignalError> {
        if config.n_channels == 0 {
            return Err(SignalError::invalid(
                "channel count",
                0,
                "must be at least 1",
            ));
        }
        let spec = WindowSpec::for_rate(config.sample_rate_hz)?;
        let mut cascade = highpass(config.sample_rate_hz)?;
        if let Some(f0) = config.mains_hz {
            cascade.push(notch(f0, NOTCH_Q, config.sample_rate_hz)?);
        }
        Ok(Pipeline {
            config,
            highpass: FilterBank::new(cascade, config.n_channels),
            notch: None,
            has_mains: config.mains_hz.is_some(),
            windower: Windower::new(spec, config.n_channels),
            quality: None,
            scratch: Vec::new(),
        })
    }

    /// Also gathers per-channel contact-quality statistics (for the live monitor and donning).
    /// Call before the first [`Pipeline::push`]: the notch then runs as its own stage so that the
    /// high-passed signal can be measured between the two.
    pub fn with_quality(mut self) -> Self {
        if self.has_mains && self.notch.is_none() {
            let sections = self.highpass.sections().to_vec();
            let (hp, nt) = sections.split_at(sections.len() - 1);
            self.highpass = FilterBank::new(hp.to_vec(), self.config.n_channels);
            self.notch = Some(FilterBank::new(nt.to_vec(), self.config.n_channels));
        }
        self.quality = Some(QualityAccumulator::new(
            self.config.n_channels,
            self.has_mains,
        ));
        self
    }

    pub fn config(&self) -> &PipelineConfig {
        &self.config
    }

    pub fn window_spec(&self) -> WindowSpec {
        self.windower.spec()
    }

    /// Samples consumed so far.
    pub fn samples_seen(&self) -> u64 {
        self.windower.samples_seen()
    }

    /// Non-finite input samples per channel since the start.
    pub fn nonfinite_counts(&self) -> &[u64] {
        self.highpass.nonfinite_counts()
    }

    /// The contact-quality statistics gathered since the last [`Pipeline::take_quality`].
    pub fn quality(&self) -> Option<&QualityAccumulator> {
        self.quality.as_ref()
    }

    /// Returns the gathered quality statistics and starts a new span.
    pub fn take_quality(&mut self) -> Option<QualityAccumulator> {
        let fresh = QualityAccumulator::new(self.config.n_channels, self.has_mains);
        self.quality.as_mut().map(|q| std::mem::replace(q, fresh))
    }

    /// Consumes whole frames (sample-major µV); `emit` receives every window completed by them.
    ///
    /// Work goes in blocks of [`BLOCK_FRAMES`] so that every stage runs on data still in cache;
    /// blocking changes nothing in the results (each stage is a per-sample recursion).
    ///
    /// Blocks end where the windower's accumulation blocks do, so the last filter pass adds the
    /// squares for the windowed RMS as it writes each sample (one pass less over the block).
    pub fn push(&mut self, frames: &[f32], mut emit: impl FnMut(RmsWindow)) {
        let c = self.config.n_channels;
        let mut rest = &frames[..frames.len() - frames.len() % c];
        self.scratch.resize(BLOCK_FRAMES * c, 0.0);
        while !rest.is_empty() {
            let n_frames = (rest.len() / c)
                .min(BLOCK_FRAMES)
                .min(self.windower.frames_to_block_end());
            let (block, later) = rest.split_at(n_frames * c);
            rest = later;
            let y = &mut self.scratch[..block.len()];
            // The squares go to whichever stage runs last.
            let squares = Some(self.windower.block_squares_mut());
            let (hp_squares, notch_squares) = match self.notch {
                None => (squares, None),
                Some(_) => (None, squares),
            };
            self.highpass.process_squaring(block, y, hp_squares);
            if let Some(q) = self.quality.as_mut() {
                q.add_raw_and_highpassed(block, y);
            }
            if let Some(nb) = self.notch.as_mut() {
                nb.in_place_squaring(y, notch_squares);
                if let Some(q) = self.quality.as_mut() {
                    q.add_cleaned(y);
                }
            }
            self.windower.advance(n_frames, &mut emit);
        }
    }

    /// Batch form: every window of `frames`.
    pub fn process_all(&mut self, frames: &[f32]) -> Vec<RmsWindow> {
        let mut out = Vec::new();
        self.push(frames, |w| out.push(w));
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> PipelineConfig {
        PipelineConfig {
            sample_rate_hz: 4000.0,
            n_channels: 3,
            mains_hz: Some(60.0),
        }
    }

    #[test]
    fn rejects_impossible_configurations() {
        assert!(
            Pipeline::new(PipelineConfig {
                n_channels: 0,
                ..cfg()
            })
            .is_err()
        );
        assert!(
            Pipeline::new(PipelineConfig {
                sample_rate_hz: 0.0,
                ..cfg()
            })
            .is_err()
        );
        assert!(
            Pipeline::new(PipelineConfig {
                sample_rate_hz: -1.0,
                ..cfg()
            })
            .is_err()
        );
        assert!(
            Pipeline::new(PipelineConfig {
                mains_hz: Some(3000.0),
                ..cfg()
            })
            .is_err()
        );
    }

    #[test]
    fn a_60hz_tone_is_notched_and_a_150hz_tone_passes() {
        let mut p = Pipeline::new(PipelineConfig {
            n_channels: 2,
            ..cfg()
        })
        .unwrap();
        let frames: Vec<f32> = (0..8000)
            .flat_map(|i| {
                let t = i as f64 / 4000.0;
                [
                    (100.0 * (2.0 * std::f64::consts::PI * 60.0 * t).sin()) as f32,
                    (100.0 * (2.0 * std::f64::consts::PI * 150.0 * t).sin()) as f32,
                ]
            })
            .collect();
        let w = p.process_all(&frames);
        let last = w.last().unwrap();
        assert!(last.rms_uv[0] < 1.0, "mains left: {}", last.rms_uv[0]);
        let sine_rms = 100.0 / 2f32.sqrt();
        assert!((last.rms_uv[1] - sine_rms).abs() / sine_rms < 0.02);
    }
}
