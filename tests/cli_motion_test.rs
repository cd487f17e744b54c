//! The Motion Test through the binary: a user calibrated and collected on the simulated sleeves,
//! a Motion Test with the centroid baseline, consistent metrics in the JSON record, clear errors,
//! and targeted re-collection planning the gestures the test found least accurate.

mod common;

use std::collections::BTreeMap;
use std::path::Path;

use assert_cmd::Command;
use common::{quick_protocol, repo};
use myoteleop::gesture::Gesture;

fn bin(dir: &Path) -> Command {
    let mut c = Command::cargo_bin("myoteleop").unwrap();
    c.env("MYOTELEOP_DB", dir.join("data").join("myoteleop.db"));
    c
}

fn ok(cmd: &mut Command) -> String {
    let out = cmd.assert().success().get_output().clone();
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn fails(cmd: &mut Command) -> String {
    let out = cmd.assert().failure().get_output().clone();
    let e = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!e.contains("panicked"), "{e}");
    e
}

const DAY: &str = "2026-12-14";
const QUICK_ARGS: [&str; 6] = ["--headless", "--speed", "100", "--date", DAY, "--no-redo"];

/// User P01 from the study participant's profile template.
fn create_p01(d: &Path) {
    bin(d)
        .args(["user", "create", "--id", "P01", "--template"])
        .arg(repo("profiles/study-participant.toml"))
        .assert()
        .success();
}

/// MVC and a short daily collection on DAY for user P01.
fn calibrate(d: &Path) {
    for (protocol, sets, reps) in [("mvc.toml", 1, 1), ("daily-calibration.toml", 2, 2)] {
        ok(bin(d)
            .args(["collect", "--user", "P01", "--protocol"])
            .arg(quick_protocol(d, protocol, sets, reps))
            .args(QUICK_ARGS));
    }
}

/// P01's Motion Test on DAY at 100x with `extra` options, as the table.
fn motion_test_table(d: &Path, extra: &[&str]) -> String {
    let base = [
        "motion-test",
        "--user",
        "P01",
        "--day",
        DAY,
        "--speed",
        "100",
    ];
    ok(bin(d).args(base).args(extra))
}

/// P01's Motion Test on DAY at 100x (4 s timeout, 1.5 s relax) with `extra` options, as JSON.
fn motion_test_json(d: &Path, extra: &[&str]) -> serde_json::Value {
    let mut args = vec!["--timeout-s", "4", "--prepare-s", "1.5", "--format", "json"];
    args.extend_from_slice(extra);
    let json = motion_test_table(d, &args);
    serde_json::from_str(&json).expect(&json)
}

#[test]
fn a_motion_test_is_measured_stored_and_feeds_targeted_recollection() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    create_p01(d);
    // no collection yet: a clear one-line error
    let e = fails(bin(d).args([
        "motion-test",
        "--user",
        "P01",
        "--day",
        DAY,
        "--classifier",
        "centroid",
    ]));
    assert!(e.contains("no collection data on 2026-12-14"), "{e}");
    // the default decoder is the trained CNN: none yet
    let e = fails(bin(d).args(["motion-test", "--user", "P01", "--day", DAY]));
    assert!(e.contains("no active left arm model"), "{e}");
    let e = fails(bin(d).args(["motion-test", "--user", "nobody", "--day", DAY]));
    assert!(e.contains("no user 'nobody'"), "{e}");
    let e = fails(bin(d).args(["motion-test", "--user", "P01", "--classifier", "svm"]));
    assert!(e.contains("unknown classifier 'svm'"), "{e}");
    let e = fails(bin(d).args(["motion-test", "--user", "P01", "--shift-around-mm", "500"]));
    assert!(
        e.contains("invalid --shift-around-mm 500: must be -120 to 120 mm"),
        "{e}"
    );
    let e = fails(bin(d).args(["motion-test", "--user", "P01", "--impedance-factor", "0"]));
    assert!(
        e.contains("invalid --impedance-factor 0: must be 0.25 to 8"),
        "{e}"
    );

    calibrate(d);

    // the day's CNNs, then the Motion Test decodes with them
    ok(bin(d).args(["train", "--user", "P01", "--day", DAY]));
    let v = motion_test_json(d, &[]);
    assert_eq!(v["user"], "P01");
    assert_eq!(v["date"], DAY);
    assert_eq!(v["timeout_ms"], 4000.0);
    assert!(
        v["classifier"]["left"]
            .as_str()
            .unwrap()
            .contains("cnn model")
    );
    let results = v["results"].as_array().unwrap();
    // four left gestures, two right (rest is not tested)
    let tested: Vec<(String, String)> = results
        .iter()
        .map(|r| {
            (
                r["arm"].as_str().unwrap().into(),
                r["gesture"].as_str().unwrap().into(),
            )
        })
        .collect();
    assert_eq!(tested.len(), 6, "{tested:?}");
    assert_eq!(tested.iter().filter(|(a, _)| a == "right").count(), 2);
    let mut completed = 0;
    for r in results {
        let acc = r["realtime_accuracy"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&acc), "{r}");
        let done = r["completed"].as_bool().unwrap();
        assert_eq!(done, !r["completion_time_ms"].is_null(), "{r}");
        if let Some(c) = r["completion_time_ms"].as_f64() {
            completed += 1;
            assert!(c <= 4000.0 + 80.0, "completion within the timeout: {r}");
            assert!(r["selection_time_ms"].as_f64().unwrap() <= c, "{r}");
            assert_eq!(r["correct_decisions"], 20);
            assert!(r["decisions"].as_u64().unwrap() >= 20);
        }
        assert!(r["correct_decisions"].as_u64() <= r["decisions"].as_u64());
        // both arms decode: the resting arm decided at every stride of the motion period
        // (at least as many as the tested arm's decisions from its onset), some maybe not rest
        let resting = r["resting_arm_decisions"].as_u64().unwrap();
        assert!(resting >= r["decisions"].as_u64().unwrap(), "{r}");
        assert!(r["other_arm_active"].as_u64().unwrap() <= resting, "{r}");
    }
    let totals = &v["totals"];
    assert_eq!(totals["tested"], 6);
    assert_eq!(totals["completed"], completed);
    let rate = totals["completion_rate"].as_f64().unwrap();
    assert!((rate - completed as f64 / 6.0).abs() < 1e-9);

    // the table names every gesture and the totals
    let table = motion_test_table(d, &["--timeout-s", "2", "--prepare-s", "1"]);
    assert!(
        table.contains("wrist-flexion")
            && table.contains("totals:")
            && table.contains("resting arms held rest: left "),
        "{table}"
    );

    // sleeves turned half way round the forearm put the extensors' electrodes over the flexors
    // (and back): the day's models, trained before, fail
    let s = motion_test_json(d, &["--shift-around-mm", "120"]);
    let mean = |v: &serde_json::Value| v["totals"]["mean_realtime_accuracy"].as_f64().unwrap();
    assert!(
        mean(&s) < 0.5 && mean(&s) < mean(&v) - 0.3,
        "shifted {} against {}",
        mean(&s),
        mean(&v)
    );

    // targeted re-collection takes the two least accurate gestures of the latest test
    let latest = motion_test_table(
        d,
        &["--timeout-s", "2", "--prepare-s", "1", "--format", "json"],
    );
    let v: serde_json::Value = serde_json::from_str(&latest).unwrap();
    let mut acc: BTreeMap<Gesture, f64> = BTreeMap::new();
    for r in v["results"].as_array().unwrap() {
        let g: Gesture = r["gesture"].as_str().unwrap().parse().unwrap();
        let a = r["realtime_accuracy"].as_f64().unwrap();
        let e = acc.entry(g).or_insert(a);
        *e = e.min(a);
    }
    let mut ranked: Vec<(Gesture, f64)> = acc.into_iter().collect();
    ranked.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
    let expected: Vec<&str> = ranked.iter().take(2).map(|(g, _)| g.name()).collect();
    let out = ok(bin(d)
        .args(["collect", "--user", "P01", "--protocol"])
        .arg(quick_protocol(d, "targeted-recollection.toml", 1, 1))
        .args(QUICK_ARGS));
    assert!(out.contains("3 trials"), "{out}");
    for g in &expected {
        assert!(out.contains(g), "{g} missing from {out}");
    }
    let cued: Vec<&str> = out
        .lines()
        .filter(|l| l.starts_with('['))
        .filter_map(|l| {
            let w: Vec<&str> = l.split_whitespace().collect();
            let rep = w.iter().position(|t| *t == "rep")?;
            w.get(rep + 2).copied()
        })
        .collect();
    let mut want: Vec<&str> = expected.clone();
    want.push("rest");
    want.sort();
    let mut got = cued.clone();
    got.sort();
    assert_eq!(got, want, "{out}");
}

/// Live control through the binary: a scripted task trial decoded by the centroid baseline on
/// the simulated sleeves, printed as the JSON and stored; bad input named.
#[test]
fn a_headless_live_trial_is_printed_and_stored() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    bin(d)
        .args(["user", "create", "--id", "P01", "--template"])
        .arg(repo("profiles/demo.toml"))
        .assert()
        .success();
    let e = fails(bin(d).args(["live", "--user", "P01", "--task", "make-tea", "--headless"]));
    assert!(
        e.contains("unknown task") && e.contains("drink-from-cup") && e.contains("open-door"),
        "{e}"
    );
    let e = fails(bin(d).args([
        "live",
        "--user",
        "P01",
        "--task",
        "open-door",
        "--headless",
        "--time-limit-s=-3",
    ]));
    assert!(e.contains("--time-limit-s -3"), "{e}");
    let list = ok(bin(d).args(["live", "--user", "P01", "--task", "list"]));
    assert_eq!(list.lines().count(), 11, "{list}");

    calibrate(d);
    let live = || {
        ok(bin(d).args([
            "live",
            "--user",
            "P01",
            "--task",
            "open-door",
            "--headless",
            "--pilot",
            "scripted",
            "--day",
            DAY,
            "--classifier",
            "centroid",
            "--time-limit-s",
            "30",
            "--format",
            "json",
        ]))
    };
    let json = live();
    // headless trials are deterministic from the seed: the same trial again
    assert_eq!(live(), json, "a second run of the same trial differs");

    let v: serde_json::Value = serde_json::from_str(&json).expect(&json);
    for key in [
        "task",
        "completed",
        "time_s",
        "mode_switches",
        "switching_time_s",
        "collisions",
    ] {
        assert!(v.get(key).is_some(), "{key} missing: {json}");
    }
    assert_eq!(v["task"], "open-door");
    let t = v["time_s"].as_f64().unwrap();
    assert!(t > 0.0 && t <= 30.0 + 0.05, "{json}");
    if v["completed"] == false {
        assert!(
            v["ended_by"].as_str().unwrap().contains("time limit"),
            "{json}"
        );
    }
    // the scripted pilot moved the robot through the decoder: commands were issued
    assert!(v["commands"].as_u64().unwrap() > 0, "{json}");

    // stored with every command
    let store = myoteleop::store::Store::open(&d.join("data").join("myoteleop.db")).unwrap();
    let trials = store.task_trials("P01", None).unwrap();
    assert_eq!(trials.len(), 2);
    assert_eq!(trials[0].commands, trials[1].commands);
    let r = &trials[0];
    assert_eq!(r.commands.len() as u64, v["commands"].as_u64().unwrap());
    assert_eq!(r.mode_changes.len() as u32, r.mode_switches);
    for c in &r.commands {
        assert!(
            c.until_ms - c.at_ms <= 100.0 + 1e-6,
            "rate-limited slot: {c:?}"
        );
    }
}

/// Every contact at three times its impedance raises each electrode's noise (0.04 µV per kΩ,
/// docs/SIMULATION.md) well above the floor the day's models learnt rest at; the simulated
/// participant's weak residual EMG is little above that floor, so the models read the resting
/// arm as a motion. The resting arms' score shows it. (The paper's full cue timing, two sets of
/// two repetitions: the shortened test protocols keep too little rest to train a usable model.)
#[test]
fn contacts_at_three_times_their_impedance_make_the_models_read_rest_as_a_motion() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    create_p01(d);
    for protocol in ["mvc.toml", "daily-calibration.toml"] {
        let text = std::fs::read_to_string(repo(&format!("sessions/{protocol}"))).unwrap();
        let text = text
            .replace("sets = 5", "sets = 2")
            .replace("repetitions = 3", "repetitions = 2");
        let path = d.join(protocol);
        std::fs::write(&path, text).unwrap();
        ok(bin(d)
            .args(["collect", "--user", "P01", "--protocol"])
            .arg(&path)
            .args(QUICK_ARGS));
    }
    ok(bin(d).args(["train", "--user", "P01", "--day", DAY]));
    let resting = |v: &serde_json::Value| {
        let (mut n, mut active) = (0.0, 0.0);
        for r in v["results"].as_array().unwrap() {
            n += r["resting_arm_decisions"].as_f64().unwrap();
            active += r["other_arm_active"].as_f64().unwrap();
        }
        1.0 - active / n
    };
    let donned = motion_test_json(d, &[]);
    let raised = motion_test_json(d, &["--impedance-factor", "3"]);
    assert!(
        resting(&donned) >= 0.85 && resting(&raised) < 0.5,
        "resting arms held rest in {} of their decisions at 3x impedance, {} as donned",
        resting(&raised),
        resting(&donned)
    );
    let table = motion_test_table(d, &["--impedance-factor", "3"]);
    assert!(
        table.contains("every contact impedance of both sleeves x3 from the day's donning"),
        "{table}"
    );
}
