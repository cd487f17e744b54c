//! Daily training through the binary, on data the simulated participant produced through the
//! whole chain (sleeves → pipeline → cue engine → store): JSON shape, held-out accuracy that the
//! simulated physiology makes possible, stored and activated models, rollback, and clear errors.
//!
//! The quality thresholds are the (paper: 90.9 % left with five gestures, 98.0 % right
//! with three; right with five clearly worse); the simulator is never tuned by these tests.

mod common;

use std::path::Path;

use assert_cmd::Command;
use common::{quick_protocol, repo};
use serde_json::Value;

fn bin(dir: &Path) -> Command {
    let mut c = Command::cargo_bin("myoteleop").unwrap();
    c.env("MYOTELEOP_DB", dir.join("data").join("myoteleop.db"));
    c
}

fn json(cmd: &mut Command) -> Value {
    let out = cmd.assert().success().get_output().clone();
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("not JSON ({e}): {}", String::from_utf8_lossy(&out.stdout)))
}

/// MVC and two full daily-calibration sessions (75 trials each, the paper's timing and its
/// smallest day: both effort bands) of a user made from `template`, simulated 100x faster than
/// real time. The held-out set is the final 10 % of each gesture's trials, so one session would
/// leave one or two test trials per gesture: too few to tell five gestures from three.
fn calibrated_user(dir: &Path, id: &str, template: &str, seed: &str) {
    bin(dir)
        .args(["user", "create", "--id", id, "--template"])
        .arg(repo(template))
        .assert()
        .success();
    for protocol in [
        "sessions/mvc.toml",
        "sessions/daily-calibration.toml",
        "sessions/daily-calibration.toml",
    ] {
        bin(dir)
            .args([
                "collect",
                "--user",
                id,
                "--headless",
                "--speed",
                "100",
                "--no-recording",
            ])
            .args(["--date", "2026-03-02", "--seed", seed, "--protocol"])
            .arg(repo(protocol))
            .assert()
            .success();
    }
}

fn arm<'a>(report: &'a Value, name: &str) -> &'a Value {
    report["arms"]
        .as_array()
        .unwrap()
        .iter()
        .find(|a| a["arm"] == name)
        .unwrap_or_else(|| panic!("no {name} arm in {report}"))
}

fn accuracy(a: &Value) -> f64 {
    a["test_accuracy"].as_f64().unwrap()
}

/// Checks one arm's report against itself: the confusion matrix is classes × classes, its
/// diagonal over its total is the reported accuracy, and the kept epoch has the lowest
/// validation loss.
fn check_consistent(a: &Value) {
    let classes = a["classes"].as_array().unwrap().len();
    let m: Vec<Vec<u64>> = serde_json::from_value(a["confusion"].clone()).unwrap();
    assert_eq!(m.len(), classes);
    assert!(m.iter().all(|r| r.len() == classes));
    let total: u64 = m.iter().flatten().sum();
    let diag: u64 = (0..classes).map(|i| m[i][i]).sum();
    assert_eq!(total, a["test_windows"].as_u64().unwrap());
    assert!((diag as f64 / total as f64 - accuracy(a)).abs() < 1e-4);
    let val: Vec<f64> = serde_json::from_value(a["val_loss"].clone()).unwrap();
    assert_eq!(val.len(), 3, "three epochs");
    let best = a["best_epoch"].as_u64().unwrap() as usize - 1;
    assert!(val.iter().all(|v| val[best] <= *v), "{val:?} kept {best}");
    // Each class has held-out windows: the final 10 % of its trials.
    assert!(m.iter().all(|r| r.iter().sum::<u64>() > 0), "{m:?}");
}

/// Runs `a` and `b` at once: the two users' collections and trainings are independent, and
/// each alone leaves part of the two cores idle. (Each user has a database of its own: one
/// database is open in one process at a time.)
fn both<A: Send, B: Send>(a: impl FnOnce() -> A + Send, b: impl FnOnce() -> B + Send) -> (A, B) {
    std::thread::scope(|s| {
        let a = s.spawn(a);
        let b = b();
        (a.join().expect("first job panicked"), b)
    })
}

#[test]
fn the_default_participant_trains_to_the_papers_accuracy_and_five_right_gestures_are_worse() {
    let dir = tempfile::tempdir().unwrap();
    let (dp, dx) = (dir.path().join("p1"), dir.path().join("x1"));
    both(
        || calibrated_user(&dp, "p1", "profiles/study-participant.toml", "7"),
        || calibrated_user(&dx, "x1", "profiles/exploratory.toml", "7"),
    );

    let (p1, x1) = both(
        || json(bin(&dp).args(["train", "--user", "p1", "--format", "json"])),
        || {
            json(bin(&dx).args([
                "train", "--user", "x1", "--arm", "right", "--format", "json",
            ]))
        },
    );
    assert_eq!(p1["day"], "2026-03-02");
    let (left, right3) = (arm(&p1, "left"), arm(&p1, "right"));
    check_consistent(left);
    check_consistent(right3);
    assert_eq!(left["classes"].as_array().unwrap().len(), 5);
    assert_eq!(right3["classes"].as_array().unwrap().len(), 3);
    assert!(
        accuracy(left) >= 0.88,
        "left, five gestures: {}",
        accuracy(left)
    );
    assert!(
        accuracy(right3) >= 0.95,
        "right, three: {}",
        accuracy(right3)
    );
    assert_eq!(left["activated"], true);

    let right5 = arm(&x1, "right");
    check_consistent(right5);
    assert_eq!(right5["classes"].as_array().unwrap().len(), 5);
    assert!(
        accuracy(right5) < accuracy(right3) - 0.03,
        "right five {} vs three {}",
        accuracy(right5),
        accuracy(right3)
    );
}

#[test]
fn models_are_stored_one_active_per_arm_and_an_earlier_one_can_be_reactivated() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    bin(d)
        .args(["user", "create", "--id", "p1", "--template"])
        .arg(repo("profiles/study-participant.toml"))
        .assert()
        .success();
    // MVC, then a short daily session (2 sets × 2 repetitions): enough windows to train on.
    for (protocol, sets, reps) in [("mvc.toml", 1, 1), ("daily-calibration.toml", 2, 2)] {
        bin(d)
            .args(["collect", "--user", "p1", "--headless", "--speed", "100"])
            .args(["--no-recording", "--date", "2026-03-02", "--protocol"])
            .arg(quick_protocol(d, protocol, sets, reps))
            .assert()
            .success();
    }
    let first = json(bin(d).args(["train", "--user", "p1", "--format", "json"]));
    assert_eq!(arm(&first, "left")["activated"], true);
    let first_left = arm(&first, "left")["model_id"].as_u64().unwrap();

    let again = json(bin(d).args([
        "train",
        "--user",
        "p1",
        "--arm",
        "left",
        "--keep-previous",
        "--seed",
        "2",
        "--format",
        "json",
    ]));
    let new_id = arm(&again, "left")["model_id"].as_u64().unwrap();
    assert_ne!(new_id, first_left);
    assert_eq!(arm(&again, "left")["activated"], false);
    let active = |models: &Value| -> Vec<u64> {
        models
            .as_array()
            .unwrap()
            .iter()
            .filter(|m| m["active"] == true)
            .map(|m| m["id"].as_u64().unwrap())
            .collect()
    };
    let models = json(bin(d).args(["model", "list", "--user", "p1", "--format", "json"]));
    assert_eq!(models.as_array().unwrap().len(), 3, "{models}");
    let before = active(&models);
    assert_eq!(before.len(), 2, "one active model per arm: {models}");
    assert!(before.contains(&first_left) && !before.contains(&new_id));
    // a past day needs a reason: it changes which model that day's review reports
    let out = bin(d)
        .args(["model", "activate", "--user", "p1", "--arm", "left", "--id"])
        .arg(new_id.to_string())
        .args(["--day", "2026-03-01"])
        .assert()
        .failure()
        .get_output()
        .clone();
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(
        e.contains("--day 2026-03-01 is before today") && e.contains("say why with --reason"),
        "{e}"
    );
    // a model cannot decode on a day before its data's
    let out = bin(d)
        .args(["model", "activate", "--user", "p1", "--arm", "left", "--id"])
        .arg(new_id.to_string())
        .args(["--day", "2026-03-01", "--reason", "entered late"])
        .assert()
        .failure()
        .get_output()
        .clone();
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(
        e.contains(&format!(
            "left arm model {new_id} was trained for 2026-03-02, after 2026-03-01"
        )),
        "{e}"
    );
    bin(d)
        .args(["model", "activate", "--user", "p1", "--arm", "left", "--id"])
        .arg(new_id.to_string())
        .args([
            "--day",
            "2026-03-02",
            "--reason",
            "entered after the session",
        ])
        .assert()
        .success();
    let models = json(bin(d).args(["model", "list", "--user", "p1", "--format", "json"]));
    let after = active(&models);
    assert_eq!(after.len(), 2, "{models}");
    assert!(after.contains(&new_id) && !after.contains(&first_left));

    // Fine-tuning starts from the active model: one epoch whose first batches are already
    // right, where a fresh model's first epoch starts at chance (loss ≈ ln 3 = 1.1).
    let tuned = json(bin(d).args([
        "train",
        "--user",
        "p1",
        "--arm",
        "left",
        "--fine-tune",
        "--epochs",
        "1",
        "--format",
        "json",
    ]));
    let left = arm(&tuned, "left");
    assert_eq!(left["fine_tuned_from"], new_id, "{tuned}");
    assert_eq!(left["previous_active"], new_id);
    let loss = |a: &Value| a["train_loss"][0].as_f64().unwrap();
    let fresh = arm(&again, "left");
    assert!(fresh["fine_tuned_from"].is_null());
    assert!(
        loss(left) < 0.5 * loss(fresh),
        "first-epoch loss fine-tuned {} against fresh {}",
        loss(left),
        loss(fresh)
    );
    assert!(accuracy(left) >= accuracy(fresh) - 0.05, "{tuned}");

    // Rolling the day back to its first model: the review headlines that one (the last
    // activated for the day), not the fine-tuned model trained last, and says what became of
    // the others.
    let tuned_id = left["model_id"].as_u64().unwrap();
    bin(d)
        .args(["model", "activate", "--user", "p1", "--arm", "left", "--id"])
        .arg(first_left.to_string())
        .args([
            "--day",
            "2026-03-02",
            "--reason",
            "  fine-tuned model misfired on fist ",
        ])
        .assert()
        .success()
        .stdout(format!(
            "left arm decodes with model {first_left} from 2026-03-02 (was {tuned_id})\n"
        ));
    bin(d)
        .args([
            "day",
            "--user",
            "p1",
            "--date",
            "2026-03-02",
            "--phase",
            "exploratory",
        ])
        .assert()
        .success();
    // the log, in the order of the activations: first, new, tuned, first
    let log = json(bin(d).args([
        "model", "log", "--user", "p1", "--arm", "left", "--format", "json",
    ]));
    let ids: Vec<(u64, Value)> = log
        .as_array()
        .unwrap()
        .iter()
        .map(|e| (e["model_id"].as_u64().unwrap(), e["previous"].clone()))
        .collect();
    assert_eq!(
        ids,
        vec![
            (first_left, Value::Null),
            (new_id, first_left.into()),
            (tuned_id, new_id.into()),
            (first_left, tuned_id.into()),
        ]
    );
    assert!(
        log.as_array()
            .unwrap()
            .iter()
            .all(|e| e["date"] == "2026-03-02")
    );
    // the reasons given, trimmed; training's own activations give none
    let reasons: Vec<Value> = log
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["reason"].clone())
        .collect();
    assert_eq!(
        reasons,
        vec![
            Value::Null,
            "entered after the session".into(),
            Value::Null,
            "fine-tuned model misfired on fist".into(),
        ]
    );
    let log_table = bin(d)
        .args(["model", "log", "--user", "p1", "--arm", "left"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let log_table = String::from_utf8_lossy(&log_table);
    assert!(
        log_table.contains("because: fine-tuned model misfired on fist"),
        "{log_table}"
    );
    // the export carries the log
    let export = d.join("export");
    bin(d)
        .args(["export", "--user", "p1", "--out"])
        .arg(&export)
        .assert()
        .success();
    let profile: Value =
        serde_json::from_str(&std::fs::read_to_string(export.join("profile.json")).unwrap())
            .unwrap();
    let exported: Vec<&Value> = profile["model_activations"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["arm"] == "left")
        .collect();
    assert_eq!(exported, log.as_array().unwrap().iter().collect::<Vec<_>>());
    let review = json(bin(d).args(["review", "--user", "p1", "--format", "json"]));
    let left_day = review["days"][0]["arms"]
        .as_array()
        .unwrap()
        .iter()
        .find(|a| a["arm"] == "left")
        .unwrap()
        .clone();
    assert_eq!(left_day["model_id"], first_left, "{left_day}");
    assert_eq!(left_day["headline"], "activated");
    let fate: Vec<(u64, Value)> = left_day["models"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| (m["id"].as_u64().unwrap(), m["fate"].clone()))
        .collect();
    // activated in the order first, new, tuned, first
    assert_eq!(
        fate,
        vec![
            (first_left, "decoded".into()),
            (new_id, "replaced".into()),
            (tuned_id, "rolled-back".into()),
        ]
    );
    let table = bin(d)
        .args(["review", "--user", "p1"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let table = String::from_utf8_lossy(&table);
    assert!(
        table.contains(&format!("#{first_left} today"))
            && table.contains(&format!("#{tuned_id} today"))
            && table.contains("(replaced)")
            && table.contains("(rolled back)"),
        "{table}"
    );
}

#[test]
fn training_without_data_says_what_is_missing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let err = |cmd: &mut Command| {
        let out = cmd.assert().failure().get_output().clone();
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let e = err(bin(d).args(["train", "--user", "nobody"]));
    assert!(e.contains("no user 'nobody'"), "{e}");
    bin(d)
        .args(["user", "create", "--id", "p1", "--template"])
        .arg(repo("profiles/study-participant.toml"))
        .assert()
        .success();
    let e = err(bin(d).args(["train", "--user", "p1"]));
    assert!(e.contains("no collection sessions"), "{e}");
    let e = err(bin(d).args(["train", "--user", "p1", "--day", "2026-03-02"]));
    assert!(e.contains("no collection trials on 2026-03-02"), "{e}");
    let e = err(bin(d).args([
        "model", "activate", "--user", "p1", "--arm", "left", "--id", "9",
    ]));
    assert!(e.contains("no left arm model 9"), "{e}");
}
