//! Intan .rhd reading and writing through the public API: a real Intan recording (when the
//! shared fixtures are present), round trips of written files, and malformed inputs.

use std::path::{Path, PathBuf};

use myoteleop::signal::intan::{
    RhdSource, RhdWriter, WRITE_VERSION, read_rhd, read_rhd_header, write_rhd,
};
use myoteleop::signal::{SignalError, SignalSource};

/// The shared fixture folder, or `None` (with a notice) when it is not beside the project.
fn fixture_dir() -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/fixtures/intan");
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!("skipping: Intan fixtures not found at {}", dir.display());
        None
    }
}

/// Deterministic EMG-like test data: a sine mixture plus LCG noise, within ±600 µV.
fn test_frames(n_frames: usize, n_channels: usize) -> Vec<f32> {
    let mut state: u64 = 0x2545_F491_4F6C_DD1D;
    let mut noise = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((state >> 33) as f64 / (1u64 << 31) as f64) * 2.0 - 1.0
    };
    let mut out = Vec::with_capacity(n_frames * n_channels);
    for s in 0..n_frames {
        let t = s as f64 / 4000.0;
        for ch in 0..n_channels {
            let f = 20.0 + ch as f64 * 1.7;
            let v = 300.0 * (2.0 * std::f64::consts::PI * f * t).sin() + 200.0 * noise();
            out.push(v as f32);
        }
    }
    out
}

fn names(n: usize) -> Vec<String> {
    (0..n).map(|i| format!("EMG{i:03}")).collect()
}

fn malformed_problem(result: Result<impl std::fmt::Debug, SignalError>, path: &Path) -> String {
    match result {
        Err(SignalError::Malformed { path: p, problem }) => {
            assert_eq!(p, path);
            problem
        }
        other => panic!("expected Malformed, got {other:?}"),
    }
}

#[test]
fn real_intan_recording_matches_independent_decoder() {
    let Some(dir) = fixture_dir() else { return };
    let rec = read_rhd(&dir.join("example_intan_file.rhd")).unwrap();
    let h = &rec.header;
    assert_eq!(h.version, (2, 0));
    assert_eq!(h.sample_rate_hz, 20_000.0);
    assert_eq!(h.amplifier_names(), ["A-000", "A-001"]);
    assert_eq!(h.amplifier_channels[1].native_name, "A-001");
    assert_eq!(h.aux_input_channels.len(), 3);
    assert_eq!(h.supply_voltage_channels.len(), 1);
    assert_eq!(h.header_len_bytes, 5_938);
    assert_eq!(h.bytes_per_block(), 1_218);
    assert_eq!(rec.n_samples(), 19_840);
    assert_eq!(rec.n_channels(), 2);
    let consecutive: Vec<i32> = (0..19_840).collect();
    assert_eq!(rec.timestamps, consecutive);
    assert_eq!(rec.other.aux_input_raw.len(), 19_840 / 4 * 3);

    let csv = std::fs::read_to_string(dir.join("example_intan_file.amplifier_uv.csv")).unwrap();
    let expected: Vec<f64> = csv
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .flat_map(|l| l.split(',').map(|v| v.trim().parse::<f64>().unwrap()))
        .collect();
    assert_eq!(expected.len(), rec.amplifier_uv.len());
    for (i, (&got, &want)) in rec.amplifier_uv.iter().zip(&expected).enumerate() {
        let diff = (f64::from(got) - want).abs();
        assert!(
            diff <= 1e-3,
            "sample {} ch {}: {got} vs {want}",
            i / 2,
            i % 2
        );
    }
}

#[test]
fn real_intan_recording_streams_through_signal_source() {
    let Some(dir) = fixture_dir() else { return };
    let path = dir.join("example_intan_file.rhd");
    let whole = read_rhd(&path).unwrap();
    let mut source = RhdSource::open(&path).unwrap();
    assert_eq!(source.info().sample_rate_hz, 20_000.0);
    assert_eq!(source.info().n_channels, 2);
    assert!(source.info().label.contains("example_intan_file.rhd"));
    let mut out = Vec::new();
    while source.read_frames(&mut out, 1_000).unwrap() > 0 {}
    assert_eq!(out, whole.amplifier_uv);
}

#[test]
fn round_trip_256_channels_pads_last_block_with_last_frame() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("session.rhd");
    let (n_frames, n_ch) = (1_000, 256);
    let frames = test_frames(n_frames, n_ch);
    write_rhd(&path, 4000.0, &names(n_ch), &frames).unwrap();

    let rec = read_rhd(&path).unwrap();
    assert_eq!(rec.header.version, WRITE_VERSION);
    assert_eq!(rec.header.sample_rate_hz, 4000.0);
    assert_eq!(rec.header.amplifier_names(), names(n_ch));
    let natives: Vec<&str> = rec
        .header
        .amplifier_channels
        .iter()
        .map(|c| c.native_name.as_str())
        .collect();
    assert_eq!(
        (natives[0], natives[63], natives[64], natives[255]),
        ("A-000", "A-063", "B-000", "D-063")
    );
    assert_eq!(rec.header.notch_filter_hz(), None);
    // 1000 frames → 8 whole blocks of 128 = 1024 frames; the 24 extra repeat frame 999.
    assert_eq!(rec.n_samples(), 1_024);
    assert_eq!(rec.n_channels(), n_ch);
    assert_eq!(rec.timestamps, (0..1_024).collect::<Vec<i32>>());
    for (i, (&got, &want)) in rec.amplifier_uv.iter().zip(&frames).enumerate() {
        assert!((got - want).abs() <= 0.0976, "value {i}: {got} vs {want}");
    }
    let last = &rec.amplifier_uv[(n_frames - 1) * n_ch..n_frames * n_ch];
    for pad in rec.amplifier_uv[n_frames * n_ch..].chunks(n_ch) {
        assert_eq!(pad, last);
    }
}

#[test]
fn written_file_is_header_plus_whole_blocks() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("size.rhd");
    let n_ch = 256;
    write_rhd(&path, 4000.0, &names(n_ch), &test_frames(1_000, n_ch)).unwrap();
    let h = read_rhd_header(&path).unwrap();
    assert_eq!(h.version, (3, 0));
    assert_eq!(h.samples_per_block(), 128);
    assert_eq!(h.bytes_per_block(), 128 * 4 + 128 * 2 * n_ch as u64);
    let len = std::fs::metadata(&path).unwrap().len();
    assert_eq!(len, h.header_len_bytes + 8 * h.bytes_per_block());
}

#[test]
fn streaming_writer_in_uneven_chunks_equals_one_shot_write() {
    let dir = tempfile::tempdir().unwrap();
    let (one, streamed) = (dir.path().join("one.rhd"), dir.path().join("streamed.rhd"));
    let n_ch = 5;
    let frames = test_frames(700, n_ch);
    write_rhd(&one, 2000.0, &names(n_ch), &frames).unwrap();
    let mut w = RhdWriter::create(&streamed, 2000.0, &names(n_ch)).unwrap();
    for chunk in frames.chunks(n_ch * 37) {
        w.write_frames(chunk).unwrap();
    }
    assert_eq!(w.frames_written(), 700);
    w.finish().unwrap();
    assert_eq!(
        std::fs::read(&one).unwrap(),
        std::fs::read(&streamed).unwrap()
    );
}

#[test]
fn source_serves_frames_in_requested_chunks() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("src.rhd");
    let n_ch = 3;
    write_rhd(&path, 1000.0, &names(n_ch), &test_frames(256, n_ch)).unwrap();
    let whole = read_rhd(&path).unwrap();
    let mut source = RhdSource::open(&path).unwrap();
    assert_eq!(source.info().n_channels, n_ch);
    let mut out = Vec::new();
    let mut counts = Vec::new();
    loop {
        let n = source.read_frames(&mut out, 100).unwrap();
        if n == 0 {
            break;
        }
        counts.push(n);
    }
    assert_eq!(counts, [100, 100, 56]);
    assert_eq!(out, whole.amplifier_uv);
    assert_eq!(source.read_frames(&mut out, 10).unwrap(), 0, "stays ended");
}

#[test]
fn empty_session_is_a_valid_header_only_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("empty.rhd");
    RhdWriter::create(&path, 2000.0, &names(2))
        .unwrap()
        .finish()
        .unwrap();
    let rec = read_rhd(&path).unwrap();
    assert_eq!((rec.n_samples(), rec.n_channels()), (0, 2));
}

#[test]
fn malformed_files_are_reported_not_panicked() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.rhd");
    write_rhd(&good, 4000.0, &names(4), &test_frames(300, 4)).unwrap();
    let bytes = std::fs::read(&good).unwrap();
    let bad = dir.path().join("bad.rhd");

    let mut magic = bytes.clone();
    magic[..4].copy_from_slice(b"RIFF");
    std::fs::write(&bad, &magic).unwrap();
    let p = malformed_problem(read_rhd(&bad), &bad);
    assert!(p.contains("bad magic number"), "{p}");

    std::fs::write(&bad, &bytes[..40]).unwrap();
    let p = malformed_problem(read_rhd(&bad), &bad);
    assert!(p.contains("truncated header"), "{p}");
    let p = malformed_problem(read_rhd_header(&bad), &bad);
    assert!(p.contains("truncated header"), "{p}");

    std::fs::write(&bad, &bytes[..bytes.len() - 100]).unwrap();
    let block = 128 * 4 + 128 * 2 * 4;
    let p = malformed_problem(read_rhd(&bad), &bad);
    assert!(p.contains(&format!("{}-byte blocks", block)), "{p}");
    assert!(
        p.contains(&format!("{} bytes left over", block - 100)),
        "{p}"
    );
    assert!(RhdSource::open(&bad).is_err());

    let mut version = bytes.clone();
    version[4..6].copy_from_slice(&7i16.to_le_bytes());
    std::fs::write(&bad, &version).unwrap();
    let p = malformed_problem(read_rhd(&bad), &bad);
    assert!(p.contains("unsupported RHD file version 7.0"), "{p}");

    let missing = dir.path().join("missing.rhd");
    assert!(matches!(read_rhd(&missing), Err(SignalError::Io { .. })));
}

#[test]
fn bad_writer_parameters_are_errors_and_leave_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("never.rhd");
    let invalid =
        |r: Result<(), SignalError>| matches!(r, Err(SignalError::InvalidParameter { .. }));
    assert!(invalid(write_rhd(&path, 0.0, &names(2), &[0.0; 4])));
    assert!(invalid(write_rhd(&path, -4000.0, &names(2), &[0.0; 4])));
    assert!(invalid(write_rhd(&path, f64::NAN, &names(2), &[0.0; 4])));
    assert!(invalid(write_rhd(
        &path,
        4000.0,
        &names(2),
        &[0.0, f32::NAN]
    )));
    assert!(invalid(write_rhd(&path, 4000.0, &names(2), &[0.0; 3])));
    assert!(invalid(write_rhd(&path, 4000.0, &[], &[])));
    assert!(!path.exists());

    let mut w = RhdWriter::create(&path, 4000.0, &names(2)).unwrap();
    assert!(w.write_frames(&[1.0, f32::INFINITY]).is_err());
    assert_eq!(w.frames_written(), 0, "a rejected call keeps nothing");
}
