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
    let code = (uv as f64 / UV_PER_BIT).round().clamp(-32768.0, 32767.0);
    (code * UV_PER_BIT) as f32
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
    }
}
