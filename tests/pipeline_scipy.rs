//! The signal pipeline against independent references computed by scipy/numpy
//! (tests/fixtures/make_scipy_fixtures.py wrote tests/fixtures/scipy/).

use std::path::{Path, PathBuf};

use myoteleop::signal::SignalSource;
use myoteleop::signal::effort::percentile;
use myoteleop::signal::filter::{highpass, notch};
use myoteleop::signal::pipeline::{Pipeline, PipelineConfig};
use myoteleop::signal::raw::RawF32Source;
use myoteleop::signal::window::RmsWindow;
use proptest::prelude::*;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/scipy")
        .join(name)
}

fn load_frames(name: &str, channels: usize, rate: f64) -> Vec<f32> {
    let mut src = RawF32Source::open(&fixture(name), channels, rate).unwrap();
    let mut out = Vec::new();
    while src.read_frames(&mut out, 10_000).unwrap() > 0 {}
    out
}

/// Rows of a `window,start_sample,ch0,…` CSV.
fn load_windows(path: &Path) -> Vec<(u64, u64, Vec<f64>)> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| {
            let v: Vec<&str> = l.split(',').collect();
            (
                v[0].parse().unwrap(),
                v[1].parse().unwrap(),
                v[2..].iter().map(|x| x.parse().unwrap()).collect(),
            )
        })
        .collect()
}

fn assert_windows_match(ours: &[RmsWindow], reference: &[(u64, u64, Vec<f64>)], tol: f64) {
    assert_eq!(ours.len(), reference.len(), "window count");
    let mut worst = 0.0f64;
    for (w, (k, start, rms)) in ours.iter().zip(reference) {
        assert_eq!(w.index, *k);
        assert_eq!(w.start_sample, *start);
        assert_eq!(w.rms_uv.len(), rms.len());
        for (a, b) in w.rms_uv.iter().zip(rms) {
            let rel = (*a as f64 - b).abs() / b.abs().max(1e-9);
            worst = worst.max(rel);
        }
    }
    assert!(worst <= tol, "worst relative error {worst:e} > {tol:e}");
}

fn run(name: &str, channels: usize, rate: f64, mains: f64) -> Vec<RmsWindow> {
    let frames = load_frames(name, channels, rate);
    let mut p = Pipeline::new(PipelineConfig {
        sample_rate_hz: rate,
        n_channels: channels,
        mains_hz: Some(mains),
    })
    .unwrap();
    p.process_all(&frames)
}

#[test]
fn windows_match_scipy_at_4khz_with_60hz_mains() {
    let w = run("sig_4000hz_4ch.f32", 4, 4000.0, 60.0);
    assert_windows_match(&w, &load_windows(&fixture("windows_4000hz_60.csv")), 1e-4);
}

#[test]
fn windows_match_scipy_at_2048hz_with_50hz_mains() {
    let w = run("sig_2048hz_3ch.f32", 3, 2048.0, 50.0);
    assert_windows_match(&w, &load_windows(&fixture("windows_2048hz_50.csv")), 1e-4);
}

#[test]
fn windows_match_scipy_at_an_odd_rate_where_length_is_not_twice_the_stride() {
    // 1111 Hz: length round(88.88) = 89, stride round(44.44) = 44
    let w = run("sig_1111hz_2ch.f32", 2, 1111.0, 60.0);
    assert_windows_match(&w, &load_windows(&fixture("windows_1111hz_60.csv")), 1e-4);
}

#[test]
fn filter_designs_match_scipy_coefficients() {
    let text = std::fs::read_to_string(fixture("coefficients.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    for d in v["designs"].as_array().unwrap() {
        let fs = d["fs"].as_f64().unwrap();
        let mains = d["mains"].as_f64().unwrap();
        let hp = highpass(fs).unwrap();
        let sos = d["highpass_sos"].as_array().unwrap();
        assert_eq!(hp.len(), sos.len());
        for (ours, theirs) in hp.iter().zip(sos) {
            let t: Vec<f64> = theirs
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
            let o = [
                ours.b[0], ours.b[1], ours.b[2], ours.a[0], ours.a[1], ours.a[2],
            ];
            for (a, b) in o.iter().zip(&t) {
                assert!(
                    (a - b).abs() <= 1e-10 * b.abs().max(1.0),
                    "fs {fs}: {o:?} vs {t:?}"
                );
            }
        }
        let n = notch(mains, 30.0, fs).unwrap();
        let b: Vec<f64> = d["notch_b"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let a: Vec<f64> = d["notch_a"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        for i in 0..3 {
            assert!(
                (n.b[i] - b[i]).abs() < 1e-12 && (n.a[i] - a[i]).abs() < 1e-12,
                "fs {fs}"
            );
        }
    }
}

#[test]
fn percentile_matches_numpy_linear_interpolation() {
    let text = std::fs::read_to_string(fixture("percentile90.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    for case in v["cases"].as_array().unwrap() {
        let x: Vec<f32> = case["x"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap() as f32)
            .collect();
        let expected = case["p90"].as_f64().unwrap();
        let got = percentile(&x, 90.0).unwrap() as f64;
        assert!(
            (got - expected).abs() <= 1e-5 * expected.abs().max(1.0),
            "{got} vs {expected}"
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    /// Streaming in arbitrary chunks gives the batch result to the last bit.
    #[test]
    fn streaming_equals_batch_for_any_chunking(cuts in proptest::collection::vec(1usize..700, 1..40)) {
        let frames = load_frames("sig_4000hz_4ch.f32", 4, 4000.0);
        let cfg = PipelineConfig { sample_rate_hz: 4000.0, n_channels: 4, mains_hz: Some(60.0) };
        let batch = Pipeline::new(cfg).unwrap().process_all(&frames);
        let mut p = Pipeline::new(cfg).unwrap();
        let mut streamed = Vec::new();
        let mut at = 0;
        for c in cuts.iter().cycle() {
            if at >= 4000 { break; }
            let end = (at + c).min(4000);
            p.push(&frames[at * 4..end * 4], |w| streamed.push(w));
            at = end;
        }
        prop_assert_eq!(streamed, batch);
    }
}
