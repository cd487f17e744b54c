//! Calibration sessions through the binary: users from templates, MVC, collection, export, and a
//! session whose process is killed with SIGKILL and then resumed.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command as Proc, Stdio};

use assert_cmd::Command;

fn db(dir: &Path) -> PathBuf {
    dir.join("data").join("myoteleop.db")
}

fn bin(dir: &Path) -> Command {
    let mut c = Command::cargo_bin("myoteleop").unwrap();
    c.env("MYOTELEOP_DB", db(dir));
    c
}

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

/// Shortens a shipped protocol's phases (cue 0.5 s, hold 1.5 s keeping 1 s, rest 0.5 s) so a
/// session takes seconds of simulated time; the logic exercised is the same.
fn quick(text: &str) -> String {
    text.replace("cue_s = 3.0", "cue_s = 0.5")
        .replace("hold_s = 5.0", "hold_s = 1.5")
        .replace("keep_s = 4.0", "keep_s = 1.0")
        .replace("rest_s = 2.0", "rest_s = 0.5")
        .replace("rest_s = 3.0", "rest_s = 0.5")
}

fn quick_mvc(dir: &Path) -> PathBuf {
    let p = dir.join("mvc.toml");
    std::fs::write(
        &p,
        quick(&std::fs::read_to_string(repo("sessions/mvc.toml")).unwrap()),
    )
    .unwrap();
    p
}

/// A short version of the daily protocol: 2 sets x 2 repetitions (20 trials for 5 gestures).
fn short_protocol(dir: &Path) -> PathBuf {
    let text = quick(&std::fs::read_to_string(repo("sessions/daily-calibration.toml")).unwrap());
    let text = text
        .replace("sets = 5", "sets = 2")
        .replace("repetitions = 3", "repetitions = 2")
        .replace("name = \"daily-calibration\"", "name = \"short\"");
    let p = dir.join("short.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn stdout(cmd: &mut Command) -> String {
    let out = cmd.assert().success().get_output().clone();
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn stderr_of_failure(cmd: &mut Command) -> String {
    let out = cmd.assert().failure().get_output().clone();
    let e = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!e.contains("panicked"), "{e}");
    e
}

fn setup_user_with_mvc(dir: &Path) {
    bin(dir)
        .args(["user", "create", "--id", "P01", "--template"])
        .arg(repo("profiles/study-participant.toml"))
        .assert()
        .success();
    let out = stdout(
        bin(dir)
            .args(["collect", "--user", "P01", "--protocol"])
            .arg(quick_mvc(dir))
            .args(["--headless", "--speed", "200", "--date", "2026-12-14"]),
    );
    assert!(out.contains("MVC reference left: wrist-flexion"), "{out}");
}

/// Exports `user` into `dir/export-<user>`, returned.
fn export(dir: &Path, user: &str) -> PathBuf {
    let out = dir.join(format!("export-{user}"));
    bin(dir)
        .args(["export", "--user", user, "--out"])
        .arg(&out)
        .assert()
        .success();
    out
}

fn csv_rows(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    (
        header,
        lines
            .map(|l| l.split(',').map(str::to_string).collect())
            .collect(),
    )
}

#[test]
fn a_user_is_calibrated_collected_and_exported() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    setup_user_with_mvc(d);
    let list = stdout(bin(d).args(["user", "list"]));
    assert!(
        list.contains("P01") && list.contains("study-participant"),
        "{list}"
    );
    let out = stdout(
        bin(d)
            .args(["collect", "--user", "P01", "--protocol"])
            .arg(short_protocol(d))
            .args([
                "--headless",
                "--speed",
                "200",
                "--date",
                "2026-12-14",
                "--no-redo",
            ]),
    );
    assert!(out.contains("effort band 15-30 % MVC"), "{out}");
    assert!(out.contains("[ 20/20]"), "{out}");
    assert!(out.contains("completed: 20 trials stored"), "{out}");
    // the second session of the same protocol that day uses the other band
    let out2 = stdout(
        bin(d)
            .args(["collect", "--user", "P01", "--protocol"])
            .arg(short_protocol(d))
            .args([
                "--headless",
                "--speed",
                "200",
                "--date",
                "2026-12-14",
                "--no-redo",
            ]),
    );
    assert!(out2.contains("effort band 20-40 % MVC"), "{out2}");

    let export = export(d, "P01");
    let (header, rows) = csv_rows(&export.join("trials.csv"));
    let col = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name} in {header:?}"))
    };
    assert_eq!(rows.len(), 4 + 20 + 20, "MVC + two sessions");
    let gesture = col("gesture");
    let in_band = col("in_band");
    let set = col("set");
    assert!(rows.iter().any(|r| r[gesture] == "pronation"));
    assert!(rows.iter().any(|r| r[in_band] == "true"));
    assert!(rows.iter().all(|r| !r[set].is_empty()));
    for f in ["sessions.csv", "windows.csv", "profile.json"] {
        assert!(export.join(f).exists(), "{f} missing");
    }
    // the recordings exist beside the database and are valid Intan files
    let rec = d.join("data/recordings/P01/2026-12-14");
    let files: Vec<_> = std::fs::read_dir(&rec).unwrap().collect();
    assert_eq!(files.len(), 3);
    // raw EMG is clinical data, kept like the database: the owner's only
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = |p: &std::path::Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&rec), 0o700);
        assert_eq!(mode(rec.parent().unwrap()), 0o700);
        for f in files {
            assert_eq!(mode(&f.unwrap().path()), 0o600);
        }
    }
}

#[test]
fn a_session_killed_with_sigkill_resumes_where_it_stopped() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    setup_user_with_mvc(d);
    let protocol = short_protocol(d);
    let mut child = Proc::new(assert_cmd::cargo::cargo_bin("myoteleop"))
        .env("MYOTELEOP_DB", db(d))
        .args(["collect", "--user", "P01", "--protocol"])
        .arg(&protocol)
        .args([
            "--headless",
            "--speed",
            "10",
            "--date",
            "2026-12-14",
            "--no-redo",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut reported = 0;
    for line in BufReader::new(child.stdout.take().unwrap()).lines() {
        let line = line.unwrap();
        if line.starts_with('[') {
            reported += 1;
            if reported == 5 {
                break;
            }
        }
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    assert_eq!(reported, 5);

    // editing the protocol file mid-session does not change the session being resumed
    let edited = std::fs::read_to_string(&protocol)
        .unwrap()
        .replace("sets = 2", "sets = 3");
    std::fs::write(&protocol, edited).unwrap();

    // without --resume the unfinished session is not silently abandoned
    let e = stderr_of_failure(
        bin(d)
            .args(["collect", "--user", "P01", "--protocol"])
            .arg(&protocol)
            .args(["--headless", "--speed", "200", "--date", "2026-12-14"]),
    );
    assert!(
        e.contains("still in progress") && e.contains("--resume"),
        "{e}"
    );

    let out = stdout(
        bin(d)
            .args(["collect", "--user", "P01", "--protocol"])
            .arg(&protocol)
            .args([
                "--headless",
                "--speed",
                "200",
                "--date",
                "2026-12-14",
                "--resume",
                "--no-redo",
            ]),
    );
    let stored_before: usize = out
        .lines()
        .find_map(|l| l.split("resumed with ").nth(1))
        .and_then(|r| r.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no resume line in {out}"));
    // everything reported before the kill was stored; at most the trial in progress was lost
    assert!(stored_before >= 5, "{out}");
    assert!(out.contains("completed: 20 trials stored"), "{out}");

    let export = export(d, "P01");
    let (header, rows) = csv_rows(&export.join("trials.csv"));
    let col = |n: &str| header.iter().position(|h| h == n).unwrap();
    let short: Vec<&Vec<String>> = rows
        .iter()
        .filter(|r| r[col("protocol")] == "short")
        .collect();
    assert_eq!(short.len(), 20);
    // each planned slot exactly once, indices 0..20 without gaps
    let mut slots: Vec<(String, String, String)> = short
        .iter()
        .map(|r| {
            (
                r[col("set")].clone(),
                r[col("rep")].clone(),
                r[col("gesture")].clone(),
            )
        })
        .collect();
    slots.sort();
    slots.dedup();
    assert_eq!(slots.len(), 20);
    let mut idx: Vec<u32> = short
        .iter()
        .map(|r| r[col("trial_index")].parse().unwrap())
        .collect();
    idx.sort();
    assert_eq!(idx, (0..20).collect::<Vec<_>>());
}

#[test]
fn sessions_refuse_what_cannot_work() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let e = stderr_of_failure(
        bin(d)
            .args(["collect", "--user", "nobody", "--protocol"])
            .arg(repo("sessions/mvc.toml"))
            .arg("--headless"),
    );
    assert!(e.contains("no user 'nobody'"), "{e}");
    bin(d)
        .args(["user", "create", "--id", "P02", "--template", "exploratory"])
        .assert()
        .success();
    let e = stderr_of_failure(bin(d).args([
        "user",
        "create",
        "--id",
        "P02",
        "--template",
        "exploratory",
    ]));
    assert!(e.contains("P02"), "{e}");
    let e = stderr_of_failure(bin(d).args([
        "user",
        "create",
        "--id",
        "bad id!",
        "--template",
        "exploratory",
    ]));
    assert!(e.contains("bad id!"), "{e}");
    let e = stderr_of_failure(
        bin(d)
            .args(["collect", "--user", "P02", "--protocol"])
            .arg(repo("sessions/daily-calibration.toml"))
            .args(["--headless", "--speed", "100"]),
    );
    assert!(
        e.contains("no MVC reference") && e.contains("mvc.toml"),
        "{e}"
    );
    // a refused start leaves no half-made session behind
    let export = export(d, "P02");
    let (_, sessions) = csv_rows(&export.join("sessions.csv"));
    assert!(sessions.is_empty(), "{sessions:?}");
    let bad = d.join("bad.toml");
    std::fs::write(
        &bad,
        std::fs::read_to_string(repo("sessions/mvc.toml"))
            .unwrap()
            .replace("keep_s = 4.0", "keep_s = 9.0"),
    )
    .unwrap();
    let e = stderr_of_failure(
        bin(d)
            .args(["collect", "--user", "P02", "--protocol"])
            .arg(&bad)
            .arg("--headless"),
    );
    assert!(
        e.contains("bad.toml:") && e.contains("timing.keep_s") && e.contains("9.0"),
        "{e}"
    );
    let e = stderr_of_failure(
        bin(d)
            .args(["collect", "--user", "P02", "--protocol"])
            .arg(repo("sessions/targeted-recollection.toml"))
            .args(["--headless", "--speed", "100"]),
    );
    assert!(e.contains("Motion Test"), "{e}");
}

#[test]
fn days_and_recalibrations_are_logged_and_exported() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    bin(d)
        .args([
            "user",
            "create",
            "--id",
            "P03",
            "--template",
            "study-participant",
        ])
        .assert()
        .success();
    let out = stdout(bin(d).args([
        "day",
        "--user",
        "P03",
        "--date",
        "2026-12-14",
        "--phase",
        "standardized",
        "--notes",
        "day 6",
    ]));
    assert!(
        out.contains("2026-12-14  standardized") && out.contains("day 6"),
        "{out}"
    );
    let out = stdout(bin(d).args([
        "recalibrate",
        "--user",
        "P03",
        "--reason",
        "sleeve-shift",
        "--note",
        "slid distally",
        "--date",
        "2026-12-14",
    ]));
    assert!(out.contains("(1 that day)"), "{out}");
    let out = stdout(bin(d).args(["day", "--user", "P03"]));
    assert!(out.contains("1 recalibrations"), "{out}");
    let e = stderr_of_failure(bin(d).args(["recalibrate", "--user", "P03", "--reason", "boredom"]));
    assert!(e.contains("boredom") && e.contains("sleeve-shift"), "{e}");
    let export = export(d, "P03");
    let profile = std::fs::read_to_string(export.join("profile.json")).unwrap();
    assert!(
        profile.contains("sleeve-shift")
            && profile.contains("slid distally")
            && profile.contains("standardized"),
        "{profile}"
    );
}

/// The simulated sleeves run ahead of the session on their own thread; the participant's
/// reactions are scheduled at exact stream samples, so the same seed gives the same windows
/// whatever the threads did — paced at 200x or at 1000x (as fast as the machine goes).
#[test]
fn the_same_seed_gives_the_same_session() {
    let windows = |speed: &str| {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        setup_user_with_mvc(d);
        let mut c = bin(d);
        c.args(["collect", "--user", "P01", "--protocol"])
            .arg(short_protocol(d))
            .args(["--headless", "--date", "2026-12-14", "--no-redo"])
            .args(["--speed", speed]);
        c.assert().success();
        std::fs::read_to_string(export(d, "P01").join("windows.csv")).unwrap()
    };
    let paced = windows("200");
    assert!(
        paced.lines().count() > 500,
        "{} lines",
        paced.lines().count()
    );
    assert!(
        paced == windows("1000"),
        "the windows differ between two runs"
    );
}
