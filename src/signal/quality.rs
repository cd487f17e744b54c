//! Per-electrode contact quality, judged from the signal itself.
//!
//! Over a span of samples (the live monitor uses 0.5 s, donning uses a few seconds at rest) the
//! [`QualityAccumulator`] gathers, per channel, the power after the 20 Hz high-pass, the power
//! after the mains notch as well, the share of samples at the amplifier's rails and the count of
//! non-finite samples. [`QualityAccumulator::assess`] turns those into a [`ContactVerdict`] with
//! these documented thresholds, checked in this order:
//!
//! | verdict   | rule | why |
//! |-----------|------|-----|
//! | invalid   | any NaN/Inf sample in the span | a broken transfer or driver fault; never trust the channel |
//! | saturated | ≥ 1 % of samples within 0.5 % of the ±6389.76 µV rails | electrode offset or movement drives the amplifier out of range (a railed channel is also flat, so this is checked first) |
//! | dead      | high-passed RMS < 0.5 µV | a connected electrode always shows the amplifier's own 2.4 µVrms noise; less means a flat line (broken trace, channel off) |
//! | mains     | mains RMS > 20 µV and mains power > 50 % of the high-passed power | high or unbalanced contact impedance picks up hum; the notch then has to remove most of the signal |
//! | noisy     | cleaned RMS > 4 × the median of its grid neighbours and > 15 µV | a lifted or loose electrode adds broadband noise; muscle territories are smooth over the 15 mm pitch, so a lone outlier is contact, not muscle |
//! | ok        | none of the above | |
//!
//! Mains power is measured as the power the notch removed, `P_highpassed − P_cleaned`: the notch is
//! 2 Hz wide (Q = 30), so EMG loses under 1 % of its power to it and what it removes is hum.

use serde::{Deserialize, Serialize};

use super::amplifier::RAIL_UV;
use super::layout::{CHANNELS_PER_ARM, neighbours};

/// Below this high-passed RMS a channel is flat.
pub const DEAD_RMS_UV: f64 = 0.5;
/// Share of samples at the rails that marks saturation.
pub const SATURATED_FRACTION: f64 = 0.01;
/// A sample this close to the rail (fraction of the rail) counts as railed.
pub const RAIL_MARGIN: f32 = 0.995;
/// Mains RMS above which hum may count as contamination, µV.
pub const MAINS_RMS_UV: f64 = 20.0;
/// Share of the high-passed power that is hum for a mains verdict.
pub const MAINS_POWER_FRACTION: f64 = 0.5;
/// How far above its neighbours' median a noisy channel is.
pub const NOISY_NEIGHBOUR_RATIO: f64 = 4.0;
/// Minimum cleaned RMS for a noisy verdict, µV (rest-level differences are not contact faults).
pub const NOISY_MIN_RMS_UV: f64 = 15.0;

/// The verdict on one electrode's contact.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ContactVerdict {
    Ok,
    Dead,
    Saturated,
    Noisy,
    Mains,
    Invalid,
}

impl ContactVerdict {
    /// Label for tables and the clinician.
    pub fn name(self) -> &'static str {
        match self {
            ContactVerdict::Ok => "ok",
            ContactVerdict::Dead => "dead",
            ContactVerdict::Saturated => "saturated",
            ContactVerdict::Noisy => "noisy",
            ContactVerdict::Mains => "mains",
            ContactVerdict::Invalid => "invalid",
        }
    }
}

/// Per-channel statistics of one span; see the module docs for what they feed.
#[derive(Debug, Clone)]
pub struct QualityAccumulator {
    n_channels: usize,
    has_notch: bool,
    n_samples: u64,
    sum_sq_highpassed: Vec<f64>,
    sum_sq_cleaned: Vec<f64>,
    railed: Vec<u64>,
    nonfinite: Vec<u64>,
}

impl QualityAccumulator {
    pub fn new(n_channels: usize, has_notch: bool) -> Self {
        QualityAccumulator {
            n_channels,
            has_notch,
            n_samples: 0,
            sum_sq_highpassed: vec![0.0; n_channels],
            sum_sq_cleaned: vec![0.0; n_channels],
            railed: vec![0; n_channels],
            nonfinite: vec![0; n_channels],
        }
    }

    /// Samples per channel gathered in this span.
    pub fn n_samples(&self) -> u64 {
        self.n_samples
    }

    /// Adds raw frames and the same frames after the high-pass.
    pub fn add_raw_and_highpassed(&mut self, raw: &[f32], highpassed: &[f64]) {
        let c = self.n_channels;
        let rail = RAIL_UV * RAIL_MARGIN;
        for (fr, fh) in raw.chunks_exact(c).zip(highpassed.chunks_exact(c)) {
            for ch in 0..c {
                let x = fr[ch];
                self.nonfinite[ch] += u64::from(!x.is_finite());
                self.railed[ch] += u64::from(x.abs() >= rail && x.is_finite());
                let p = fh[ch] * fh[ch];
                self.sum_sq_highpassed[ch] += p;
                if !self.has_notch {
                    self.sum_sq_cleaned[ch] += p;
                }
            }
            self.n_samples += 1;
        }
    }

    /// Adds the same frames after the notch.
    pub fn add_cleaned(&mut self, cleaned: &[f64]) {
        let c = self.n_channels;
        for f in cleaned.chunks_exact(c) {
            for (s, x) in self.sum_sq_cleaned.iter_mut().zip(f) {
                *s += x * x;
            }
        }
    }

    /// RMS of each channel after all cleaning, µV.
    pub fn cleaned_rms_uv(&self) -> Vec<f64> {
        let n = self.n_samples.max(1) as f64;
        self.sum_sq_cleaned.iter().map(|s| (s / n).sqrt()).collect()
    }

    /// RMS of the hum the notch removed, µV.
    pub fn mains_rms_uv(&self) -> Vec<f64> {
        let n = self.n_samples.max(1) as f64;
        self.sum_sq_highpassed
            .iter()
            .zip(&self.sum_sq_cleaned)
            .map(|(h, c)| ((h - c).max(0.0) / n).sqrt())
            .collect()
    }

    /// The verdict for every channel. Neighbours are taken on each arm's 8x16 grid when the stream
    /// is made of whole sleeves, otherwise all other channels stand in for the neighbours.
    pub fn assess(&self) -> Vec<ContactVerdict> {
        let n = self.n_samples.max(1) as f64;
        let cleaned = self.cleaned_rms_uv();
        let mains = self.mains_rms_uv();
        let gridded = self.n_channels.is_multiple_of(CHANNELS_PER_ARM);
        (0..self.n_channels)
            .map(|ch| {
                let hp_power = self.sum_sq_highpassed[ch] / n;
                if self.nonfinite[ch] > 0 {
                    return ContactVerdict::Invalid;
                }
                if self.railed[ch] as f64 / n >= SATURATED_FRACTION {
                    return ContactVerdict::Saturated;
                }
                if hp_power.sqrt() < DEAD_RMS_UV {
                    return ContactVerdict::Dead;
                }
                if self.has_notch
                    && mains[ch] > MAINS_RMS_UV
                    && mains[ch] * mains[ch] > MAINS_POWER_FRACTION * hp_power
                {
                    return ContactVerdict::Mains;
                }
                let mut others: Vec<f64> = if gridded {
                    let base = ch - ch % CHANNELS_PER_ARM;
                    neighbours(ch % CHANNELS_PER_ARM)
                        .map(|o| cleaned[base + o])
                        .collect()
                } else {
                    (0..self.n_channels)
                        .filter(|&o| o != ch)
                        .map(|o| cleaned[o])
                        .collect()
                };
                if !others.is_empty() {
                    others.sort_by(f64::total_cmp);
                    let median = others[others.len() / 2];
                    if cleaned[ch] > NOISY_MIN_RMS_UV
                        && cleaned[ch] > NOISY_NEIGHBOUR_RATIO * median
                    {
                        return ContactVerdict::Noisy;
                    }
                }
                ContactVerdict::Ok
            })
            .collect()
    }
}
