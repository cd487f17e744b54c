//! Cutting the filtered stream into overlapping windows and reducing each to per-channel RMS.
//!
//! Window `k` covers samples `[k·stride, k·stride + length)` with `length = round(0.080·fs)` and
//! `stride = round(0.040·fs)` (320 and 160 at 4 kHz). The windower keeps the last `length` squared
//! samples of every channel in a ring, so it works for any rate and any length/stride pair and
//! gives the same windows however the stream is chunked.

use super::SignalError;

/// Window length of the paper's pipeline, seconds.
pub const WINDOW_S: f64 = 0.080;
/// Stride between window starts, seconds.
pub const STRIDE_S: f64 = 0.040;

/// Window geometry in samples for one sample rate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WindowSpec {
    pub length: usize,
    pub stride: usize,
}

impl WindowSpec {
    /// `round(0.080·fs)` / `round(0.040·fs)`; a rate too low for a one-sample stride is an error.
    pub fn for_rate(sample_rate_hz: f64) -> Result<Self, SignalError> {
        if !(sample_rate_hz.is_finite() && sample_rate_hz > 0.0) {
            return Err(SignalError::invalid(
                "sample rate",
                sample_rate_hz,
                "must be a positive number of hertz",
            ));
        }
        let length = (WINDOW_S * sample_rate_hz).round() as usize;
        let stride = (STRIDE_S * sample_rate_hz).round() as usize;
        if stride == 0 || length == 0 {
            return Err(SignalError::invalid(
                "sample rate",
                sample_rate_hz,
                "too low for a 40 ms stride of at least one sample",
            ));
        }
        Ok(WindowSpec { length, stride })
    }
}

/// One window's per-channel RMS, microvolts.
#[derive(Debug, Clone, PartialEq)]
pub struct RmsWindow {
    /// Window number `k` since the start of the stream.
    pub index: u64,
    /// First sample of the window, `k·stride`.
    pub start_sample: u64,
    /// RMS of every channel over the window, µV.
    pub rms_uv: Vec<f32>,
}

/// Streaming windower over filtered, sample-major frames.
///
/// Squares are summed per block of `g = gcd(length, stride)` samples (160 at 4 kHz); a window is
/// the sum of its `length / g` most recent blocks. One multiply-add per sample and a few adds per
/// window, for any rate; the same windows however the stream is chunked.
#[derive(Debug, Clone)]
pub struct Windower {
    spec: WindowSpec,
    n_channels: usize,
    block_len: usize,
    blocks_per_window: usize,
    blocks_per_stride: usize,
    /// Sum of squares of the block being filled.
    acc: Vec<f64>,
    in_block: usize,
    /// `ring[slot * C + c]`: the last `blocks_per_window` block sums.
    ring: Vec<f64>,
    blocks_done: u64,
    n_seen: u64,
    sum: Vec<f64>,
}

fn gcd(a: usize, b: usize) -> usize {
    if b == 0 { a } else { gcd(b, a % b) }
}

impl Windower {
    pub fn new(spec: WindowSpec, n_channels: usize) -> Self {
        let g = gcd(spec.length, spec.stride).max(1);
        let kw = spec.length / g;
        Windower {
            spec,
            n_channels,
            block_len: g,
            blocks_per_window: kw,
            blocks_per_stride: spec.stride / g,
            acc: vec![0.0; n_channels],
            in_block: 0,
            ring: vec![0.0; kw * n_channels],
            blocks_done: 0,
            n_seen: 0,
            sum: vec![0.0; n_channels],
        }
    }

    pub fn spec(&self) -> WindowSpec {
        self.spec
    }

    /// Samples consumed so far.
    pub fn samples_seen(&self) -> u64 {
        self.n_seen
    }

    /// Frames left before the current accumulation block closes (a block is the greatest
    /// common divisor of window length and stride).
    pub fn frames_to_block_end(&self) -> usize {
        self.block_len - self.in_block
    }

    /// The current block's running sums of squares per channel, for a stage that squares its
    /// output as it writes it (see [`Windower::advance`]).
    pub fn block_squares_mut(&mut self) -> &mut [f64] {
        &mut self.acc
    }

    /// Counts `n_frames` whose squares were added to [`Windower::block_squares_mut`] in frame
    /// order (at most [`Windower::frames_to_block_end`]); the same as [`Windower::push`] of
    /// those frames.
    pub fn advance(&mut self, n_frames: usize, mut emit: impl FnMut(RmsWindow)) {
        debug_assert!(n_frames <= self.frames_to_block_end());
        self.in_block += n_frames;
        self.n_seen += n_frames as u64;
        if self.in_block >= self.block_len {
            self.close_block(&mut emit);
        }
    }

    /// Consumes filtered frames; calls `emit` for every window that completes within them.
    pub fn push(&mut self, filtered: &[f64], mut emit: impl FnMut(RmsWindow)) {
        let c = self.n_channels;
        if c == 0 {
            return;
        }
        let mut rest = &filtered[..filtered.len() - filtered.len() % c];
        while !rest.is_empty() {
            // Accumulate up to the end of the current block in one pass.
            let take = (self.frames_to_block_end() * c).min(rest.len());
            let (now, later) = rest.split_at(take);
            for frame in now.chunks_exact(c) {
                for (a, x) in self.acc.iter_mut().zip(frame) {
                    *a += x * x;
                }
            }
            rest = later;
            self.advance(take / c, &mut emit);
        }
    }

    fn close_block(&mut self, emit: &mut impl FnMut(RmsWindow)) {
        let c = self.n_channels;
        let slot = (self.blocks_done % self.blocks_per_window as u64) as usize;
        self.ring[slot * c..(slot + 1) * c].copy_from_slice(&self.acc);
        self.acc.iter_mut().for_each(|a| *a = 0.0);
        self.in_block = 0;
        self.blocks_done += 1;
        let kw = self.blocks_per_window as u64;
        let ks = self.blocks_per_stride as u64;
        if self.blocks_done >= kw && (self.blocks_done - kw).is_multiple_of(ks) {
            let k = (self.blocks_done - kw) / ks;
            self.sum.iter_mut().for_each(|s| *s = 0.0);
            for block in self.ring.chunks_exact(c) {
                for (s, b) in self.sum.iter_mut().zip(block) {
                    *s += b;
                }
            }
            let inv = 1.0 / self.spec.length as f64;
            emit(RmsWindow {
                index: k,
                start_sample: k * self.spec.stride as u64,
                rms_uv: self.sum.iter().map(|s| (s * inv).sqrt() as f32).collect(),
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn geometry_follows_the_rate() {
        assert_eq!(
            WindowSpec::for_rate(4000.0).unwrap(),
            WindowSpec {
                length: 320,
                stride: 160
            }
        );
        assert_eq!(
            WindowSpec::for_rate(2048.0).unwrap(),
            WindowSpec {
                length: 164,
                stride: 82
            }
        );
        assert!(WindowSpec::for_rate(0.0).is_err());
        assert!(WindowSpec::for_rate(-5.0).is_err());
        assert!(WindowSpec::for_rate(10.0).is_err());
    }

    #[test]
    fn rms_of_a_constant_is_the_constant_and_windows_start_on_the_stride() {
        let spec = WindowSpec {
            length: 4,
            stride: 2,
        };
        let mut w = Windower::new(spec, 2);
        let frames: Vec<f64> = (0..10).flat_map(|_| [3.0, -2.0]).collect();
        let mut out = vec![];
        w.push(&frames, |win| out.push(win));
        // windows end at samples 4, 6, 8, 10
        assert_eq!(out.len(), 4);
        assert_eq!(out[3].start_sample, 6);
        assert_eq!(out[0].rms_uv, vec![3.0, 2.0]);
    }
}
