//! `myoteleop review` through the binary on a database filled through the Store API: the
//! table mentions the days and accuracies, JSON has the tables, CSV writes every file with
//! its header, figures are PNG and SVG, and bad requests fail with one clear line.

#[path = "common/review_fixtures.rs"]
mod fixtures;

use std::path::Path;

use assert_cmd::Command;

fn bin(dir: &Path) -> Command {
    let mut c = Command::cargo_bin("myoteleop").unwrap();
    c.env("MYOTELEOP_DB", fixtures::db(dir));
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
    assert_eq!(e.trim_end().lines().count(), 1, "not one line: {e}");
    e
}

#[test]
fn review_prints_tables_json_csv_and_figures() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    fixtures::seed(d);

    let figs = d.join("figures");
    let text = ok(bin(d)
        .args(["review", "--user", "P01", "--figures"])
        .arg(&figs));
    for want in [
        "Review of P01: 4 study days, 2026-12-10 to 2026-12-13",
        "Standardized phase from day 3.",
        "2026-12-11  exploratory",
        "62.5 (5 classes)",
        "100.0 (3 classes)",
        "sleeve-shift",
        "drink-from-cup  teleop",
        "-34.0",
        "97.5",
        "excellent",
        "wrote",
    ] {
        assert!(text.contains(want), "{want} missing:\n{text}");
    }
    // day 2 has no right-hand model
    let day2 = text.lines().find(|l| l.contains("2026-12-11")).unwrap();
    assert!(day2.contains('—'), "{day2}");
    for stem in [
        "accuracy_by_day",
        "task_times",
        "autonomy_comparison",
        "questionnaires",
    ] {
        let png = std::fs::read(figs.join(format!("{stem}.png"))).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{stem}");
        assert!(png.len() > 10_000, "{stem}.png is {} bytes", png.len());
        let svg = std::fs::read_to_string(figs.join(format!("{stem}.svg"))).unwrap();
        assert!(svg.starts_with("<svg"), "{stem}.svg");
    }

    let json = ok(bin(d).args(["review", "--user", "P01", "--format", "json"]));
    let v: serde_json::Value = serde_json::from_str(&json).expect(&json);
    assert_eq!(v["user"], "P01");
    let days = v["days"].as_array().unwrap();
    assert_eq!(days.len(), 4);
    assert_eq!(days[1]["index"], 2);
    assert_eq!(days[1]["phase"], "exploratory");
    assert_eq!(days[1]["arms"][0]["arm"], "left");
    assert_eq!(days[1]["arms"][0]["test_accuracy_pct"], 62.5);
    assert_eq!(days[1]["arms"][0]["models"].as_array().unwrap().len(), 2);
    assert!(days[1]["arms"][1]["test_accuracy_pct"].is_null());
    assert_eq!(days[1]["recalibrations"][0]["reason"], "sleeve-shift");
    assert_eq!(
        days[2]["arms"][1]["confusion"][0],
        serde_json::json!([18, 1, 1])
    );
    assert_eq!(days[2]["motion_tests"][0]["completed"], 5);
    assert_eq!(v["trials"].as_array().unwrap().len(), 6);
    let tele = v["trends"]
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["condition"] == "teleop")
        .unwrap();
    assert_eq!(tele["slope_s_per_day"], -34.0);
    let align = v["autonomy"]
        .as_array()
        .unwrap()
        .iter()
        .find(|a| a["condition"] == "align")
        .unwrap();
    assert_eq!(align["time_s"]["mean"], 175.0);
    assert_eq!(align["vs_teleop_s"], -75.0);
    assert_eq!(v["questionnaires"][0]["sus_score"], 97.5);
    assert_eq!(v["survey_days"][0]["tlx_median"], 2.0);
    assert_eq!(v["accuracy_by_phase"][0]["phase"], "exploratory");

    let out = d.join("csv");
    ok(bin(d)
        .args(["review", "--user", "P01", "--format", "csv", "--out"])
        .arg(&out));
    for (file, header) in [
        (
            "accuracy_by_day.csv",
            "day,date,phase,arm,model_id,test_accuracy_pct",
        ),
        (
            "confusion.csv",
            "day,date,arm,model_id,true_gesture,predicted_gesture,windows",
        ),
        (
            "task_trials.csv",
            "day,date,seq,task,condition,pilot,completed,time_s",
        ),
        ("task_trends.csv", "task,condition,n,days,slope_s_per_day"),
        (
            "autonomy_comparison.csv",
            "task,condition,attempted,completed,mean_time_s",
        ),
        ("motion_tests.csv", "day,date,at_utc,tested,completed"),
        ("recalibrations.csv", "day,date,at_utc,reason,note"),
        ("questionnaires.csv", "day,date,at_utc,task,condition"),
    ] {
        let text = std::fs::read_to_string(out.join(file)).unwrap();
        assert!(text.starts_with(header), "{file}: {text}");
        assert!(text.lines().count() >= 2, "{file} has no rows");
    }
    let acc = std::fs::read_to_string(out.join("accuracy_by_day.csv")).unwrap();
    assert!(
        acc.contains("2,2026-12-11,exploratory,right,,,,,0,1"),
        "{acc}"
    );
}

#[test]
fn bad_requests_fail_with_one_line_naming_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    fixtures::seed(d);
    let e = fails(bin(d).args(["review", "--user", "nobody"]));
    assert!(e.contains("no user 'nobody'"), "{e}");
    let e = fails(bin(d).args(["review", "--user", "P02"]));
    assert!(
        e.contains("'P02' has no study days") && e.contains("myoteleop day --user P02"),
        "{e}"
    );
    let e = fails(bin(d).args(["review", "--user", "P01", "--format", "csv"]));
    assert!(e.contains("--out DIR"), "{e}");
    let e = fails(bin(d).args(["review", "--user", "P01", "--out", "x"]));
    assert!(e.contains("--format csv"), "{e}");
    // a figures folder that cannot be made names the path
    let file = d.join("plain-file");
    std::fs::write(&file, "x").unwrap();
    let e = fails(
        bin(d)
            .args(["review", "--user", "P01", "--figures"])
            .arg(file.join("figs")),
    );
    assert!(e.contains("plain-file"), "{e}");
}
