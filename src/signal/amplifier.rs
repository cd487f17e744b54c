//! Constants of the acquisition hardware, the Intan RHD2164 amplifier chips of the sleeves'
//! headstages (two per arm). Shared by the simulator (which quantises and clips like the chip),
//! the contact-quality check (which recognises the rails) and the .rhd codec.

/// ADC step of an RHD2000 amplifier channel, microvolts per bit (Intan RHD2000 datasheet).
pub const UV_PER_BIT: f64 = 0.195;
/// Largest magnitude the 16-bit amplifier ADC can report, µV: 32768 · 0.195.
pub const RAIL_UV: f32 = 6389.76;
/// Input-referred amplifier noise, µV RMS (datasheet: 2.4 µVrms typical, 0.1 Hz–7.5 kHz).
pub const INPUT_NOISE_UV_RMS: f32 = 2.4;

/// What the chip reports for an input of `uv`: clipped to the rails, rounded to the ADC step.
pub fn quantise_uv(uv: f32) -> f32 {
    (round_half_away(uv as f64 / UV_PER_BIT).clamp(-32768, 32767) as f64 * UV_PER_BIT) as f32
}

/// [`quantise_uv`] without a branch or a saturating integer cast, so that a loop of it
/// vectorises: clamping before rounding gives the same step (the rails are whole steps and
/// rounding is monotonic). `f64::trunc` is one instruction with SSE4.1 and later, so use this
/// in code compiled for AVX2 or AVX-512; in baseline x86-64 code it is a libm call.
#[inline(always)]
pub fn quantise_uv_branchless(uv: f32) -> f32 {
    (adc_step_branchless(uv) * UV_PER_BIT) as f32
}

/// The ADC step the chip reports for `uv`, −32768…32767 as a whole `f64`, without branches
/// (see [`quantise_uv_branchless`]); shared with the .rhd encoder, whose codes are this plus
/// 32768. `max`/`min` return the other operand for a NaN, so the result is always in range.
#[inline(always)]
pub fn adc_step_branchless(uv: f32) -> f64 {
    // not `clamp`: it keeps a NaN, and the encoder's unchecked conversion must never see one
    #[allow(clippy::manual_clamp)]
    let q = (uv as f64 / UV_PER_BIT).max(-32768.0).min(32767.0);
    (q + 0.5f64.copysign(q)).trunc()
}

/// `x.round()` for |x| < 2³¹ without a libm call: without SSE4.1 in the baseline target,
/// `f64::round` is a function call, and this sits in the simulator's innermost loop. Values
/// beyond the i32 range saturate (Rust's `as` casts saturate), which the callers clamp anyway.
#[inline(always)]
pub fn round_half_away(x: f64) -> i32 {
    (x + 0.5f64.copysign(x)) as i32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantisation_rounds_to_the_step_and_clips_at_the_rails() {
        assert_eq!(quantise_uv(0.1), 0.195);
        assert_eq!(quantise_uv(0.09), 0.0);
        assert_eq!(quantise_uv(1e6), (32767.0 * UV_PER_BIT) as f32);
        assert_eq!(quantise_uv(-1e6), -RAIL_UV);
        for x in [
            -2.5f64, -1.5, -0.5, -0.49, 0.0, 0.49, 0.5, 1.5, 2.5, 1234.5678, -1e12, 1e12,
        ] {
            let expected = x.round().clamp(i32::MIN as f64, i32::MAX as f64) as i32;
            assert_eq!(round_half_away(x), expected, "{x}");
        }
    }

    proptest::proptest! {
        #[test]
        fn the_branchless_quantiser_gives_the_same_steps(uv in -1e5f32..1e5f32) {
            proptest::prop_assert_eq!(quantise_uv_branchless(uv), quantise_uv(uv));
        }
    }

    #[test]
    fn the_branchless_quantiser_agrees_at_steps_halves_and_rails() {
        for k in -33000i32..33000 {
            for frac in [0.0, 0.4999, 0.5, 0.5001, -0.5] {
                let uv = ((k as f64 + frac) * UV_PER_BIT) as f32;
                assert_eq!(quantise_uv_branchless(uv), quantise_uv(uv), "{uv}");
            }
        }
    }
}
