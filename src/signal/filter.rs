//! The cleaning filters: a 20 Hz high-pass against motion artefact and drift, and a mains notch.
//!
//! *Design* is delegated: the Butterworth sections come from `sci-rs` (a port of
//! `scipy.signal.butter(..., output='sos')`), the notch from the closed form of
//! `scipy.signal.iirnotch`. *Running* them is ours: [`FilterBank`] steps every channel of a
//! sample-major frame through the same cascade of transposed direct-form II biquads in lockstep,
//! so the inner loop runs across channels and vectorises (AVX-512, or AVX2 + FMA, chosen at run
//! time from what the CPU has). No
//! crate offers a multichannel biquad cascade laid out that way, and per-channel scalar filtering
//! (e.g. `sci_rs::sosfilt_item`) is several times slower. State is `f64` so that a 20 Hz pole
//! 0.03 from the unit circle keeps scipy's float64 accuracy.
//!
//! The arithmetic per section is the same as scipy's `sosfilt` and `lfilter` (DF-II transposed),
//! zero initial state, so a file processed here matches scipy to ~1e-12 relative.

use sci_rs::signal::filter::design::{
    DigitalFilter, FilterBandType, FilterOutputType, Sos, butter_dyn,
};

use super::SignalError;

/// Default high-pass corner, from the paper's pipeline.
pub const HIGHPASS_HZ: f64 = 20.0;
/// Butterworth order of the high-pass.
pub const HIGHPASS_ORDER: usize = 4;
/// Quality factor of the mains notch (scipy's `iirnotch(f0, Q=30)`).
pub const NOTCH_Q: f64 = 30.0;

/// One second-order section, normalised so that `a0 = 1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Biquad {
    pub b: [f64; 3],
    /// `a[0]` is 1.
    pub a: [f64; 3],
}

impl From<&Sos<f64>> for Biquad {
    fn from(s: &Sos<f64>) -> Self {
        Biquad {
            b: [s.b[0] / s.a[0], s.b[1] / s.a[0], s.b[2] / s.a[0]],
            a: [1.0, s.a[1] / s.a[0], s.a[2] / s.a[0]],
        }
    }
}

fn check_band(name: &'static str, f_hz: f64, sample_rate_hz: f64) -> Result<(), SignalError> {
    if !(sample_rate_hz.is_finite() && sample_rate_hz > 0.0) {
        return Err(SignalError::invalid(
            "sample rate",
            sample_rate_hz,
            "must be a positive number of hertz",
        ));
    }
    if !(f_hz.is_finite() && f_hz > 0.0 && f_hz < sample_rate_hz / 2.0) {
        return Err(SignalError::invalid(
            name,
            f_hz,
            format!(
                "must lie between 0 and the Nyquist frequency ({} Hz)",
                sample_rate_hz / 2.0
            ),
        ));
    }
    Ok(())
}

/// Butterworth design in sections, as `scipy.signal.butter(order, wn, btype, fs=fs, output='sos')`.
pub fn butterworth(
    order: usize,
    band: FilterBandType,
    corners_hz: &[f64],
    sample_rate_hz: f64,
) -> Result<Vec<Biquad>, SignalError> {
    for &f in corners_hz {
        check_band("filter corner", f, sample_rate_hz)?;
    }
    match butter_dyn(
        order,
        corners_hz.to_vec(),
        Some(band),
        Some(false),
        Some(FilterOutputType::Sos),
        Some(sample_rate_hz),
    ) {
        DigitalFilter::Sos(f) => Ok(f.sos.iter().map(Biquad::from).collect()),
        _ => Err(SignalError::invalid(
            "filter design",
            format!("{order} {corners_hz:?}"),
            "sci-rs did not return second-order sections",
        )),
    }
}

/// The 4th-order 20 Hz Butterworth high-pass of the pipeline.
pub fn highpass(sample_rate_hz: f64) -> Result<Vec<Biquad>, SignalError> {
    butterworth(
        HIGHPASS_ORDER,
        FilterBandType::Highpass,
        &[HIGHPASS_HZ],
        sample_rate_hz,
    )
}

/// A second-order IIR notch, the closed form of `scipy.signal.iirnotch(f0, q, fs)`:
/// bandwidth `f0/q` at −3 dB, unity gain far from `f0`.
pub fn notch(f0_hz: f64, q: f64, sample_rate_hz: f64) -> Result<Biquad, SignalError> {
    check_band("mains frequency", f0_hz, sample_rate_hz)?;
    if !(q.is_finite() && q > 0.0) {
        return Err(SignalError::invalid("notch Q", q, "must be positive"));
    }
    let w0 = 2.0 * f0_hz / sample_rate_hz; // as a fraction of Nyquist, scipy's convention
    let bw = w0 / q * std::f64::consts::PI;
    let w0 = w0 * std::f64::consts::PI;
    // scipy: gb = 1/sqrt(2); beta = sqrt(1 - gb²)/gb * tan(bw/2) = tan(bw/2).
    let beta = (bw / 2.0).tan();
    let gain = 1.0 / (1.0 + beta);
    let c = w0.cos();
    Ok(Biquad {
        b: [gain, -2.0 * gain * c, gain],
        a: [1.0, -2.0 * gain * c, 2.0 * gain - 1.0],
    })
}

/// The pipeline's cascade: high-pass sections, then (optionally) the mains notch.
pub fn emg_cascade(sample_rate_hz: f64, mains_hz: Option<f64>) -> Result<Vec<Biquad>, SignalError> {
    let mut s = highpass(sample_rate_hz)?;
    if let Some(f0) = mains_hz {
        s.push(notch(f0, NOTCH_Q, sample_rate_hz)?);
    }
    Ok(s)
}

/// A cascade of biquads applied to every channel of a sample-major stream, with per-channel state.
///
/// Non-finite input samples never reach the state: the channel's last finite value is held in
/// their place and the event is counted in [`FilterBank::nonfinite_counts`], so one NaN from a
/// flaky electrode cannot poison every later output of that channel.
#[derive(Debug, Clone)]
pub struct FilterBank {
    sections: Vec<Biquad>,
    n_channels: usize,
    /// `z0[s * C + c]`, `z1[s * C + c]`: the two delay registers of section `s`, channel `c`.
    z0: Vec<f64>,
    z1: Vec<f64>,
    held: Vec<f64>,
    nonfinite: Vec<u64>,
}

impl FilterBank {
    pub fn new(sections: Vec<Biquad>, n_channels: usize) -> Self {
        let n = sections.len() * n_channels;
        FilterBank {
            sections,
            n_channels,
            z0: vec![0.0; n],
            z1: vec![0.0; n],
            held: vec![0.0; n_channels],
            nonfinite: vec![0; n_channels],
        }
    }

    pub fn n_channels(&self) -> usize {
        self.n_channels
    }

    pub fn sections(&self) -> &[Biquad] {
        &self.sections
    }

    /// Non-finite input samples seen per channel since creation (or the last reset).
    pub fn nonfinite_counts(&self) -> &[u64] {
        &self.nonfinite
    }

    /// Clears the non-finite counters (the filter state is kept).
    pub fn reset_nonfinite_counts(&mut self) {
        self.nonfinite.iter_mut().for_each(|n| *n = 0);
    }

    /// Filters whole frames of `input` into `output` (same length, a multiple of the channel count).
    pub fn process(&mut self, input: &[f32], output: &mut [f64]) {
        self.process_squaring(input, output, None);
    }

    /// [`FilterBank::process`], also adding each output sample's square to its channel's entry
    /// of `squares` (frame by frame, as a windowed RMS would after it: the same sums to the bit,
    /// without reading the output again).
    pub fn process_squaring(
        &mut self,
        input: &[f32],
        output: &mut [f64],
        squares: Option<&mut [f64]>,
    ) {
        debug_assert_eq!(input.len(), output.len());
        debug_assert_eq!(input.len() % self.n_channels.max(1), 0);
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx512f") {
                // SAFETY: the CPU supports the features the function is compiled for.
                unsafe { self.process_avx512(input, output, squares) };
                return;
            }
            if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
                // SAFETY: as above.
                unsafe { self.process_avx2(input, output, squares) };
                return;
            }
        }
        self.process_generic(input, output, squares);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx2,fma")]
    fn process_avx512(&mut self, input: &[f32], output: &mut [f64], squares: Option<&mut [f64]>) {
        self.process_generic(input, output, squares)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn process_avx2(&mut self, input: &[f32], output: &mut [f64], squares: Option<&mut [f64]>) {
        self.process_generic(input, output, squares)
    }

    #[inline(always)]
    fn process_generic(&mut self, input: &[f32], output: &mut [f64], squares: Option<&mut [f64]>) {
        let c = self.n_channels;
        if c == 0 {
            return;
        }
        let n_frames = input.len() / c;
        let n = n_frames * c;
        // An integer OR-reduction vectorises (a float sum would not: it must keep its order).
        let bad = input[..n]
            .iter()
            .fold(0u32, |acc, x| acc | u32::from(!x.is_finite()));
        for (y, x) in output[..n].iter_mut().zip(&input[..n]) {
            *y = *x as f64;
        }
        if bad != 0 {
            // Rare path: hold each bad sample at its channel's last finite input.
            for f in 0..n_frames {
                for ch in 0..c {
                    if !input[f * c + ch].is_finite() {
                        self.nonfinite[ch] += 1;
                        let prev = (0..f)
                            .rev()
                            .map(|g| input[g * c + ch])
                            .find(|v| v.is_finite());
                        output[f * c + ch] = prev.map_or(self.held[ch], f64::from);
                    }
                }
            }
        }
        run_tiled(
            &self.sections,
            (&mut self.z0, &mut self.z1),
            &mut output[..n],
            c,
            squares,
        );
        // Remember each channel's last finite input for the next call.
        if n_frames > 0 {
            for ch in 0..c {
                if let Some(v) = (0..n_frames)
                    .rev()
                    .map(|g| input[g * c + ch])
                    .find(|v| v.is_finite())
                {
                    self.held[ch] = v as f64;
                }
            }
        }
    }

    /// Filters frames in place, for a second stage whose input is already finite; adds the
    /// output's squares to `squares` when given, as [`FilterBank::process_squaring`] does.
    pub fn in_place_squaring(&mut self, data: &mut [f64], squares: Option<&mut [f64]>) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx512f") {
                // SAFETY: the CPU supports the features the function is compiled for.
                unsafe { self.in_place_avx512(data, squares) };
                return;
            }
            if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
                // SAFETY: as above.
                unsafe { self.in_place_avx2(data, squares) };
                return;
            }
        }
        self.in_place_generic(data, squares);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx2,fma")]
    fn in_place_avx512(&mut self, data: &mut [f64], squares: Option<&mut [f64]>) {
        self.in_place_generic(data, squares)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn in_place_avx2(&mut self, data: &mut [f64], squares: Option<&mut [f64]>) {
        self.in_place_generic(data, squares)
    }

    #[inline(always)]
    fn in_place_generic(&mut self, data: &mut [f64], squares: Option<&mut [f64]>) {
        let c = self.n_channels;
        if c == 0 {
            return;
        }
        let n = data.len() - data.len() % c;
        run_tiled(
            &self.sections,
            (&mut self.z0, &mut self.z1),
            &mut data[..n],
            c,
            squares,
        );
    }
}

/// Sections run together on one tile of channels (their states fit in registers).
const SECTIONS_PER_PASS: usize = 4;
/// Channels per tile: two AVX-512 (four AVX2) vectors per section. Measured on the 2-vCPU guest
/// (A/B runs, best of 30): 16 gives 13.3 ms per 10 s of 256 channels, against 15.6 (8),
/// 14.6–15.6 (32) and 15.6–18.2 (64); wider tiles spill their state out of registers. With
/// fused multiply-adds (Zen 4, 2026-12-21) 32 was no better: 13.8 against 13.4–13.7 ms.
const TILE: usize = 16;

/// Every frame through every section, into `data`. Channels go in tiles of [`TILE`], frames
/// inner, so that each tile's filter state stays in registers for the whole block — the state
/// is loaded and stored once per call instead of once per sample, which is what makes the
/// cascade compute-bound rather than store-bound. Each tile runs up to [`SECTIONS_PER_PASS`]
/// sections per pass over the block; the last pass also adds each output's square to
/// `squares[channel]` when given. (Reading the f32 input in the first pass instead of
/// converting it in a pass of its own was measured slower: 16.7–17.0 against 14.8–15.3 ms per
/// 10 s of 256 channels — the strided first reads lose the sequential pass's prefetching.)
#[inline(always)]
fn run_tiled(
    sections: &[Biquad],
    (z0, z1): (&mut [f64], &mut [f64]),
    data: &mut [f64],
    c: usize,
    mut squares: Option<&mut [f64]>,
) {
    let full = c / TILE * TILE;
    let passes = sections.len().div_ceil(SECTIONS_PER_PASS);
    for (g, group) in sections.chunks(SECTIONS_PER_PASS).enumerate() {
        let first = g * SECTIONS_PER_PASS;
        let mut sq = if g + 1 == passes {
            squares.as_deref_mut()
        } else {
            None
        };
        let mut tile = Tile {
            group,
            first,
            z0: &mut *z0,
            z1: &mut *z1,
            c,
        };
        for t0 in (0..full).step_by(TILE) {
            match sq.as_deref_mut() {
                Some(q) => tile.run::<TILE, true>(t0, data, &mut q[t0..]),
                None => tile.run::<TILE, false>(t0, data, &mut []),
            }
        }
        for ch in full..c {
            match sq.as_deref_mut() {
                Some(q) => tile.run::<1, true>(ch, data, &mut q[ch..]),
                None => tile.run::<1, false>(ch, data, &mut []),
            }
        }
    }
}

/// One pass of a group of sections over a block, a tile of channels at a time.
struct Tile<'a> {
    group: &'a [Biquad],
    /// Index of the group's first section in the cascade (where its state lives in `z0`/`z1`).
    first: usize,
    z0: &'a mut [f64],
    z1: &'a mut [f64],
    c: usize,
}

impl Tile<'_> {
    /// Channels `t0..t0 + W` of every frame; see [`run_tiled`]. Adds the outputs' squares to
    /// `squares[..W]` when `SUM`. The section count is made a constant too, so that the frame
    /// loop holds no branch and keeps the coefficients in registers (loading them every frame
    /// cost 10–15 %).
    #[inline(always)]
    fn run<const W: usize, const SUM: bool>(
        &mut self,
        t0: usize,
        data: &mut [f64],
        squares: &mut [f64],
    ) {
        match self.group.len() {
            1 => self.run_n::<W, 1, SUM>(t0, data, squares),
            2 => self.run_n::<W, 2, SUM>(t0, data, squares),
            3 => self.run_n::<W, 3, SUM>(t0, data, squares),
            _ => self.run_n::<W, SECTIONS_PER_PASS, SUM>(t0, data, squares),
        }
    }

    #[inline(always)]
    fn run_n<const W: usize, const N: usize, const SUM: bool>(
        &mut self,
        t0: usize,
        data: &mut [f64],
        squares: &mut [f64],
    ) {
        let c = self.c;
        let mut sections = [self.group[0]; N];
        sections.copy_from_slice(&self.group[..N]);
        let mut s0 = [[0.0f64; W]; N];
        let mut s1 = [[0.0f64; W]; N];
        for s in 0..N {
            let at = (self.first + s) * c + t0;
            s0[s].copy_from_slice(&self.z0[at..at + W]);
            s1[s].copy_from_slice(&self.z1[at..at + W]);
        }
        let n_frames = data.len() / c;
        let mut acc = [0.0f64; W];
        if SUM {
            acc.copy_from_slice(&squares[..W]);
        }
        for f in 0..n_frames {
            let base = f * c + t0;
            let mut v = [0.0f64; W];
            v.copy_from_slice(&data[base..base + W]);
            step(&sections, &mut v, &mut s0, &mut s1);
            if SUM {
                for l in 0..W {
                    acc[l] += v[l] * v[l];
                }
            }
            data[base..base + W].copy_from_slice(&v);
        }
        if SUM {
            squares[..W].copy_from_slice(&acc);
        }
        for s in 0..N {
            let at = (self.first + s) * c + t0;
            self.z0[at..at + W].copy_from_slice(&s0[s]);
            self.z1[at..at + W].copy_from_slice(&s1[s]);
        }
    }
}

/// One frame of a tile through a group of sections, in DF-II transposed form with fused
/// multiply-adds: one rounding each, so it agrees with scipy's `sosfilt` to well inside the
/// 1e-10 relative that tests/pipeline_scipy.rs allows, and it was 13–15 % faster than separate
/// multiplies and adds (14.3–15.1 against 17.1–17.4 ms per 10 s of 256 channels, Zen 4). The
/// same on every path (`mul_add` is exactly rounded everywhere); on an x86-64 without FMA it
/// becomes a libm call and slow. A plain function, not a closure: closures do not inherit the
/// caller's target features, and then `mul_add` is that libm call even on an FMA machine.
#[inline(always)]
fn step<const W: usize, const N: usize>(
    group: &[Biquad; N],
    v: &mut [f64; W],
    s0: &mut [[f64; W]; N],
    s1: &mut [[f64; W]; N],
) {
    for (s, sec) in group.iter().enumerate() {
        let [b0, b1, b2] = sec.b;
        let [_, a1, a2] = sec.a;
        for l in 0..W {
            let x = v[l];
            let out = b0.mul_add(x, s0[s][l]);
            s0[s][l] = (-a1).mul_add(out, b1.mul_add(x, s1[s][l]));
            s1[s][l] = (-a2).mul_add(out, b2 * x);
            v[l] = out;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn notch_has_unity_gain_far_from_mains_and_a_zero_at_mains() {
        let n = notch(60.0, 30.0, 4000.0).unwrap();
        let gain_at = |f: f64| {
            let w = 2.0 * std::f64::consts::PI * f / 4000.0;
            let (zr, zi) = (w.cos(), -w.sin()); // z^-1
            let (z2r, z2i) = ((2.0 * w).cos(), -(2.0 * w).sin());
            let num = (
                n.b[0] + n.b[1] * zr + n.b[2] * z2r,
                n.b[1] * zi + n.b[2] * z2i,
            );
            let den = (1.0 + n.a[1] * zr + n.a[2] * z2r, n.a[1] * zi + n.a[2] * z2i);
            (num.0.hypot(num.1)) / (den.0.hypot(den.1))
        };
        assert!(gain_at(60.0) < 1e-9);
        assert!((gain_at(0.0) - 1.0).abs() < 1e-12);
        assert!((gain_at(300.0) - 1.0).abs() < 1e-3);
    }

    #[test]
    fn nan_is_held_and_counted_not_propagated() {
        let mut fb = FilterBank::new(emg_cascade(4000.0, Some(60.0)).unwrap(), 2);
        let mut input = vec![0.0f32; 2 * 400];
        for (i, v) in input.iter_mut().enumerate() {
            *v = ((i / 2) as f32 * 0.3).sin() * 50.0;
        }
        input[2 * 100] = f32::NAN;
        input[2 * 101] = f32::INFINITY;
        let mut out = vec![0.0; input.len()];
        fb.process(&input, &mut out);
        assert!(out.iter().all(|v| v.is_finite()));
        assert_eq!(fb.nonfinite_counts(), &[2, 0]);
    }

    #[test]
    fn bad_parameters_are_errors() {
        assert!(highpass(0.0).is_err());
        assert!(highpass(30.0).is_err()); // 20 Hz is above Nyquist of 15 Hz
        assert!(notch(60.0, 30.0, 100.0).is_err());
        assert!(notch(60.0, 0.0, 4000.0).is_err());
    }
}
