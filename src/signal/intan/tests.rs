//! Synthetic files of every header version and signal type, decoded against known values;
//! and random or cut-down inputs, which must give errors, never panics.

use std::path::Path;

use proptest::prelude::*;

use super::header::RhdSignalType;
use super::read::{BlockReader, code_to_uv};
use super::wire::WireWriter;
use super::{MAGIC, RhdHeader, RhdOtherSignals};
use crate::signal::SignalError;

/// (native name, custom name, signal type, enabled, native order)
type Chan = (&'static str, &'static str, i16, bool, i16);

/// Signal groups of the synthetic file: (name, prefix, enabled, declared count, channels).
fn groups() -> Vec<(&'static str, &'static str, bool, i16, Vec<Chan>)> {
    vec![
        (
            "Port A",
            "A",
            true,
            6,
            vec![
                ("A-000", "A-000", 0, true, 0),
                ("A-001", "A-001", 0, false, 1),
                ("A-002", "EMG-2", 0, true, 2),
                ("A-AUX1", "A-AUX1", 1, true, 3),
                ("A-AUX2", "A-AUX2", 1, false, 4),
                ("A-VDD1", "A-VDD1", 2, true, 5),
            ],
        ),
        // Disabled groups list no channel records even when they declare some.
        ("Port B", "B", false, 3, vec![]),
        (
            "Board ADC",
            "ANALOG-IN",
            true,
            2,
            vec![
                ("ADC-1", "ADC-1", 3, true, 0),
                ("ADC-2", "ADC-2", 3, false, 1),
            ],
        ),
        (
            "Digital In",
            "DIGITAL-IN",
            true,
            2,
            vec![
                ("DIN-1", "DIN-1", 4, true, 0),
                ("DIN-2", "DIN-2", 4, true, 1),
            ],
        ),
        (
            "Digital Out",
            "DIGITAL-OUT",
            true,
            1,
            vec![("DOUT-1", "DOUT-1", 5, true, 0)],
        ),
    ]
}

const TEMP_SENSORS: i16 = 2;

fn synth_header(version: (i16, i16)) -> Vec<u8> {
    let mut w = WireWriter::default();
    w.u32(MAGIC);
    w.i16(version.0);
    w.i16(version.1);
    w.f32(1000.0);
    w.i16(1);
    for v in [1.0, 0.1, 7500.0, 1.0, 0.1, 7500.0] {
        w.f32(v);
    }
    w.i16(1); // notch 50 Hz
    w.f32(1000.0);
    w.f32(999.0);
    w.qstring("first note").unwrap();
    w.null_qstring();
    w.qstring("").unwrap();
    if version >= (1, 1) {
        w.i16(TEMP_SENSORS);
    }
    if version >= (1, 3) {
        w.i16(13);
    }
    if version.0 >= 2 {
        w.qstring("A-002").unwrap();
    }
    let groups = groups();
    w.i16(groups.len() as i16);
    for (name, prefix, enabled, declared, chans) in groups {
        w.qstring(name).unwrap();
        w.qstring(prefix).unwrap();
        w.i16(i16::from(enabled));
        w.i16(declared);
        w.i16(0);
        for (i, (native, custom, ty, on, order)) in chans.into_iter().enumerate() {
            w.qstring(native).unwrap();
            w.qstring(custom).unwrap();
            for v in [order, order, ty, i16::from(on), i as i16, 3, 1, -70, 0, 1] {
                w.i16(v);
            }
            w.f32(12_345.0);
            w.f32(-45.0);
        }
    }
    w.buf
}

fn temp_sensors(version: (i16, i16)) -> usize {
    if version >= (1, 1) {
        TEMP_SENSORS as usize
    } else {
        0
    }
}

fn spb(version: (i16, i16)) -> usize {
    if version.0 == 1 { 60 } else { 128 }
}

/// Timestamp of global sample `t`: unsigned near the top of u32 before v1.2, else signed.
fn timestamp(version: (i16, i16), t: usize) -> i32 {
    if version < (1, 2) {
        (4_000_000_000u32 + t as u32) as i32
    } else {
        t as i32 - 5
    }
}

fn amp_code(t: usize, ch: usize) -> u16 {
    ((t * 37 + ch * 11_111) % 65_536) as u16
}

fn synth_file(version: (i16, i16), n_blocks: usize) -> Vec<u8> {
    let mut w = WireWriter {
        buf: synth_header(version),
    };
    let spb = spb(version);
    for b in 0..n_blocks {
        let t0 = b * spb;
        for s in 0..spb {
            w.u32(timestamp(version, t0 + s) as u32);
        }
        let mut u16s = |vals: &mut dyn Iterator<Item = usize>| {
            for v in vals {
                w.i16(v as u16 as i16);
            }
        };
        for ch in 0..2 {
            u16s(&mut (0..spb).map(|s| usize::from(amp_code(t0 + s, ch))));
        }
        u16s(&mut (0..spb / 4).map(|j| 1000 + b * 15 + j));
        u16s(&mut std::iter::once(2000 + b));
        u16s(&mut (0..temp_sensors(version)).map(|i| 3000 + 10 * b + i));
        u16s(&mut (0..spb).map(|s| 4000 + t0 + s));
        u16s(&mut (0..spb).map(|s| (t0 + s) % 4));
        u16s(&mut (0..spb).map(|s| (t0 + s) % 2));
    }
    w.buf
}

type Decoded = (RhdHeader, Vec<i32>, Vec<f32>, RhdOtherSignals);

fn decode(bytes: &[u8]) -> Result<Decoded, SignalError> {
    let mut blocks = BlockReader::new(bytes, bytes.len() as u64, Path::new("mem.rhd"))?;
    let (mut ts, mut uv, mut other) = (Vec::new(), Vec::new(), RhdOtherSignals::default());
    while blocks.next_block(&mut ts, &mut uv, Some(&mut other))? {}
    Ok((blocks.header, ts, uv, other))
}

fn problem(bytes: &[u8]) -> String {
    match decode(bytes) {
        Err(SignalError::Malformed { problem, .. }) => problem,
        other => panic!("expected Malformed, got {other:?}"),
    }
}

#[test]
fn every_version_decodes_every_signal_type() {
    for version in [(1, 0), (1, 1), (1, 2), (1, 3), (2, 0), (3, 0), (3, 2)] {
        let n_blocks = 3;
        let (h, ts, uv, other) = decode(&synth_file(version, n_blocks)).unwrap();
        let spb = spb(version);
        let n = n_blocks * spb;
        assert_eq!(h.version, version);
        assert_eq!(h.samples_per_block(), spb);
        assert_eq!(h.sample_rate_hz, 1000.0);
        assert!(h.dsp_enabled);
        assert_eq!(h.actual_upper_bandwidth_hz, 7500.0);
        assert_eq!(h.notch_filter_hz(), Some(50.0));
        assert_eq!(h.notch_applied_to_data(), version.0 >= 3);
        assert_eq!(h.actual_impedance_test_hz, 999.0);
        assert_eq!(h.notes, ["first note", "", ""]);
        assert_eq!(h.num_temp_sensors, temp_sensors(version));
        assert_eq!(h.eval_board_mode, if version >= (1, 3) { 13 } else { 0 });
        let reference = if version.0 >= 2 { "A-002" } else { "" };
        assert_eq!(h.reference_channel, reference);
        assert_eq!(h.amplifier_names(), ["A-000", "EMG-2"]);
        let a2 = &h.amplifier_channels[1];
        assert_eq!(
            (a2.native_name.as_str(), a2.port_prefix.as_str()),
            ("A-002", "A")
        );
        assert_eq!(
            (a2.port_number, a2.native_order, a2.chip_channel),
            (1, 2, 2)
        );
        assert_eq!(a2.board_stream, 3);
        assert_eq!(a2.signal_type, RhdSignalType::Amplifier);
        assert_eq!(a2.spike_trigger.voltage_threshold_uv, -70);
        assert_eq!(
            (a2.impedance_magnitude_ohm, a2.impedance_phase_deg),
            (12_345.0, -45.0)
        );
        let counts = [
            h.aux_input_channels.len(),
            h.supply_voltage_channels.len(),
            h.board_adc_channels.len(),
            h.board_dig_in_channels.len(),
            h.board_dig_out_channels.len(),
        ];
        assert_eq!(counts, [1, 1, 1, 2, 1]);
        assert_eq!(h.board_dig_in_channels[1].port_number, 4);

        let want_ts: Vec<i32> = (0..n).map(|t| timestamp(version, t)).collect();
        assert_eq!(ts, want_ts, "timestamps v{version:?}");
        if version < (1, 2) {
            assert_eq!(ts[0] as u32, 4_000_000_000);
        }
        assert_eq!(uv.len(), n * 2);
        for t in 0..n {
            for ch in 0..2 {
                assert_eq!(uv[t * 2 + ch], code_to_uv(amp_code(t, ch)), "t {t} ch {ch}");
            }
        }
        let aux: Vec<u16> = (0..n_blocks)
            .flat_map(|b| (0..spb / 4).map(move |j| (1000 + b * 15 + j) as u16))
            .collect();
        assert_eq!(other.aux_input_raw, aux);
        let vdd: Vec<u16> = (0..n_blocks).map(|b| 2000 + b as u16).collect();
        assert_eq!(other.supply_voltage_raw, vdd);
        let n_temp = temp_sensors(version);
        let temp: Vec<u16> = (0..n_blocks)
            .flat_map(|b| (0..n_temp).map(move |i| (3000 + 10 * b + i) as u16))
            .collect();
        assert_eq!(other.temp_sensor_raw, temp);
        let adc: Vec<u16> = (0..n).map(|t| 4000 + t as u16).collect();
        assert_eq!(other.board_adc_raw, adc);
        let din: Vec<u16> = (0..n).map(|t| (t % 4) as u16).collect();
        assert_eq!(other.board_dig_in_raw, din);
        let dout: Vec<u16> = (0..n).map(|t| (t % 2) as u16).collect();
        assert_eq!(other.board_dig_out_raw, dout);
    }
}

#[test]
fn header_only_file_has_no_samples() {
    let (h, ts, uv, _) = decode(&synth_header((2, 0))).unwrap();
    assert_eq!(h.header_len_bytes as usize, synth_header((2, 0)).len());
    assert!(ts.is_empty() && uv.is_empty());
}

#[test]
fn malformed_inputs_name_the_problem() {
    let good = synth_file((2, 0), 2);
    let mut bad_magic = good.clone();
    bad_magic[0] ^= 1;
    assert!(problem(&bad_magic).contains("bad magic number 0xc6912703"));
    let mut version = good.clone();
    version[4] = 4;
    assert!(problem(&version).contains("unsupported RHD file version 4.0"));
    assert!(problem(&good[..30]).contains("truncated header"));
    assert!(problem(&good[..3]).contains("magic number"));
    let cut = &good[..good.len() - 100];
    let p = problem(cut);
    assert!(
        p.contains("1 whole blocks") && p.contains("bytes left over"),
        "{p}"
    );
    let mut rate = good.clone();
    rate[8..12].copy_from_slice(&(-5.0f32).to_le_bytes());
    assert!(problem(&rate).contains("sample rate"));
    // First channel's signal type: after "A-000" (10 bytes), its custom name (4 + 10 bytes)
    // and the two order fields.
    let marker: Vec<u8> = "A-000".encode_utf16().flat_map(u16::to_le_bytes).collect();
    let at = good
        .windows(10)
        .position(|w| w == marker.as_slice())
        .unwrap();
    let mut sig_type = good.clone();
    sig_type[at + 10 + 14 + 4] = 9;
    assert!(problem(&sig_type).contains("unknown signal type 9"));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn random_bytes_never_panic(tail in proptest::collection::vec(any::<u8>(), 0..2000),
                                magic in any::<bool>(), major in 0i16..5) {
        let mut bytes = Vec::new();
        if magic {
            bytes.extend_from_slice(&MAGIC.to_le_bytes());
            bytes.extend_from_slice(&major.to_le_bytes());
        }
        bytes.extend_from_slice(&tail);
        let _ = decode(&bytes);
    }

    #[test]
    fn truncations_and_corruptions_never_panic(cut in 0usize..4000, at in 0usize..4000,
                                               byte in any::<u8>(), v in 0usize..4) {
        let version = [(1, 0), (1, 3), (2, 0), (3, 1)][v];
        let good = synth_file(version, 2);
        let cut = cut.min(good.len());
        let header_len = synth_header(version).len();
        let block_len = (good.len() - header_len) / 2;
        match decode(&good[..cut]) {
            Ok((_, ts, _, _)) => {
                prop_assert!(cut >= header_len && (cut - header_len).is_multiple_of(block_len));
                prop_assert_eq!(ts.len(), (cut - header_len) / block_len * spb(version));
            }
            Err(SignalError::Malformed { problem, .. }) => {
                let expected = if cut < header_len { "truncated header" } else { "left over" };
                prop_assert!(problem.contains(expected), "{}", problem);
            }
            Err(e) => prop_assert!(false, "unexpected {}", e),
        }
        let mut corrupt = good.clone();
        let at = at % corrupt.len();
        corrupt[at] = byte;
        let _ = decode(&corrupt);
    }
}
