//! `export_user`: file set, headers, row counts and values.

#[path = "common/store_fixtures.rs"]
mod fixtures;

use fixtures::*;
use myoteleop::autonomy::Condition;
use myoteleop::review::questionnaire::{SusAnswers, TlxAnswers};
use myoteleop::store::export::QUESTIONNAIRES_HEADER;
use myoteleop::store::{
    Day, Phase, QuestionnaireRecord, RecalibrationEvent, RecalibrationReason, Respondent,
    SessionKind, StoreError, export_user,
};

fn read_csv(path: &std::path::Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let header = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|rec| rec.unwrap().iter().map(String::from).collect())
        .collect();
    (header, rows)
}

#[test]
fn export_writes_the_tables_and_the_records_with_all_committed_data() {
    let (dir, _p, s) = temp_store();
    s.create_user(&user("p01")).unwrap();
    s.create_user(&user("p01-b")).unwrap();
    let d1 = date(2025, 3, 1);
    s.put_day(
        "p01",
        &Day {
            date: d1,
            phase: Phase::Standardized,
            notes: "day one".into(),
        },
    )
    .unwrap();
    let a = s.begin_session(new_session("p01", d1)).unwrap();
    for i in 0..3 {
        s.commit_trial(a.id, &trial(i), &heatmaps(i, 4)).unwrap();
    }
    let mut mvc = new_session("p01", date(2025, 3, 2));
    mvc.kind = SessionKind::Mvc;
    mvc.effort_band = None;
    let b = s.begin_session(mvc).unwrap();
    s.commit_trial(b.id, &trial(0), &heatmaps(7, 2)).unwrap();
    // another user whose id extends this one must not appear
    let other = s.begin_session(new_session("p01-b", d1)).unwrap();
    s.commit_trial(other.id, &trial(0), &heatmaps(0, 4))
        .unwrap();
    s.add_recalibration(&RecalibrationEvent {
        user: "p01".into(),
        date: d1,
        at_utc: "2025-03-01T10:00:00Z".into(),
        reason: RecalibrationReason::Impedance,
        note: String::new(),
    })
    .unwrap();
    // questionnaires after two task trials: both answered, then the TLX only; and one of the
    // other user's
    for (u, task, c) in [
        ("p01", "drink-from-cup", Condition::Align),
        ("p01", "open-door", Condition::Teleop),
        ("p01-b", "open-door", Condition::Teleop),
    ] {
        let seq = s.add_task_trial(&task_trial(u, d1, task, c)).unwrap();
        let both = seq == 1 && u == "p01";
        s.add_questionnaire(&QuestionnaireRecord {
            user: u.into(),
            date: d1,
            at_utc: "2025-03-01T11:00:00Z".into(),
            task_trial_seq: Some(seq),
            task: task.into(),
            autonomy: c,
            respondent: if both {
                Respondent::Participant
            } else {
                Respondent::Simulated
            },
            sus: both.then(|| SusAnswers::new([5, 1, 4, 2, 4, 2, 4, 2, 3, 4]).unwrap()),
            tlx: Some(TlxAnswers::new([2, 6, 3, 1, 4, 7]).unwrap()),
        })
        .unwrap();
    }

    let out = dir.path().join("export/p01");
    let sum = export_user(&s, "p01", &out).unwrap();
    assert_eq!((sum.sessions, sum.trials, sum.windows), (2, 4, 14));
    let names: Vec<String> = sum
        .files
        .iter()
        .map(|f| f.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        [
            "sessions.csv",
            "trials.csv",
            "windows.csv",
            "questionnaires.csv",
            "profile.json",
            "task_trials.jsonl",
            "motion_tests.jsonl",
            "vocab_decisions.jsonl",
            "models.jsonl",
            "donnings.jsonl"
        ]
    );
    assert_eq!(sum.questionnaires, 2);
    let leftovers = std::fs::read_dir(&out).unwrap().count();
    assert_eq!(leftovers, 10, "no temporary files remain");

    // task trials: one JSON record a line, as stored, with the seq questionnaires refer to
    let lines: Vec<serde_json::Value> = std::fs::read_to_string(out.join("task_trials.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(sum.task_trials, 2);
    let stored = s.task_trials("p01", None).unwrap();
    assert_eq!(
        lines.len(),
        stored.len(),
        "the other user's are not exported"
    );
    for (i, (line, t)) in lines.iter().zip(&stored).enumerate() {
        assert_eq!(line["seq"], i as u64 + 1);
        let back: myoteleop::store::TaskTrialRecord = serde_json::from_value(line.clone()).unwrap();
        assert_eq!(&back, t, "a lossless record");
    }
    assert_eq!(lines[0]["task"], "drink-from-cup");
    assert_eq!(lines[0]["autonomy"], "align");
    for empty in [
        "motion_tests.jsonl",
        "vocab_decisions.jsonl",
        "models.jsonl",
        "donnings.jsonl",
    ] {
        assert_eq!(
            std::fs::read_to_string(out.join(empty)).unwrap(),
            "",
            "{empty}"
        );
    }

    let (h, rows) = read_csv(&out.join("questionnaires.csv"));
    assert_eq!(h, QUESTIONNAIRES_HEADER);
    assert_eq!(
        (&h[..6], &h[16], &h[17], &h[22], &h[23]),
        (
            &[
                "date",
                "seq",
                "task_trial_seq",
                "task",
                "autonomy",
                "respondent"
            ]
            .map(String::from)[..],
            &"sus_score".to_string(),
            &"tlx_mental".to_string(),
            &"tlx_frustration".to_string(),
            &"tlx_median".to_string()
        )
    );
    assert_eq!(rows.len(), 2, "the other user's is not exported");
    // (4+4+3+3+3+3+3+3+2+1) · 2.5 = 72.5; TLX sorted 1,2,3,4,6,7 → median 3.5
    assert_eq!(
        rows[0],
        [
            "2025-03-01",
            "1",
            "1",
            "drink-from-cup",
            "align",
            "participant",
            "5",
            "1",
            "4",
            "2",
            "4",
            "2",
            "4",
            "2",
            "3",
            "4",
            "72.5",
            "2",
            "6",
            "3",
            "1",
            "4",
            "7",
            "3.5"
        ]
    );
    assert_eq!(
        &rows[1][..6],
        ["2025-03-01", "2", "2", "open-door", "teleop", "simulated"]
    );
    assert!(
        rows[1][6..17].iter().all(String::is_empty),
        "SUS skipped: {:?}",
        rows[1]
    );
    assert_eq!(rows[1][23], "3.5");

    let (h, rows) = read_csv(&out.join("sessions.csv"));
    assert_eq!(&h[..4], ["session_id", "user", "date", "seq_in_day"]);
    assert_eq!(rows.len(), 2);
    let col = |h: &[String], name: &str| h.iter().position(|c| c == name).unwrap();
    assert_eq!(
        rows[0][col(&h, "notes")],
        "note, with \"quotes\"",
        "quoted round trip"
    );
    assert_eq!(rows[0][col(&h, "committed_trials")], "3");
    assert_eq!(rows[1][col(&h, "kind")], "mvc");
    assert_eq!(rows[1][col(&h, "effort_low_pct")], "");
    assert_eq!(rows[0][col(&h, "gestures")], "rest;wrist-flexion;fist");

    let (h, rows) = read_csv(&out.join("trials.csv"));
    assert_eq!(h.len(), 23);
    assert_eq!(
        &h[..11],
        [
            "session_id",
            "date",
            "session_seq",
            "protocol",
            "kind",
            "effort_low_pct",
            "effort_high_pct",
            "trial_index",
            "set",
            "rep",
            "gesture"
        ]
    );
    assert_eq!(rows.len(), 4);
    let r1 = &rows[1];
    assert_eq!(r1[col(&h, "session_id")], a.id.to_string());
    assert_eq!(r1[col(&h, "date")], "2025-03-01");
    assert_eq!(r1[col(&h, "effort_low_pct")], "15");
    assert_eq!(r1[col(&h, "gesture")], "fist");
    assert_eq!(r1[col(&h, "label_left")], "fist");
    assert_eq!(r1[col(&h, "label_right")], "rest");
    assert_eq!(r1[col(&h, "effort_pct_mvc_left")], "21.5");
    assert_eq!(r1[col(&h, "hold_start_ms")], "11000");
    assert_eq!(r1[col(&h, "in_band")], "true");
    assert_eq!(r1[col(&h, "redo_of")], "");
    assert_eq!(rows[2][col(&h, "marked_for_redo")], "true");
    assert_eq!(rows[3][col(&h, "session_id")], b.id.to_string());

    let (h, rows) = read_csv(&out.join("windows.csv"));
    assert_eq!(h.len(), 4 + 256);
    assert_eq!(
        (
            &h[..4],
            h[4].as_str(),
            h[131].as_str(),
            h[132].as_str(),
            h[259].as_str()
        ),
        (
            &["session_id", "trial_index", "window", "gesture"].map(String::from)[..],
            "l0",
            "l127",
            "r0",
            "r127"
        )
    );
    assert_eq!(rows.len(), 14);
    let expected = heatmaps(2, 4)[3].0.clone();
    let row = rows
        .iter()
        .find(|r| r[0] == a.id.to_string() && r[1] == "2" && r[2] == "3")
        .unwrap();
    assert_eq!(row[3], "wrist-flexion");
    let values: Vec<f32> = row[4..].iter().map(|v| v.parse().unwrap()).collect();
    assert_eq!(values, expected, "values parse back bit-exactly");

    let profile: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("profile.json")).unwrap()).unwrap();
    assert_eq!(profile["user"]["id"], "p01");
    assert_eq!(profile["schema_version"], myoteleop::store::SCHEMA_VERSION);
    assert_eq!(profile["user"]["mvc_reference_uv"]["left"]["fist"], 123.5);
    assert_eq!(profile["days"][0]["phase"], "standardized");
    assert_eq!(profile["recalibrations"][0]["reason"], "impedance");
    let user_back: myoteleop::store::User =
        serde_json::from_value(profile["user"].clone()).unwrap();
    assert_eq!(user_back, user("p01"));
}

#[test]
fn exporting_an_unknown_user_names_it_and_writes_nothing() {
    let (dir, _p, s) = temp_store();
    let out = dir.path().join("out");
    let e = export_user(&s, "nobody", &out).unwrap_err();
    assert!(matches!(e, StoreError::UnknownUser { .. }));
    assert!(e.to_string().contains("'nobody'"), "{e}");
    assert!(!out.exists());
}

#[cfg(unix)]
#[test]
fn exported_files_are_private_and_a_rerun_replaces_them() {
    use std::os::unix::fs::PermissionsExt;
    let (dir, _p, s) = temp_store();
    s.create_user(&user("p01")).unwrap();
    let out = dir.path().join("out");
    export_user(&s, "p01", &out).unwrap();
    let sess = s
        .begin_session(new_session("p01", date(2025, 3, 1)))
        .unwrap();
    s.commit_trial(sess.id, &trial(0), &heatmaps(0, 1)).unwrap();
    let sum = export_user(&s, "p01", &out).unwrap();
    assert_eq!(sum.trials, 1);
    assert_eq!(read_csv(&out.join("trials.csv")).1.len(), 1);
    for f in &sum.files {
        assert_eq!(
            std::fs::metadata(f).unwrap().permissions().mode() & 0o777,
            0o600
        );
    }
}
