//! Learned mode switching against independent references: libsvm-rs against scikit-learn's
//! SVC (LIBSVM) on the same fixture, the features against scipy's rotations, and the
//! `modeswitch` commands as a researcher runs them.

use std::path::{Path, PathBuf};

use assert_cmd::Command;
use myoteleop::autonomy::modeswitch::csv::read_features;
use myoteleop::autonomy::modeswitch::features::{pose, sample_features};
use myoteleop::autonomy::modeswitch::{
    DemoSample, ModeClass, ModeSwitchModel, SvmParams, features,
};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/modeswitch")
        .join(name)
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn bin(dir: &Path) -> Command {
    let mut c = Command::cargo_bin("myoteleop").unwrap();
    c.env("MYOTELEOP_DB", dir.join("db").join("myoteleop.db"));
    c
}

#[test]
fn libsvm_rs_agrees_with_scikit_learn_on_the_fixture() {
    let train = read_features(&fixture("train.csv")).unwrap();
    let test = read_features(&fixture("test.csv")).unwrap();
    let sk = json(&fixture("sklearn.json"));
    let m = ModeSwitchModel::fit_points(&train.x, &train.y, SvmParams::default()).unwrap();
    let acc = m.accuracy(&test.x, &test.y);
    let sk_acc = sk["test_accuracy"].as_f64().unwrap();
    assert!(
        (acc - sk_acc).abs() <= 0.01,
        "libsvm-rs {acc:.4} vs scikit-learn {sk_acc:.4}"
    );
    let sk_labels: Vec<u64> = sk["test_labels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert_eq!(sk_labels.len(), test.x.len());
    let same = test
        .x
        .iter()
        .zip(&sk_labels)
        .filter(|(v, l)| m.predict(**v).label() as u64 == **l)
        .count();
    let agreement = same as f64 / test.x.len() as f64;
    assert!(agreement >= 0.99, "label agreement {agreement:.4}");
    let sk_sv: u64 = sk["n_support"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .sum();
    let ours = m.support_vectors() as f64;
    assert!(
        (ours - sk_sv as f64).abs() <= 0.05 * sk_sv as f64,
        "support vectors {ours} vs {sk_sv}"
    );
    println!(
        "fixture: libsvm-rs accuracy {acc:.4}, scikit-learn {sk_acc:.4}, label agreement {agreement:.4}, support vectors {ours} vs {sk_sv}"
    );
    // the fast decision function gives libsvm-rs's own labels
    for v in &test.x {
        assert_eq!(m.predict(*v), m.predict_libsvm(*v));
    }
}

#[test]
fn features_match_scipys_distance_and_rotation_angle() {
    let poses = json(&fixture("poses.json"));
    let arr = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    for p in poses.as_array().unwrap() {
        let e = arr(&p["ee_position_m"]);
        let eq = arr(&p["ee_orientation_wxyz"]);
        let g = arr(&p["goal_position_m"]);
        let gq = arr(&p["goal_orientation_wxyz"]);
        let ee = pose([e[0], e[1], e[2]], [eq[0], eq[1], eq[2], eq[3]]);
        let goal = pose([g[0], g[1], g[2]], [gq[0], gq[1], gq[2], gq[3]]);
        let [d, a] = features(&ee, &goal);
        let (d_ref, a_ref) = (
            p["distance_m"].as_f64().unwrap(),
            p["angle_rad"].as_f64().unwrap(),
        );
        assert!((d - d_ref).abs() < 1e-12, "{d} vs {d_ref}");
        assert!((a - a_ref).abs() < 1e-7, "{a} vs {a_ref}");
        // the same through a stored sample
        let s = DemoSample {
            t_s: 0.0,
            ee_position_m: [e[0], e[1], e[2]],
            ee_orientation_wxyz: [eq[0], eq[1], eq[2], eq[3]],
            goal_position_m: [g[0], g[1], g[2]],
            goal_orientation_wxyz: [gq[0], gq[1], gq[2], gq[3]],
            mode: ModeClass::Wrist,
        };
        assert_eq!(sample_features(&s), [d, a]);
    }
}

#[test]
fn train_then_eval_round_trips_and_prints_json() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("m.json");
    bin(dir.path())
        .args(["modeswitch", "train", "--demos"])
        .arg(fixture("train.csv"))
        .arg("--out")
        .arg(&model)
        .assert()
        .success();
    let out = bin(dir.path())
        .args(["modeswitch", "eval", "--model"])
        .arg(&model)
        .arg("--demos")
        .arg(fixture("test.csv"))
        .args(["--format", "json"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let v: serde_json::Value = serde_json::from_slice(&out).unwrap();
    assert_eq!(v["samples"], 1500);
    let sk = json(&fixture("sklearn.json"))["test_accuracy"]
        .as_f64()
        .unwrap();
    let acc = v["accuracy"].as_f64().unwrap();
    assert!((acc - sk).abs() <= 0.01, "{acc} vs {sk}");
    // the saved model is the library's
    let m = ModeSwitchModel::load(&model).unwrap();
    let test = read_features(&fixture("test.csv")).unwrap();
    assert_eq!(m.accuracy(&test.x, &test.y), acc);
}

#[test]
fn a_bad_csv_is_one_line_naming_file_line_and_value() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "distance,alignment,mode\n0.1,0.2,0\n0.3,0.4,wrist\n").unwrap();
    let out = bin(dir.path())
        .args(["modeswitch", "train", "--demos"])
        .arg(&bad)
        .arg("--out")
        .arg(dir.path().join("m.json"))
        .assert()
        .failure()
        .get_output()
        .clone();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    let lines: Vec<_> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "{err}");
    assert!(lines[0].contains(&format!("{}:3", bad.display())), "{err}");
    assert!(lines[0].contains("'mode' = 'wrist'"), "{err}");
    assert!(!dir.path().join("m.json").exists());
    // one class only, and a model that is not one
    std::fs::write(&bad, "distance,alignment,mode\n0.1,0.2,0\n0.3,0.4,0\n").unwrap();
    let out = bin(dir.path())
        .args(["modeswitch", "train", "--demos"])
        .arg(&bad)
        .arg("--out")
        .arg(dir.path().join("m.json"))
        .assert()
        .failure()
        .get_output()
        .clone();
    assert!(String::from_utf8_lossy(&out.stderr).contains("both classes"));
    let out = bin(dir.path())
        .args(["modeswitch", "eval", "--model"])
        .arg(&bad)
        .arg("--demos")
        .arg(fixture("test.csv"))
        .assert()
        .failure()
        .get_output()
        .clone();
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a mode-switch model"));
    // hyperparameters that train nothing useful, an empty evaluation set, a user that is not
    let fails = |c: &mut assert_cmd::Command| {
        String::from_utf8_lossy(&c.assert().failure().get_output().stderr).into_owned()
    };
    for (flag, v) in [
        ("--c", "nan"),
        ("--c", "0"),
        ("--gamma", "inf"),
        ("--gamma", "1e300"),
    ] {
        let e = fails(
            bin(dir.path())
                .args(["modeswitch", "train", "--demos"])
                .arg(fixture("train.csv"))
                .arg("--out")
                .arg(dir.path().join("m.json"))
                .args([flag, v]),
        );
        assert!(
            e.contains(&format!("{flag} ")) && e.contains("must be a number above 0"),
            "{e}"
        );
    }
    assert!(!dir.path().join("m.json").exists());
    let good = dir.path().join("good.json");
    bin(dir.path())
        .args(["modeswitch", "train", "--demos"])
        .arg(fixture("train.csv"))
        .arg("--out")
        .arg(&good)
        .assert()
        .success();
    std::fs::write(&bad, "distance,alignment,mode\n").unwrap();
    let e = fails(
        bin(dir.path())
            .args(["modeswitch", "eval", "--model"])
            .arg(&good)
            .arg("--demos")
            .arg(&bad),
    );
    assert!(e.contains("bad.csv: no samples to evaluate on"), "{e}");
    let e = fails(
        bin(dir.path())
            .args(["modeswitch", "demos", "--user", "nobody", "--out"])
            .arg(dir.path().join("d.csv")),
    );
    assert!(e.contains("no user 'nobody'"), "{e}");
}

#[test]
fn tables_generate_store_and_evaluate_simulated_demonstrations() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("tables.db");
    let run = || {
        let out = bin(dir.path())
            .args(["modeswitch", "tables", "--db"])
            .arg(&db)
            .args(["--demos", "5", "--rate-hz", "10", "--format", "json"])
            .assert()
            .success()
            .get_output()
            .stdout
            .clone();
        serde_json::from_slice::<serde_json::Value>(&out).unwrap()
    };
    // 5 demos per user and task (3 train, 2 test) at 10 Hz keeps this to seconds
    let t = run();
    for (name, cells) in [("table1", 4), ("table2", 2), ("table3", 4)] {
        let v = t[name].as_array().unwrap();
        assert_eq!(v.len(), cells, "{name}");
        for c in v {
            assert!(c["samples"].as_u64().unwrap() > 50, "{c}");
            let acc = c["accuracy"].as_f64().unwrap();
            assert!((0.0..=1.0).contains(&acc), "{c}");
            if name != "table3" {
                assert!(acc > 0.55, "{name}: {c}");
            }
        }
    }
    let mean1 = t["table1"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["accuracy"].as_f64().unwrap())
        .sum::<f64>()
        / 4.0;
    assert!(mean1 > 0.65, "Table I mean {mean1}");
    assert_eq!(t["table1"][0]["train_demos"], 3);
    assert_eq!(t["table1"][0]["test_demos"], 2);
    assert_eq!(t["table3"][2]["model"], "generic");
    assert_eq!(t["table3"][2]["train_demos"], 12);
    // the second run reads the stored demonstrations: the same tables
    let again = run();
    for name in ["table1", "table2", "table3"] {
        for (a, b) in t[name]
            .as_array()
            .unwrap()
            .iter()
            .zip(again[name].as_array().unwrap())
        {
            assert_eq!(a["accuracy"], b["accuracy"]);
            assert_eq!(a["samples"], b["samples"]);
        }
    }
    // and a researcher can export them
    let csv = dir.path().join("u1.csv");
    bin(dir.path())
        .args(["modeswitch", "demos", "--db"])
        .arg(&db)
        .args(["--user", "sim-user1", "--out"])
        .arg(&csv)
        .assert()
        .success();
    let set = read_features(&csv).unwrap();
    assert!(set.x.len() > 100);
    assert!(set.y.contains(&ModeClass::Wrist) && set.y.contains(&ModeClass::Translation));
}

#[test]
fn bench_modeswitch_reports_fit_and_prediction_times() {
    let dir = tempfile::tempdir().unwrap();
    let out = bin(dir.path())
        .args([
            "bench",
            "modeswitch",
            "--points",
            "1500",
            "--format",
            "json",
            "--save-data",
        ])
        .arg(dir.path().join("data"))
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let v: serde_json::Value = serde_json::from_slice(&out).unwrap();
    assert_eq!(v["points"], 1500);
    assert!(v["fit_s"].as_f64().unwrap() > 0.0);
    assert!(v["predict_median_us"].as_f64().unwrap() > 0.0);
    assert!(v["test_accuracy"].as_f64().unwrap() > 0.7);
    assert!(
        read_features(&dir.path().join("data/train.csv"))
            .unwrap()
            .x
            .len()
            == 1500
    );
}
