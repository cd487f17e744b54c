//! A contact check over a few seconds of signal at rest, read straight from a source: the
//! verdict of every electrode per half-second span (for the donning checklist's gate) and each
//! arm's **rest RMS** — the median cleaned RMS over the electrodes judged ok, µV.
//!
//! The rest RMS is the noise floor a model is trained on: amplifier noise plus electrode noise,
//! which grows with contact impedance. The paper's user has weak residual EMG, so a weak gesture
//! raises most electrodes only a little above that floor (measured on the simulated default
//! participant, seed 1: median-electrode RMS 3.3 µV at rest, 4.1 µV at 15 % MVC right wrist
//! flexion). When sweat dries or a sleeve loosens and the floor rises by a fifth, a model trained
//! before reads rest as a weak gesture; a rest RMS well above the calibration's is the signal's
//! evidence of an impedance change, which a look at the sleeve cannot give.

use super::pipeline::{Pipeline, PipelineConfig};
use super::quality::ContactVerdict;
use super::{Arm, CHANNELS_PER_ARM, SignalError, SignalSource};

/// What one check at rest found.
#[derive(Debug, Clone, PartialEq)]
pub struct RestCheck {
    /// Every electrode's verdict (left arm first) per span, in order.
    pub spans: Vec<Vec<ContactVerdict>>,
    /// Per arm ([`Arm::index`]), the median over its ok electrodes of the cleaned RMS over all
    /// spans, µV; `None` when no electrode of the arm was ok.
    pub rest_rms_uv: [Option<f64>; 2],
}

/// Reads `settle_s` (discarded: the filters' start-up) and then `spans` spans of `span_s` from
/// `source`, which must be two whole sleeves, with the participant at rest.
pub fn check_at_rest(
    source: &mut dyn SignalSource,
    mains_hz: Option<f64>,
    settle_s: f64,
    spans: usize,
    span_s: f64,
) -> Result<RestCheck, SignalError> {
    let info = source.info().clone();
    let n = info.n_channels;
    if n != 2 * CHANNELS_PER_ARM {
        return Err(SignalError::invalid(
            "channel count",
            n,
            "a check at rest needs both sleeves (256 channels)",
        ));
    }
    if !(settle_s.is_finite() && settle_s >= 0.0 && span_s.is_finite() && span_s > 0.0) {
        return Err(SignalError::invalid(
            "check span",
            span_s,
            "must be a positive number of seconds",
        ));
    }
    let mut pipeline = Pipeline::new(PipelineConfig {
        sample_rate_hz: info.sample_rate_hz,
        n_channels: n,
        mains_hz,
    })?
    .with_quality();
    let mut read = |pipeline: &mut Pipeline, frames: usize| -> Result<(), SignalError> {
        let mut buf = Vec::with_capacity(frames.min(4096) * n);
        let mut left = frames;
        while left > 0 {
            buf.clear();
            let got = source.read_frames(&mut buf, left.min(4096))?;
            if got == 0 {
                return Err(SignalError::invalid(
                    "stream",
                    "ended",
                    "the source ended during the check at rest",
                ));
            }
            pipeline.push(&buf, |_| {});
            left -= got;
        }
        Ok(())
    };
    read(
        &mut pipeline,
        (settle_s * info.sample_rate_hz).round() as usize,
    )?;
    pipeline.take_quality();
    let span_frames = ((span_s * info.sample_rate_hz).round() as usize).max(1);
    let mut sum_sq = vec![0.0; n];
    let mut out = RestCheck {
        spans: Vec::with_capacity(spans),
        rest_rms_uv: [None; 2],
    };
    for _ in 0..spans {
        read(&mut pipeline, span_frames)?;
        let q = pipeline
            .take_quality()
            .expect("the pipeline was built with quality statistics");
        for (s, r) in sum_sq.iter_mut().zip(q.cleaned_rms_uv()) {
            *s += r * r;
        }
        out.spans.push(q.assess());
    }
    for arm in Arm::BOTH {
        let mut ok: Vec<f64> = arm
            .channels()
            .filter(|&c| {
                out.spans
                    .iter()
                    .all(|s| s.get(c) == Some(&ContactVerdict::Ok))
            })
            .map(|c| (sum_sq[c] / spans.max(1) as f64).sqrt())
            .collect();
        ok.sort_by(f64::total_cmp);
        out.rest_rms_uv[arm.index()] = (!ok.is_empty()).then(|| ok[ok.len() / 2]);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::signal::sim::{Donning, SimulatedSleeves, SleevesConfig, day_config};

    fn sleeves(donning: Donning) -> SimulatedSleeves {
        sleeves_seeded(donning, 3)
    }

    fn sleeves_seeded(donning: Donning, seed: u64) -> SimulatedSleeves {
        let mut cfg: SleevesConfig = day_config(3, "2026-12-14".parse().expect("date"), 60.0);
        cfg.donning = donning;
        cfg.seed = seed;
        SimulatedSleeves::new(cfg).expect("sleeves")
    }

    #[test]
    fn the_rest_rms_follows_the_electrode_noise_model_and_rises_with_impedance() {
        let donning = Donning::nominal();
        let mut s = sleeves(donning.clone());
        let c = check_at_rest(&mut s, Some(60.0), 0.5, 4, 0.5).expect("check");
        assert_eq!(c.spans.len(), 4);
        assert!(c.spans.iter().all(|v| v.len() == 256));
        // every contact at the 50 kΩ median: amplifier 2.4 µV and electrode 0.04 µV/kΩ · 50 kΩ
        // add in quadrature to √(2.4² + 2²) = 3.12 µV; the resting tone (1 % activation) adds
        // a little EMG on top
        let noise = (2.4f64.powi(2) + 2.0f64.powi(2)).sqrt();
        for r in c.rest_rms_uv {
            let r = r.expect("ok electrodes");
            assert!(r > noise * 0.95 && r < noise * 1.15, "{r} against {noise}");
        }
        // doubled impedance adds the electrode noise's extra power, (0.04 · 100)² − 2² = 12 µV²,
        // whatever the tone and the amplifier contribute (the 20 Hz high-pass keeps 99 % of
        // white noise's power up to the 2 kHz Nyquist frequency); the electrode drift and the
        // hum, which grow with impedance too, leak a little past the high-pass and the notch
        let mut s = sleeves(donning.clone().with_impedance_factor(2.0));
        let d = check_at_rest(&mut s, Some(60.0), 0.5, 4, 0.5).expect("check");
        for arm in Arm::BOTH {
            let (r1, r2) = (c.rest_rms_uv[arm.index()], d.rest_rms_uv[arm.index()]);
            let added = r2.unwrap().powi(2) - r1.unwrap().powi(2);
            assert!((11.5..14.5).contains(&added), "{added} µV² added");
        }
        // another noise seed on the same contacts: three seconds of 128 electrodes leave the
        // median's scatter well under the 10 % a study researcher reads as an impedance change
        let mut s = sleeves_seeded(donning.clone(), 44);
        let again = check_at_rest(&mut s, Some(60.0), 0.5, 6, 0.5).expect("check");
        for arm in Arm::BOTH {
            let (a, b) = (again.rest_rms_uv[arm.index()], c.rest_rms_uv[arm.index()]);
            let ratio = a.unwrap() / b.unwrap();
            assert!((ratio - 1.0).abs() < 0.02, "{ratio}");
        }
        // 1.4 times the impedance, where the simulated participant's right-arm models start to
        // read rest as a motion (docs/STUDY.md): the rest RMS rises by about a sixth
        let mut s = sleeves(donning.with_impedance_factor(1.4));
        let up = check_at_rest(&mut s, Some(60.0), 0.5, 6, 0.5).expect("check");
        for arm in Arm::BOTH {
            let ratio = up.rest_rms_uv[arm.index()].unwrap() / c.rest_rms_uv[arm.index()].unwrap();
            assert!((1.12..1.22).contains(&ratio), "{ratio}");
        }
    }

    /// A finite stream of constant frames.
    struct Finite {
        info: crate::signal::StreamInfo,
        frames_left: usize,
    }

    impl SignalSource for Finite {
        fn info(&self) -> &crate::signal::StreamInfo {
            &self.info
        }
        fn read_frames(&mut self, out: &mut Vec<f32>, max: usize) -> Result<usize, SignalError> {
            let k = max.min(self.frames_left);
            self.frames_left -= k;
            out.extend(std::iter::repeat_n(1.0, k * self.info.n_channels));
            Ok(k)
        }
    }

    fn finite(n_channels: usize, frames: usize) -> Finite {
        Finite {
            info: crate::signal::StreamInfo {
                sample_rate_hz: 4000.0,
                n_channels,
                label: "test".into(),
            },
            frames_left: frames,
        }
    }

    #[test]
    fn a_check_needs_both_sleeves_and_a_stream_that_lasts() {
        let e = check_at_rest(&mut finite(128, 10_000), None, 0.0, 1, 0.5).unwrap_err();
        assert!(e.to_string().contains("256 channels"), "{e}");
        let e = check_at_rest(&mut finite(256, 100), None, 0.0, 1, 0.5).unwrap_err();
        assert!(e.to_string().contains("ended during the check"), "{e}");
        let e = check_at_rest(&mut finite(256, 10_000), None, 0.0, 1, 0.0).unwrap_err();
        assert!(e.to_string().contains("positive number of seconds"), "{e}");
    }
}
