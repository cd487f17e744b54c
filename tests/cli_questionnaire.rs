//! `myoteleop questionnaire` through the binary: answers stored for a day's trial with the task
//! and autonomy taken from it, listed with their scores, exported; bad answers, a trial the day
//! does not have and a form with no answers each refused with one line naming the field and the
//! value, nothing stored.

#[path = "common/store_fixtures.rs"]
mod fixtures;

use std::path::{Path, PathBuf};

use assert_cmd::Command;
use myoteleop::autonomy::Condition;
use myoteleop::store::{Respondent, Store};

use fixtures::*;

const DAY: &str = "2026-12-14";

fn db(dir: &Path) -> PathBuf {
    dir.join("data").join("myoteleop.db")
}

fn bin(dir: &Path) -> Command {
    let mut c = Command::cargo_bin("myoteleop").unwrap();
    c.env("MYOTELEOP_DB", db(dir));
    c
}

fn ok(cmd: &mut Command) -> String {
    let out = cmd.assert().success().get_output().clone();
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The one-line reason of a failing command.
fn fails(cmd: &mut Command) -> String {
    let out = cmd.assert().failure().get_output().clone();
    let e = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!e.contains("panicked"), "{e}");
    assert_eq!(e.trim().lines().count(), 1, "one line: {e}");
    e
}

/// User P01 with two trials on DAY: `drink-from-cup` under align, then `open-door` teleop.
fn two_trials(dir: &Path) {
    let s = Store::open(&db(dir)).unwrap();
    s.create_user(&user("P01")).unwrap();
    let d = date(2026, 12, 14);
    for (task, c) in [
        ("drink-from-cup", Condition::Align),
        ("open-door", Condition::Teleop),
    ] {
        s.add_task_trial(&task_trial("P01", d, task, c)).unwrap();
    }
}

fn entry(dir: &Path, trial: &str) -> Command {
    let mut c = bin(dir);
    c.args([
        "questionnaire",
        "--user",
        "P01",
        "--day",
        DAY,
        "--trial",
        trial,
    ]);
    c
}

#[test]
fn answers_are_stored_for_the_days_trial_listed_with_scores_and_exported() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    two_trials(d);
    let out = ok(entry(d, "1").args(["--sus", "4,2,4,2,4,2,4,2,4,2", "--tlx", "3,2,2,2,3,1"]));
    assert_eq!(
        out.trim(),
        "questionnaire 1 stored for P01 on 2026-12-14 after trial 1 (drink-from-cup, align): \
         SUS 75.0 (good), NASA-TLX median 2.0"
    );
    // TLX only, as JSON
    let out = ok(entry(d, "2").args(["--tlx", "7,6,5,4,3,2", "--format", "json"]));
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["seq"], 2);
    assert_eq!(v["task_trial_seq"], 2);
    assert_eq!(v["task"], "open-door");
    assert_eq!(v["autonomy"], "teleop");
    assert_eq!(v["respondent"], "participant");
    assert!(v["sus"].is_null() && v["sus_score"].is_null(), "{out}");
    assert_eq!(v["tlx"]["mental"], 7);
    assert_eq!(v["tlx_median"], 4.5);

    let s = Store::open(&db(d)).unwrap();
    let q = s.questionnaires("P01", Some(date(2026, 12, 14))).unwrap();
    assert_eq!(q.len(), 2);
    assert_eq!(
        (q[0].task_trial_seq, q[0].autonomy, q[0].respondent),
        (Some(1), Condition::Align, Respondent::Participant)
    );
    assert_eq!(q[0].sus.unwrap().score(), 75.0);
    drop(s);

    let list = ok(bin(d).args(["questionnaire", "--user", "P01", "--list"]));
    let lines: Vec<&str> = list.lines().collect();
    assert_eq!(lines.len(), 3, "{list}");
    assert!(
        lines[0].contains("SUS") && lines[0].contains("TLX median"),
        "{list}"
    );
    assert!(
        lines[1].contains("drink-from-cup") && lines[1].contains("75.0 (good)"),
        "{list}"
    );
    assert!(lines[1].trim_end().ends_with("2.0"), "{list}");
    assert!(
        lines[2].contains("open-door") && lines[2].contains("skipped"),
        "{list}"
    );
    assert!(lines[2].trim_end().ends_with("4.5"), "{list}");
    let json = ok(bin(d).args([
        "questionnaire",
        "--user",
        "P01",
        "--list",
        "--day",
        DAY,
        "--format",
        "json",
    ]));
    let rows: Vec<serde_json::Value> = serde_json::from_str(&json).unwrap();
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[0]["sus_score"], 75.0);
    assert_eq!(rows[0]["sus_grade"], "good");

    let export = d.join("export");
    let out = ok(bin(d)
        .args(["export", "--user", "P01", "--out"])
        .arg(&export));
    assert!(out.contains("2 questionnaires"), "{out}");
    let text = std::fs::read_to_string(export.join("questionnaires.csv")).unwrap();
    let rows: Vec<&str> = text.lines().collect();
    assert_eq!(rows.len(), 3, "{text}");
    assert_eq!(
        rows[1],
        "2026-12-14,1,1,drink-from-cup,align,participant,4,2,4,2,4,2,4,2,4,2,75,3,2,2,2,3,1,2"
    );
    assert_eq!(
        rows[2],
        "2026-12-14,2,2,open-door,teleop,participant,,,,,,,,,,,,7,6,5,4,3,2,4.5"
    );
}

#[test]
fn bad_answers_are_refused_naming_the_field_and_value() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    two_trials(d);
    let e = fails(entry(d, "1").args(["--sus", "4,2,4,2,4,2,4,2,4,2,4"]));
    assert!(e.contains("--sus: 11 answers given, 10 expected"), "{e}");
    let e = fails(entry(d, "1").args(["--sus", "4,2,4,2,4,6,4,2,4,2"]));
    assert!(e.contains("--sus item 6: 6 is not 1–5"), "{e}");
    let e = fails(entry(d, "1").args(["--sus", "4,2,4,2,4,2,4,2,4,two"]));
    assert!(
        e.contains("--sus item 10: 'two' is not a number 1–5"),
        "{e}"
    );
    let e = fails(entry(d, "1").args(["--tlx", "3,2,9,2,3,1"]));
    assert!(e.contains("--tlx item 3 (temporal): 9 is not 1–7"), "{e}");
    let e = fails(&mut entry(d, "1"));
    assert!(e.contains("no answers") && e.contains("--sus"), "{e}");
    let s = Store::open(&db(d)).unwrap();
    assert!(s.questionnaires("P01", None).unwrap().is_empty());
}

#[test]
fn a_trial_the_day_does_not_have_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    two_trials(d);
    let tlx = ["--tlx", "3,2,2,2,3,1"];
    let e = fails(entry(d, "4").args(tlx));
    assert!(
        e.contains("trial 4 does not exist on 2026-12-14 (the day has 2)"),
        "{e}"
    );
    let e = fails(entry(d, "0").args(tlx));
    assert!(
        e.contains("trial 0 does not exist") && e.contains("count from 1"),
        "{e}"
    );
    let e = fails(bin(d).args([
        "questionnaire",
        "--user",
        "P01",
        "--day",
        "2026-12-15",
        "--trial",
        "1",
        "--tlx",
        "3,2,2,2,3,1",
    ]));
    assert!(
        e.contains("trial 1 does not exist on 2026-12-15 (the day has 0)"),
        "{e}"
    );
    let e = fails(bin(d).args([
        "questionnaire",
        "--user",
        "nobody",
        "--day",
        DAY,
        "--trial",
        "1",
        "--tlx",
        "3,2,2,2,3,1",
    ]));
    assert!(e.contains("nobody"), "{e}");
    let s = Store::open(&db(d)).unwrap();
    assert!(s.questionnaires("P01", None).unwrap().is_empty());
}
