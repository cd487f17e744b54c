//! The binary as a user runs it: subcommands, outputs checked against independent references,
//! and bad input answered with one clear line and a non-zero exit, never a panic.

use std::path::{Path, PathBuf};

use assert_cmd::Command;
use myoteleop::signal::intan::read_rhd;

fn bin(dir: &Path) -> Command {
    let mut c = Command::cargo_bin("myoteleop").unwrap();
    c.env("MYOTELEOP_DB", dir.join("db").join("myoteleop.db"));
    c
}

fn scipy_fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/scipy")
        .join(name)
}

fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

fn assert_rows_close(ours: &[Vec<f64>], reference: &[Vec<f64>], tol: f64) {
    assert_eq!(ours.len(), reference.len());
    for (a, b) in ours.iter().zip(reference) {
        assert_eq!(a[..2], b[..2], "window index/start");
        for (x, y) in a[2..].iter().zip(&b[2..]) {
            assert!((x - y).abs() <= tol * y.abs().max(1e-9), "{x} vs {y}");
        }
    }
}

/// Runs a failing command and returns its one-line reason.
fn fails(cmd: &mut Command) -> String {
    let out = cmd.assert().failure().get_output().clone();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(!err.contains("panicked"), "panic: {err}");
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert!(!lines.is_empty(), "no reason given");
    err
}

#[test]
fn help_lists_the_subcommands_and_the_database_option() {
    let dir = tempfile::tempdir().unwrap();
    let out = bin(dir.path())
        .arg("--help")
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let help = String::from_utf8_lossy(&out);
    for word in ["tui", "process", "simulate", "--db", "MYOTELEOP_DB"] {
        assert!(help.contains(word), "--help lacks {word}");
    }
    for sub in ["tui", "process", "simulate"] {
        bin(dir.path()).args([sub, "--help"]).assert().success();
    }
}

#[test]
fn process_of_a_raw_file_matches_scipy() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("windows.csv");
    bin(dir.path())
        .args(["process", "--input"])
        .arg(scipy_fixture("sig_2048hz_3ch.f32"))
        .args([
            "--channels",
            "3",
            "--rate",
            "2048",
            "--mains",
            "50",
            "--out",
        ])
        .arg(&out)
        .assert()
        .success();
    let (header, rows) = read_csv(&out);
    assert_eq!(header, ["window", "start_sample", "ch0", "ch1", "ch2"]);
    let (_, reference) = read_csv(&scipy_fixture("windows_2048hz_50.csv"));
    assert_rows_close(&rows, &reference, 1e-4);
}

#[test]
fn process_of_the_real_intan_recording_matches_scipy() {
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/fixtures/intan");
    if !fixtures.exists() {
        eprintln!("skipped: {} is not here", fixtures.display());
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("windows.csv");
    bin(dir.path())
        .args(["process", "--input"])
        .arg(fixtures.join("example_intan_file.rhd"))
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    let (header, rows) = read_csv(&out);
    assert_eq!(header.len(), 4);
    let (_, reference) = read_csv(&fixtures.join("example_intan_file.windows_rms_uv.csv"));
    // the reference is printed with 6 decimals: allow that rounding on top of 1e-4
    assert_eq!(rows.len(), reference.len());
    for (a, b) in rows.iter().zip(&reference) {
        for (x, y) in a[2..].iter().zip(&b[2..]) {
            assert!((x - y).abs() <= 1e-4 * y.abs() + 5e-7, "{x} vs {y}");
        }
    }
}

#[test]
fn simulate_writes_an_intan_file_that_process_reads() {
    let dir = tempfile::tempdir().unwrap();
    let rhd = dir.path().join("flex.rhd");
    bin(dir.path())
        .args([
            "simulate",
            "--seconds",
            "1.5",
            "--gesture",
            "wrist-flexion",
            "--effort",
            "30",
            "--seed",
            "3",
            "--out",
        ])
        .arg(&rhd)
        .assert()
        .success();
    let rec = read_rhd(&rhd).unwrap();
    assert_eq!(rec.n_channels(), 256);
    assert_eq!(rec.header.sample_rate_hz, 4000.0);
    assert!(rec.n_samples() >= 6000 && rec.n_samples() < 6000 + 128);
    assert_eq!(rec.header.amplifier_names()[0], "L000");
    let out = dir.path().join("w.csv");
    bin(dir.path())
        .args(["process", "--input"])
        .arg(&rhd)
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    let (header, rows) = read_csv(&out);
    assert_eq!(header.len(), 2 + 256);
    assert_eq!(header[257], "ch255");
    // windows of 320 at stride 160 over the (block-padded) samples
    assert_eq!(rows.len(), (rec.n_samples() - 320) / 160 + 1);
    // the same seed gives the same file
    let again = dir.path().join("again.rhd");
    bin(dir.path())
        .args([
            "simulate",
            "--seconds",
            "1.5",
            "--gesture",
            "wrist-flexion",
            "--effort",
            "30",
            "--seed",
            "3",
            "--out",
        ])
        .arg(&again)
        .assert()
        .success();
    assert_eq!(std::fs::read(&rhd).unwrap(), std::fs::read(&again).unwrap());
    // logs go to the data dir beside the database, not to the terminal
    assert!(dir.path().join("db/logs/myoteleop.log").exists());
}

#[test]
fn bad_input_gets_a_clear_reason_and_keeps_existing_output() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    let out = p.join("windows.csv");
    std::fs::write(&out, "precious").unwrap();
    // an existing output is replaced only when asked, and never by its own input; below,
    // with --force, bad input still leaves it as it was
    let rec = p.join("rec.rhd");
    bin(p)
        .args(["simulate", "--seconds", "0.5", "--out"])
        .arg(&rec)
        .assert()
        .success();
    let e = fails(
        bin(p)
            .args(["process", "--input"])
            .arg(&rec)
            .arg("--out")
            .arg(&out),
    );
    assert!(
        e.contains("windows.csv exists; nothing was written (pass --force"),
        "{e}"
    );
    let e = fails(
        bin(p)
            .args(["process", "--force", "--input"])
            .arg(&rec)
            .arg("--out")
            .arg(&rec),
    );
    assert!(e.contains("is the input"), "{e}");
    assert_eq!(
        read_rhd(&rec).unwrap().n_channels(),
        256,
        "the recording is intact"
    );
    let e = fails(
        bin(p)
            .args(["simulate", "--seconds", "0.5", "--out"])
            .arg(&rec),
    );
    assert!(e.contains("rec.rhd exists"), "{e}");

    // an .rhd file carries its own shape: a --channels that disagrees is refused, not ignored
    let e = fails(
        bin(p)
            .args(["process", "--force", "--channels", "8", "--input"])
            .arg(&rec)
            .arg("--out")
            .arg(&out),
    );
    assert!(
        e.contains("--channels") && e.contains("header gives 256 channels"),
        "{e}"
    );
    let e = fails(
        bin(p)
            .args(["process", "--force", "--rate", "2000", "--input"])
            .arg(&rec)
            .arg("--out")
            .arg(&out),
    );
    assert!(e.contains("--rate") && e.contains("4000 Hz"), "{e}");
    // an output folder that does not exist is named (not a temporary file inside it)
    let e = fails(
        bin(p)
            .args(["process", "--input"])
            .arg(&rec)
            .arg("--out")
            .arg(p.join("no-such-folder").join("w.csv")),
    );
    assert!(
        e.contains("there is no folder") && e.contains("no-such-folder") && !e.contains("partial"),
        "{e}"
    );

    let not_rhd = p.join("bad.rhd");
    std::fs::write(&not_rhd, [0u8; 64]).unwrap();
    let e = fails(
        bin(p)
            .args(["process", "--input"])
            .arg(&not_rhd)
            .arg("--out")
            .arg(&out)
            .arg("--force"),
    );
    assert!(
        e.contains("bad.rhd") && e.to_lowercase().contains("magic"),
        "{e}"
    );

    let ragged = p.join("ragged.f32");
    std::fs::write(&ragged, [0u8; 4 * 7]).unwrap();
    let e = fails(
        bin(p)
            .args(["process", "--input"])
            .arg(&ragged)
            .args(["--channels", "2", "--rate", "4000", "--out"])
            .arg(&out)
            .arg("--force"),
    );
    assert!(
        e.contains("ragged.f32") && e.contains("whole number of frames"),
        "{e}"
    );

    let e = fails(
        bin(p)
            .args(["process", "--input"])
            .arg(&ragged)
            .args(["--channels", "7", "--rate", "0", "--out"])
            .arg(&out)
            .arg("--force"),
    );
    assert!(e.contains("--rate") && e.contains("positive"), "{e}");

    let e = fails(
        bin(p)
            .args(["process", "--input"])
            .arg(&ragged)
            .args(["--rate", "4000", "--out"])
            .arg(&out)
            .arg("--force"),
    );
    assert!(e.contains("--channels"), "{e}");

    let nan = p.join("nan.f32");
    let mut bytes = Vec::new();
    for i in 0..4000 * 2 {
        let v = if i == 2 * 1234 + 1 {
            f32::NAN
        } else {
            (i as f32).sin()
        };
        bytes.extend(v.to_le_bytes());
    }
    std::fs::write(&nan, bytes).unwrap();
    let e = fails(
        bin(p)
            .args(["process", "--input"])
            .arg(&nan)
            .args(["--channels", "2", "--rate", "4000", "--out"])
            .arg(&out)
            .arg("--force"),
    );
    assert!(
        e.contains("nan.f32") && e.contains("sample 1234 of channel 1"),
        "{e}"
    );

    let e = fails(
        bin(p)
            .args(["process", "--input"])
            .arg(p.join("missing.rhd"))
            .arg("--out")
            .arg(&out)
            .arg("--force"),
    );
    assert!(e.contains("missing.rhd"), "{e}");
    assert_eq!(e.lines().count(), 1, "one line: {e}");
    assert_eq!(
        e.matches("os error 2").count(),
        1,
        "the cause is said once: {e}"
    );

    let e = fails(
        bin(p)
            .args(["process", "--input"])
            .arg(&ragged)
            .args([
                "--channels",
                "7",
                "--rate",
                "4000",
                "--mains",
                "55",
                "--out",
            ])
            .arg(&out)
            .arg("--force"),
    );
    assert!(e.contains("60 or 50"), "{e}");

    let e = fails(
        bin(p)
            .args(["simulate", "--seconds", "1", "--gesture", "wave", "--out"])
            .arg(p.join("x.rhd")),
    );
    assert!(
        e.contains("unknown gesture 'wave'") && e.contains("wrist-flexion"),
        "{e}"
    );
    let e = fails(
        bin(p)
            .args(["simulate", "--seconds", "-1", "--out"])
            .arg(p.join("x.rhd")),
    );
    assert!(e.contains("--seconds"), "{e}");
    let e = fails(
        bin(p)
            .args(["simulate", "--seconds", "0.0001", "--out"])
            .arg(p.join("x.rhd")),
    );
    assert!(e.contains("no whole sample at 4000 Hz"), "{e}");
    assert!(!p.join("x.rhd").exists(), "nothing written");
    let e = fails(
        bin(p)
            .args(["simulate", "--seconds", "1", "--effort", "140", "--out"])
            .arg(p.join("x.rhd")),
    );
    assert!(e.contains("--effort"), "{e}");
    let e = fails(
        bin(p)
            .args(["simulate", "--seconds", "1", "--out"])
            .arg(p.join("x.csv")),
    );
    assert!(e.contains(".rhd"), "{e}");

    assert_eq!(
        std::fs::read_to_string(&out).unwrap(),
        "precious",
        "a failed run overwrote the output"
    );
    assert!(!p.join("windows.csv.partial").exists());
}

#[test]
fn a_benchmark_of_zero_runs_is_refused_naming_the_option() {
    let dir = tempfile::tempdir().unwrap();
    for (bench, option) in [
        ("infer", "--iterations"),
        ("train", "--windows"),
        ("decoder", "--strides"),
    ] {
        let why = fails(bin(dir.path()).args(["bench", bench, option, "0"]));
        assert!(why.contains(option), "{bench}: {why}");
        assert!(why.contains("must be at least 1"), "{bench}: {why}");
    }
}
