//! The header this crate writes: format version 3.0 (Intan RHX), amplifier channels only.
//!
//! 3.0 is what current Intan software writes and what its readers (and neo) expect; its header
//! fields are those of 2.0, with notch mode 0 so no reader filters the data again.
//! Channels are laid out as Intan's 64-channel headstages are: port A holds channels 0–63
//! (native names A-000…A-063), port B the next 64, and so on up to port H.

use super::MAGIC;
use super::wire::WireWriter;
use crate::signal::SignalError;

/// Version written by [`super::RhdWriter`].
pub const WRITE_VERSION: (i16, i16) = (3, 0);
/// Amplifier channels per signal group (port) in written files.
pub const CHANNELS_PER_PORT: usize = 64;
/// Ports A–H of an Intan recording controller.
const PORTS: [char; 8] = ['A', 'B', 'C', 'D', 'E', 'F', 'G', 'H'];
/// Most amplifier channels a written file can hold (8 ports × 64).
pub const MAX_WRITE_CHANNELS: usize = PORTS.len() * CHANNELS_PER_PORT;
/// Text of note 1, so a reader can tell where the file came from.
pub(crate) const NOTE1: &str = "written by myoteleop";

/// Checks the writer's parameters: a positive finite rate (representable as f32) and
/// 1..=[`MAX_WRITE_CHANNELS`] channels.
pub(crate) fn validate(sample_rate_hz: f64, n_channels: usize) -> Result<(), SignalError> {
    let as_f32 = sample_rate_hz as f32;
    if !(sample_rate_hz.is_finite() && sample_rate_hz > 0.0 && as_f32.is_finite() && as_f32 > 0.0) {
        return Err(SignalError::invalid(
            "sample_rate_hz",
            sample_rate_hz,
            "must be finite and > 0 (stored as f32)",
        ));
    }
    if n_channels == 0 || n_channels > MAX_WRITE_CHANNELS {
        return Err(SignalError::invalid(
            "channel count",
            n_channels,
            format!("an .rhd file written here holds 1 to {MAX_WRITE_CHANNELS} channels"),
        ));
    }
    Ok(())
}

/// The full header bytes for `channel_names` (custom names) at `sample_rate_hz`.
pub(crate) fn emit_header(
    sample_rate_hz: f64,
    channel_names: &[String],
) -> Result<Vec<u8>, SignalError> {
    validate(sample_rate_hz, channel_names.len())?;
    let fs = sample_rate_hz as f32;
    let mut w = WireWriter::default();
    w.u32(MAGIC);
    w.i16(WRITE_VERSION.0);
    w.i16(WRITE_VERSION.1);
    w.f32(fs);
    // DSP off; bandwidth unknown to us, so the honest full band 0…Nyquist.
    w.i16(0);
    for v in [0.0, 0.0, fs / 2.0, 0.0, 0.0, fs / 2.0] {
        w.f32(v);
    }
    w.i16(0); // notch filter mode: none
    w.f32(0.0); // desired impedance test frequency: no test run
    w.f32(0.0); // actual impedance test frequency
    w.qstring(NOTE1)?;
    w.qstring("")?;
    w.qstring("")?;
    w.i16(0); // temperature sensors
    w.i16(0); // eval board mode
    w.qstring("n/a")?; // reference channel, as Intan writes when none is chosen
    let groups: Vec<&[String]> = channel_names.chunks(CHANNELS_PER_PORT).collect();
    w.i16(groups.len() as i16); // ≤ 8 by `validate`
    for (port, (names, letter)) in groups.iter().zip(PORTS).enumerate() {
        w.qstring(&format!("Port {letter}"))?;
        w.qstring(&letter.to_string())?;
        w.i16(1); // enabled
        w.i16(names.len() as i16); // channels (≤ 64)
        w.i16(names.len() as i16); // of which amplifiers
        for (i, name) in names.iter().enumerate() {
            let i = i as i16;
            w.qstring(&format!("{letter}-{i:03}"))?;
            w.qstring(name)?;
            w.i16(i); // native order
            w.i16(i); // custom order
            w.i16(0); // signal type: amplifier
            w.i16(1); // enabled
            w.i16(i); // chip channel
            w.i16(port as i16); // board stream
            for v in [1, 0, 0, 1] {
                w.i16(v); // spike trigger: voltage mode, 0 µV, digital 0, rising
            }
            w.f32(0.0); // impedance magnitude: not measured
            w.f32(0.0); // impedance phase
        }
    }
    Ok(w.buf)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reads the written bytes back by hand, independent of this crate's parser.
    struct Spec<'a>(&'a [u8]);

    impl Spec<'_> {
        fn take(&mut self, n: usize) -> &[u8] {
            let (head, tail) = self.0.split_at(n);
            self.0 = tail;
            head
        }
        fn u32(&mut self) -> u32 {
            u32::from_le_bytes(self.take(4).try_into().unwrap())
        }
        fn i16(&mut self) -> i16 {
            i16::from_le_bytes(self.take(2).try_into().unwrap())
        }
        fn f32(&mut self) -> f32 {
            f32::from_le_bytes(self.take(4).try_into().unwrap())
        }
        fn qstring(&mut self) -> String {
            let n = self.u32();
            assert_ne!(n, u32::MAX, "writer emits no null strings");
            let units: Vec<u16> = self
                .take(n as usize)
                .chunks(2)
                .map(|c| u16::from_le_bytes([c[0], c[1]]))
                .collect();
            String::from_utf16(&units).unwrap()
        }
    }

    /// The written header, field by field in the order of Intan's spec.
    #[test]
    fn written_header_matches_spec_field_by_field() {
        let names: Vec<String> = (0..70).map(|i| format!("ch{i}")).collect();
        let bytes = emit_header(4000.0, &names).unwrap();
        let mut s = Spec(&bytes);
        assert_eq!(s.u32(), 0xC691_2702, "magic");
        assert_eq!((s.i16(), s.i16()), (3, 0), "version");
        assert_eq!(s.f32(), 4000.0, "sample rate");
        assert_eq!(s.i16(), 0, "dsp enabled");
        let bw: Vec<f32> = (0..6).map(|_| s.f32()).collect();
        assert_eq!(
            bw,
            [0.0, 0.0, 2000.0, 0.0, 0.0, 2000.0],
            "dsp cutoff, bandwidths"
        );
        assert_eq!(s.i16(), 0, "notch mode");
        assert_eq!((s.f32(), s.f32()), (0.0, 0.0), "impedance test freqs");
        assert_eq!([s.qstring(), s.qstring(), s.qstring()], [NOTE1, "", ""]);
        assert_eq!(s.i16(), 0, "temp sensors (v1.1+)");
        assert_eq!(s.i16(), 0, "eval board mode (v1.3+)");
        assert_eq!(s.qstring(), "n/a", "reference channel (v2.0+)");
        assert_eq!(s.i16(), 2, "signal groups: 64 + 6 channels");
        for (port, letter, n) in [(0, "A", 64), (1, "B", 6)] {
            assert_eq!(s.qstring(), format!("Port {letter}"));
            assert_eq!(s.qstring(), letter);
            assert_eq!(
                [s.i16(), s.i16(), s.i16()],
                [1, n, n],
                "enabled, chans, amps"
            );
            for i in 0..n {
                assert_eq!(s.qstring(), format!("{letter}-{i:03}"));
                assert_eq!(s.qstring(), format!("ch{}", port * 64 + i));
                let f: Vec<i16> = (0..10).map(|_| s.i16()).collect();
                assert_eq!(f, [i, i, 0, 1, i, port, 1, 0, 0, 1]);
                assert_eq!((s.f32(), s.f32()), (0.0, 0.0), "impedance");
            }
        }
        assert!(s.0.is_empty(), "nothing after the signal groups");
    }

    #[test]
    fn bad_parameters_are_invalid_not_panics() {
        let one = ["a".to_string()];
        for fs in [0.0, -1.0, f64::NAN, f64::INFINITY, 1e300] {
            assert!(matches!(
                emit_header(fs, &one),
                Err(SignalError::InvalidParameter { .. })
            ));
        }
        assert!(emit_header(1000.0, &[]).is_err());
        let many: Vec<String> = (0..=MAX_WRITE_CHANNELS).map(|i| i.to_string()).collect();
        assert!(emit_header(1000.0, &many).is_err());
    }
}
