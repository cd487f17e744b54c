//! Writing .rhd files, whole or while a recording session happens.
//!
//! The header (see `emit.rs`) is written at create; each complete block of 128 frames is
//! written as soon as it is full. Intan files hold whole blocks and no sample count, so a
//! partial final block cannot be marked: [`RhdWriter::finish`] pads it by repeating the last
//! frame, and readers see the length rounded up to a multiple of 128. A writer dropped without
//! `finish` keeps only its complete blocks.
//!
//! Samples are quantised to Intan's 0.195 µV steps (round to nearest): the round-trip error is
//! at most 0.0975 µV (plus f32 rounding, < 0.0005 µV) inside −6389.76…+6389.565 µV; values
//! beyond are clamped to the u16 codes 0 and 65535.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use super::emit::{WRITE_VERSION, emit_header};
use super::{AMPLIFIER_UV_PER_BIT, AMPLIFIER_ZERO_CODE};
use crate::signal::SignalError;

/// Samples per block of the version written (2.0 and later).
const SAMPLES_PER_BLOCK: usize = 128;
const _: () = assert!(WRITE_VERSION.0 >= 2);

/// Streaming .rhd writer: header at create, whole blocks as frames arrive.
pub struct RhdWriter {
    path: PathBuf,
    out: BufWriter<File>,
    n_channels: usize,
    /// Codes of frames not yet written, sample-major; fewer than a block's worth.
    pending: Vec<u16>,
    /// Encoded bytes of one block, reused.
    block: Vec<u8>,
    blocks_written: u64,
}

impl RhdWriter {
    /// Creates (truncates) `path` and writes a version 3.0 header for `channel_names`
    /// (custom names; native names are A-000…, 64 per port). Parameters are checked first,
    /// so a bad rate or channel count leaves no file behind.
    pub fn create(
        path: &Path,
        sample_rate_hz: f64,
        channel_names: &[String],
    ) -> Result<Self, SignalError> {
        let header = emit_header(sample_rate_hz, channel_names)?;
        let file = File::create(path).map_err(|e| SignalError::io(path, e))?;
        let mut out = BufWriter::new(file);
        out.write_all(&header)
            .map_err(|e| SignalError::io(path, e))?;
        let n_channels = channel_names.len();
        Ok(RhdWriter {
            path: path.to_path_buf(),
            out,
            n_channels,
            pending: Vec::with_capacity(SAMPLES_PER_BLOCK * n_channels),
            block: Vec::with_capacity(SAMPLES_PER_BLOCK * (4 + 2 * n_channels)),
            blocks_written: 0,
        })
    }

    /// Appends sample-major interleaved frames (µV). The whole call is checked before anything
    /// is kept: a length that is not whole frames or a non-finite value is an error.
    pub fn write_frames(&mut self, frames_uv: &[f32]) -> Result<(), SignalError> {
        check_frames(self.n_channels, frames_uv)?;
        let block_values = SAMPLES_PER_BLOCK * self.n_channels;
        let mut rest = frames_uv;
        while !rest.is_empty() {
            let take = (block_values - self.pending.len()).min(rest.len());
            let (now, later) = rest.split_at(take);
            encode_codes(now, &mut self.pending);
            rest = later;
            if self.pending.len() == block_values {
                self.write_pending_block()?;
            }
        }
        Ok(())
    }

    /// Frames accepted so far (before padding).
    pub fn frames_written(&self) -> u64 {
        self.blocks_written * SAMPLES_PER_BLOCK as u64
            + (self.pending.len() / self.n_channels) as u64
    }

    /// Hands the whole blocks so far to the operating system (no fsync): they survive the
    /// process being killed, not a power cut; [`RhdWriter::finish`] fsyncs.
    pub fn flush(&mut self) -> Result<(), SignalError> {
        let path = &self.path;
        self.out.flush().map_err(|e| SignalError::io(path, e))
    }

    /// Pads the partial last block with copies of the last frame, writes it, flushes and
    /// fsyncs, so the file is complete on disk when this returns.
    pub fn finish(mut self) -> Result<(), SignalError> {
        if !self.pending.is_empty() {
            let last = self.pending[self.pending.len() - self.n_channels..].to_vec();
            while self.pending.len() < SAMPLES_PER_BLOCK * self.n_channels {
                self.pending.extend_from_slice(&last);
            }
            self.write_pending_block()?;
        }
        let path = &self.path;
        self.out.flush().map_err(|e| SignalError::io(path, e))?;
        self.out
            .get_ref()
            .sync_all()
            .map_err(|e| SignalError::io(path, e))
    }

    /// Encodes the first block's worth of `pending` (timestamps, then channel-major codes),
    /// writes it and drops it from `pending` (kept if the write fails).
    fn write_pending_block(&mut self) -> Result<(), SignalError> {
        let block_values = SAMPLES_PER_BLOCK * self.n_channels;
        let first = self.blocks_written * SAMPLES_PER_BLOCK as u64;
        let last = first + SAMPLES_PER_BLOCK as u64 - 1;
        if i32::try_from(last).is_err() {
            return Err(SignalError::invalid(
                "recording length",
                last + 1,
                "samples exceed Intan's i32 sample counter",
            ));
        }
        let c = self.n_channels;
        self.block.clear();
        for t in first..=last {
            self.block.extend_from_slice(&(t as i32).to_le_bytes());
        }
        // Transpose sample-major codes to Intan's channel-major block by index.
        let head = self.block.len();
        self.block.resize(head + 2 * block_values, 0);
        let body = &mut self.block[head..];
        for (t, frame) in self.pending[..block_values].chunks_exact(c).enumerate() {
            for (ch, code) in frame.iter().enumerate() {
                let at = 2 * (ch * SAMPLES_PER_BLOCK + t);
                body[at..at + 2].copy_from_slice(&code.to_le_bytes());
            }
        }
        self.out
            .write_all(&self.block)
            .map_err(|e| SignalError::io(&self.path, e))?;
        self.pending.clear();
        self.blocks_written += 1;
        Ok(())
    }
}

/// Writes a whole recording to `path` (see [`RhdWriter`] for padding and quantisation).
/// The frames are checked before the file is created.
pub fn write_rhd(
    path: &Path,
    sample_rate_hz: f64,
    channel_names: &[String],
    frames_uv: &[f32],
) -> Result<(), SignalError> {
    super::emit::validate(sample_rate_hz, channel_names.len())?;
    check_frames(channel_names.len(), frames_uv)?;
    let mut writer = RhdWriter::create(path, sample_rate_hz, channel_names)?;
    writer.write_frames(frames_uv)?;
    writer.finish()
}

/// Whole frames of finite values, or the reason why not.
fn check_frames(n_channels: usize, frames_uv: &[f32]) -> Result<(), SignalError> {
    if !frames_uv.len().is_multiple_of(n_channels) {
        return Err(SignalError::invalid(
            "frames_uv length",
            frames_uv.len(),
            format!("not a whole number of {n_channels}-channel frames"),
        ));
    }
    // An integer OR-reduction vectorises; the search for the culprit runs only when it finds one.
    let bad = frames_uv
        .iter()
        .fold(0u32, |acc, v| acc | u32::from(!v.is_finite()));
    if bad == 0 {
        return Ok(());
    }
    if let Some(i) = frames_uv.iter().position(|v| !v.is_finite()) {
        return Err(SignalError::invalid(
            "sample",
            frames_uv[i],
            format!(
                "frame {}, channel {} is not finite",
                i / n_channels,
                i % n_channels
            ),
        ));
    }
    Ok(())
}

/// Appends the codes of finite `frames_uv` to `out`, in a loop compiled for AVX-512 or AVX2
/// when the CPU has them (a session's recording is a million values a second).
fn encode_codes(frames_uv: &[f32], out: &mut Vec<u16>) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU supports the features the function is compiled for.
            unsafe { encode_avx512(frames_uv, out) };
            return;
        }
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: as above.
            unsafe { encode_avx2(frames_uv, out) };
            return;
        }
    }
    out.extend(frames_uv.iter().map(|&uv| uv_to_code(uv)));
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2")]
fn encode_avx512(frames_uv: &[f32], out: &mut Vec<u16>) {
    out.extend(frames_uv.iter().map(|&uv| uv_to_code_branchless(uv)));
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn encode_avx2(frames_uv: &[f32], out: &mut Vec<u16>) {
    out.extend(frames_uv.iter().map(|&uv| uv_to_code_branchless(uv)));
}

/// [`uv_to_code`] without branches, so that a loop of it vectorises: the chip's clamped step
/// (`amplifier::adc_step_branchless`; clamping before rounding gives the same code) above
/// 32768. The unchecked conversion is what keeps the loop in vector registers (a saturating
/// `as` is done lane by lane).
#[inline(always)]
fn uv_to_code_branchless(uv: f32) -> u16 {
    let code = crate::signal::amplifier::adc_step_branchless(uv) + f64::from(AMPLIFIER_ZERO_CODE);
    // SAFETY: the step is a whole number in −32768..=32767 even for a NaN, so `code` is one
    // in 0..=65535.
    unsafe { code.to_int_unchecked::<u32>() as u16 }
}

/// µV → amplifier code: nearest 0.195 µV step above 32768, clamped to u16.
pub(crate) fn uv_to_code(uv: f32) -> u16 {
    let steps = crate::signal::amplifier::round_half_away(f64::from(uv) / AMPLIFIER_UV_PER_BIT)
        .saturating_add(i32::from(AMPLIFIER_ZERO_CODE));
    steps.clamp(0, i32::from(u16::MAX)) as u16
}

#[cfg(test)]
mod tests {
    use super::super::read::code_to_uv;
    use super::*;

    #[test]
    fn quantisation_error_is_half_a_step_and_clamps() {
        for i in -20_000..20_000 {
            let uv = i as f32 * 0.3137;
            let back = code_to_uv(uv_to_code(uv));
            assert!((back - uv).abs() <= 0.0975 + 5e-4, "{uv} -> {back}");
        }
        assert_eq!(uv_to_code(0.0), 32768);
        assert_eq!(uv_to_code(-1e6), 0);
        assert_eq!(uv_to_code(1e6), 65535);
        assert!((code_to_uv(0) + 6389.76).abs() < 1e-3);
        assert!((code_to_uv(65535) - 6389.565).abs() < 1e-3);
    }

    proptest::proptest! {
        #[test]
        fn the_branchless_encoder_gives_the_same_codes(uv in -1e5f32..1e5f32) {
            proptest::prop_assert_eq!(uv_to_code_branchless(uv), uv_to_code(uv));
        }
    }

    #[test]
    fn the_vectorised_encoder_matches_at_steps_halves_and_rails() {
        let mut uv = Vec::new();
        for k in -33_000i32..33_000 {
            for frac in [0.0, 0.4999, 0.5, 0.5001, -0.5] {
                uv.push(((k as f64 + frac) * AMPLIFIER_UV_PER_BIT) as f32);
            }
        }
        uv.extend([1e30, -1e30, f32::MAX, f32::MIN]);
        let mut codes = Vec::new();
        encode_codes(&uv, &mut codes);
        let expected: Vec<u16> = uv.iter().map(|&v| uv_to_code(v)).collect();
        assert_eq!(codes, expected);
    }

    #[test]
    fn bad_frames_are_invalid_parameters() {
        let e = check_frames(3, &[0.0; 4]).unwrap_err().to_string();
        assert!(e.contains("3-channel frames"), "{e}");
        let e = check_frames(2, &[0.0, 1.0, f32::NAN, 0.0])
            .unwrap_err()
            .to_string();
        assert!(e.contains("frame 1, channel 0"), "{e}");
        assert!(check_frames(2, &[f32::INFINITY, 0.0]).is_err());
        assert!(check_frames(2, &[]).is_ok());
    }
}
