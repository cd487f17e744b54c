//! The store through its public API: round trips, range scans, sequencing, atomicity, schema
//! versions, permissions and corruption.

#[path = "common/store_fixtures.rs"]
mod fixtures;

use std::collections::BTreeMap;

use fixtures::*;
use myoteleop::store::{
    Day, Heatmap, Phase, RecalibrationEvent, RecalibrationReason, SCHEMA_VERSION, SessionStatus,
    Store, StoreError,
};
use proptest::prelude::*;

#[test]
fn every_record_type_round_trips() {
    let (_d, _p, s) = temp_store();
    let u = user("p01");
    s.create_user(&u).unwrap();
    assert_eq!(s.user("p01").unwrap(), Some(u.clone()));
    assert_eq!(s.users().unwrap(), vec![u]);

    let day = Day {
        date: date(2025, 3, 1),
        phase: Phase::Standardized,
        notes: "sleeves re-wetted".into(),
    };
    s.put_day("p01", &day).unwrap();
    assert_eq!(s.day("p01", day.date).unwrap(), Some(day.clone()));
    assert_eq!(s.day("p01", date(2025, 3, 2)).unwrap(), None);

    let begun = s.begin_session(new_session("p01", day.date)).unwrap();
    assert_eq!((begun.id, begun.seq_in_day), (1, 1));
    assert_eq!(s.session(begun.id).unwrap(), Some(begun.clone()));
    assert_eq!(s.session(99).unwrap(), None);

    let windows = heatmaps(0, 100);
    s.commit_trial(begun.id, &trial(0), &windows).unwrap();
    s.commit_trial(begun.id, &trial(1), &heatmaps(1, 3))
        .unwrap();
    assert_eq!(s.trials(begun.id).unwrap(), vec![trial(0), trial(1)]);
    assert_eq!(s.trial_windows(begun.id, 0).unwrap(), windows);
    assert_eq!(s.trial_windows(begun.id, 1).unwrap(), heatmaps(1, 3));

    let mut done = begun.clone();
    done.status = SessionStatus::Completed;
    done.ended_utc = Some("2025-03-01T09:40:00Z".into());
    s.update_session(&done).unwrap();
    assert_eq!(s.session(begun.id).unwrap(), Some(done));

    let e = RecalibrationEvent {
        user: "p01".into(),
        date: day.date,
        at_utc: "2025-03-01T11:00:00Z".into(),
        reason: RecalibrationReason::SleeveShift,
        note: "left sleeve slid 1 cm".into(),
    };
    s.add_recalibration(&e).unwrap();
    assert_eq!(s.recalibrations("p01", None).unwrap(), vec![e]);
}

#[test]
fn data_survives_reopening() {
    let (_d, path, s) = temp_store();
    s.create_user(&user("p01")).unwrap();
    let sess = s
        .begin_session(new_session("p01", date(2025, 3, 1)))
        .unwrap();
    s.commit_trial(sess.id, &trial(0), &heatmaps(0, 10))
        .unwrap();
    drop(s);
    let s = Store::open(&path).unwrap();
    assert_eq!(s.trials(sess.id).unwrap(), vec![trial(0)]);
    assert_eq!(s.trial_windows(sess.id, 0).unwrap(), heatmaps(0, 10));
    // ids stay monotonic across reopening
    let next = s
        .begin_session(new_session("p01", date(2025, 3, 1)))
        .unwrap();
    assert_eq!((next.id, next.seq_in_day), (2, 2));
}

#[test]
fn seq_in_day_counts_per_user_and_date_and_scans_stay_in_their_user_and_day() {
    let (_d, _p, s) = temp_store();
    for id in ["a", "a-b", "ab"] {
        s.create_user(&user(id)).unwrap();
    }
    let d1 = date(2025, 3, 1);
    let d2 = date(2025, 3, 2);
    // interleaved on purpose
    let plan = [
        ("ab", d2),
        ("a", d2),
        ("a", d1),
        ("a-b", d1),
        ("a", d2),
        ("a", d1),
        ("ab", d2),
    ];
    let mut got = Vec::new();
    for (u, d) in plan {
        let sess = s.begin_session(new_session(u, d)).unwrap();
        got.push((u, d, sess.id, sess.seq_in_day));
    }
    let seqs: Vec<u32> = got.iter().map(|g| g.3).collect();
    assert_eq!(seqs, [1, 1, 1, 1, 2, 2, 2]);
    let ids: Vec<u64> = got.iter().map(|g| g.2).collect();
    assert_eq!(ids, [1, 2, 3, 4, 5, 6, 7]);

    let a_all: Vec<_> = s
        .sessions("a", None)
        .unwrap()
        .into_iter()
        .map(|x| (x.date, x.seq_in_day, x.id))
        .collect();
    assert_eq!(a_all, [(d1, 1, 3), (d1, 2, 6), (d2, 1, 2), (d2, 2, 5)]);
    let a_d2: Vec<_> = s
        .sessions("a", Some(d2))
        .unwrap()
        .into_iter()
        .map(|x| x.id)
        .collect();
    assert_eq!(a_d2, [2, 5]);
    assert!(s.sessions("a-b", Some(d2)).unwrap().is_empty());
    assert_eq!(s.sessions("ab", None).unwrap().len(), 2);
    assert!(s.sessions("a", Some(date(2025, 3, 3))).unwrap().is_empty());

    for (u, dates) in [("a", vec![d2, d1]), ("ab", vec![d1])] {
        for d in dates {
            s.put_day(
                u,
                &Day {
                    date: d,
                    phase: Phase::Exploratory,
                    notes: u.into(),
                },
            )
            .unwrap();
        }
    }
    let a_days: Vec<_> = s
        .days("a")
        .unwrap()
        .into_iter()
        .map(|d| (d.date, d.notes))
        .collect();
    assert_eq!(a_days, [(d1, "a".to_string()), (d2, "a".to_string())]);
    assert!(s.days("a-b").unwrap().is_empty());
}

#[test]
fn unknown_and_invalid_users_are_named() {
    let (_d, _p, s) = temp_store();
    let e = s.sessions("ghost", None).unwrap_err();
    assert_eq!(e.to_string(), "no user 'ghost' in the database");
    let e = s
        .begin_session(new_session("ghost", date(2025, 1, 1)))
        .unwrap_err();
    assert!(matches!(e, StoreError::UnknownUser { .. }), "{e}");
    let e = s.user("bad id").unwrap_err();
    assert!(e.to_string().contains("invalid user id 'bad id'"), "{e}");
    let mut u = user("p01");
    u.id = "a/b".into();
    assert!(matches!(
        s.create_user(&u),
        Err(StoreError::InvalidUserId { .. })
    ));
}

#[test]
fn a_duplicate_trial_is_rejected_and_leaves_the_stored_one_unchanged() {
    let (_d, _p, s) = temp_store();
    s.create_user(&user("p01")).unwrap();
    let sess = s
        .begin_session(new_session("p01", date(2025, 3, 1)))
        .unwrap();
    s.commit_trial(sess.id, &trial(0), &heatmaps(0, 100))
        .unwrap();

    let mut impostor = trial(0);
    impostor.gesture = myoteleop::gesture::Gesture::Pinch;
    let e = s
        .commit_trial(sess.id, &impostor, &heatmaps(9, 120))
        .unwrap_err();
    assert!(
        matches!(e, StoreError::TrialExists { session, index: 0 } if session == sess.id),
        "{e}"
    );
    assert_eq!(
        e.to_string(),
        format!("session {} already has trial 0", sess.id)
    );
    assert_eq!(s.trials(sess.id).unwrap(), vec![trial(0)]);
    assert_eq!(s.trial_windows(sess.id, 0).unwrap(), heatmaps(0, 100));

    // a bad heatmap anywhere rejects the whole trial
    let mut bad = heatmaps(1, 5);
    bad[3] = Heatmap(vec![0.0; 128]);
    assert!(matches!(
        s.commit_trial(sess.id, &trial(1), &bad),
        Err(StoreError::Invalid(_))
    ));
    assert_eq!(s.trials(sess.id).unwrap().len(), 1);
    assert!(matches!(
        s.trial_windows(sess.id, 1),
        Err(StoreError::UnknownTrial { .. })
    ));
}

#[test]
fn trials_need_a_session_in_progress() {
    let (_d, _p, s) = temp_store();
    s.create_user(&user("p01")).unwrap();
    let e = s.commit_trial(42, &trial(0), &[]).unwrap_err();
    assert_eq!(e.to_string(), "no session 42 in the database");
    let mut sess = s
        .begin_session(new_session("p01", date(2025, 3, 1)))
        .unwrap();
    sess.status = SessionStatus::Aborted;
    s.update_session(&sess).unwrap();
    let e = s.commit_trial(sess.id, &trial(0), &[]).unwrap_err();
    assert!(e.to_string().contains("is aborted, not in progress"), "{e}");

    let mut moved = sess.clone();
    moved.date = date(2025, 3, 2);
    assert!(matches!(
        s.update_session(&moved),
        Err(StoreError::Invalid(_))
    ));
    moved.id = 77;
    assert!(matches!(
        s.update_session(&moved),
        Err(StoreError::UnknownSession { id: 77 })
    ));
    assert!(matches!(
        s.trials(77),
        Err(StoreError::UnknownSession { id: 77 })
    ));
}

#[test]
fn a_new_database_is_the_current_version_and_a_newer_one_is_refused() {
    let (_d, path, s) = temp_store();
    drop(s);
    assert_eq!(SCHEMA_VERSION, 7);
    {
        let db = raw_sled(&path);
        let meta = db.open_tree("meta").unwrap();
        assert_eq!(
            meta.get("schema_version").unwrap().unwrap().as_ref(),
            7u32.to_be_bytes()
        );
        meta.insert("schema_version", &8u32.to_be_bytes()).unwrap();
        db.flush().unwrap();
    }
    let e = Store::open(&path).unwrap_err();
    assert!(matches!(
        e,
        StoreError::NewerSchema {
            found: 8,
            supported: 7,
            ..
        }
    ));
    let msg = e.to_string();
    assert!(
        msg.contains("database schema v8 is newer than this myoteleop (v7); upgrade myoteleop"),
        "{msg}"
    );
    assert!(msg.contains(&path.display().to_string()), "{msg}");
}

#[test]
fn garbage_values_are_corrupt_errors_not_panics() {
    let (_d, path, s) = temp_store();
    s.create_user(&user("p01")).unwrap();
    let sess = s
        .begin_session(new_session("p01", date(2025, 3, 1)))
        .unwrap();
    s.commit_trial(sess.id, &trial(0), &heatmaps(0, 2)).unwrap();
    drop(s);
    {
        let db = raw_sled(&path);
        db.open_tree("users")
            .unwrap()
            .insert("p01", &[0xff, 0xfe, 0x00][..])
            .unwrap();
        let mut tk = sess.id.to_be_bytes().to_vec();
        tk.extend_from_slice(&0u32.to_be_bytes());
        db.open_tree("trials")
            .unwrap()
            .insert(&tk, &b"junk"[..])
            .unwrap();
        tk.extend_from_slice(&1u32.to_be_bytes());
        db.open_tree("windows")
            .unwrap()
            .insert(&tk, &[1u8; 7][..])
            .unwrap();
        db.open_tree("sessions")
            .unwrap()
            .insert(99u64.to_be_bytes(), &[][..])
            .unwrap();
        db.flush().unwrap();
    }
    let s = Store::open(&path).unwrap();
    let e = s.user("p01").unwrap_err();
    assert!(
        matches!(&e, StoreError::Corrupt { what: "user", key } if key == "users/p01"),
        "{e}"
    );
    assert!(
        e.to_string().contains("corrupt user record at users/p01"),
        "{e}"
    );
    assert!(matches!(s.users(), Err(StoreError::Corrupt { .. })));
    let e = s.trials(sess.id).unwrap_err();
    assert!(
        matches!(&e, StoreError::Corrupt { what: "trial", key } if key.contains("trial 0")),
        "{e}"
    );
    let e = s.trial_windows(sess.id, 0).unwrap_err();
    assert!(
        matches!(&e, StoreError::Corrupt { what: "heatmap", key } if key.contains("window 1")),
        "{e}"
    );
    assert!(matches!(
        s.session(99),
        Err(StoreError::Corrupt {
            what: "session",
            ..
        })
    ));
}

#[cfg(unix)]
#[test]
fn the_database_folder_is_0700_and_its_files_0600() {
    use std::os::unix::fs::PermissionsExt;
    let (_d, path, s) = temp_store();
    s.create_user(&user("p01")).unwrap();
    let sess = s
        .begin_session(new_session("p01", date(2025, 3, 1)))
        .unwrap();
    s.commit_trial(sess.id, &trial(0), &heatmaps(0, 100))
        .unwrap();
    s.flush().unwrap();
    let mode = |p: &std::path::Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode(&path), 0o700);
    assert_eq!(mode(path.parent().unwrap()), 0o700, "created parent");
    let mut files = 0;
    let mut stack = vec![path.clone()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                assert_eq!(mode(&p), 0o700, "{}", p.display());
                stack.push(p);
            } else {
                assert_eq!(mode(&p), 0o600, "{}", p.display());
                files += 1;
            }
        }
    }
    assert!(files >= 2, "sled's db and conf files");
}

#[cfg(unix)]
#[test]
fn a_path_that_is_not_a_database_is_refused_and_left_as_it_was() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let mode = |p: &std::path::Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
    // a folder of the user's own files (a script, say): nothing written, nothing chmodded
    let scripts = dir.path().join("scripts");
    std::fs::create_dir(&scripts).unwrap();
    let script = scripts.join("run.sh");
    std::fs::write(&script, "#!/bin/sh\n").unwrap();
    std::fs::set_permissions(&script, std::fs::Permissions::from_mode(0o755)).unwrap();
    std::fs::set_permissions(&scripts, std::fs::Permissions::from_mode(0o755)).unwrap();
    let e = Store::open(&scripts).unwrap_err();
    assert!(matches!(e, StoreError::NotADatabase { .. }), "{e}");
    assert_eq!(
        e.to_string(),
        format!(
            "{} is a folder of other files, not a myoteleop database; give --db a new or empty \
             folder, or an existing myoteleop database",
            scripts.display()
        )
    );
    assert_eq!((mode(&script), mode(&scripts)), (0o755, 0o755));
    assert_eq!(std::fs::read_dir(&scripts).unwrap().count(), 1);
    // a file
    let e = Store::open(&script).unwrap_err();
    assert!(
        e.to_string()
            .contains("run.sh is a file, not a myoteleop database"),
        "{e}"
    );
    assert_eq!(std::fs::read_to_string(&script).unwrap(), "#!/bin/sh\n");
    // a folder that has a `db` among the user's own files but no sled conf: sled would replace
    // a `db` it cannot read, so it is refused and the files stay as they were
    let mixed = dir.path().join("project");
    std::fs::create_dir(&mixed).unwrap();
    std::fs::write(mixed.join("db"), "my sqlite dump").unwrap();
    std::fs::write(mixed.join("notes.txt"), "keep").unwrap();
    let e = Store::open(&mixed).unwrap_err();
    assert!(
        e.to_string()
            .contains("project is a folder without a sled database's conf file"),
        "{e}"
    );
    assert_eq!(
        std::fs::read_to_string(mixed.join("db")).unwrap(),
        "my sqlite dump"
    );
    assert_eq!(std::fs::read_dir(&mixed).unwrap().count(), 2);
    // an empty folder is a new database; a database keeps a stranger's file as it was
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    drop(Store::open(&empty).unwrap());
    let note = empty.join("README.txt");
    std::fs::write(&note, "notes").unwrap();
    std::fs::set_permissions(&note, std::fs::Permissions::from_mode(0o644)).unwrap();
    drop(Store::open(&empty).unwrap());
    assert_eq!(mode(&note), 0o644);
    assert_eq!(mode(&empty.join("db")), 0o600);
}

#[test]
fn two_handles_in_one_process_share_one_store() {
    let (_d, path, s) = temp_store();
    let clone = s.clone();
    s.create_user(&user("p01")).unwrap();
    assert!(clone.user("p01").unwrap().is_some());
    assert!(matches!(Store::open(&path), Err(StoreError::InUse { .. })));
}

fn user_id() -> impl Strategy<Value = String> {
    // tiny alphabet: ids that are prefixes of one another ("a", "a-", "a-b", "ab") are common
    "[ab_-]{1,3}"
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn prefix_scans_never_leak_across_users_or_days(
        plan in prop::collection::vec((user_id(), 0u32..4), 1..14),
    ) {
        let (_d, _p, s) = temp_store();
        let base = date(2025, 12, 30);
        let mut expected: BTreeMap<String, Vec<(chrono::NaiveDate, u32, u64)>> = BTreeMap::new();
        for (u, day) in &plan {
            if s.user(u).unwrap().is_none() {
                s.create_user(&user(u)).unwrap();
            }
            let d = base + chrono::Days::new(u64::from(*day)); // crosses a year boundary
            let sess = s.begin_session(new_session(u, d)).unwrap();
            let rows = expected.entry(u.clone()).or_default();
            let seq = rows.iter().filter(|r| r.0 == d).count() as u32 + 1;
            prop_assert_eq!(sess.seq_in_day, seq);
            rows.push((d, seq, sess.id));
            s.add_recalibration(&RecalibrationEvent {
                user: u.clone(),
                date: d,
                at_utc: sess.id.to_string(),
                reason: RecalibrationReason::Other,
                note: String::new(),
            }).unwrap();
        }
        for (u, rows) in &mut expected {
            rows.sort();
            let got: Vec<_> = s.sessions(u, None).unwrap().into_iter()
                .map(|x| (x.date, x.seq_in_day, x.id)).collect();
            prop_assert_eq!(&got, &*rows);
            prop_assert!(s.sessions(u, None).unwrap().iter().all(|x| &x.user == u));
            let recal: Vec<String> = s.recalibrations(u, None).unwrap().into_iter()
                .map(|e| { assert_eq!(&e.user, u); e.at_utc }).collect();
            let want: Vec<String> = rows.iter().map(|r| r.2.to_string()).collect();
            prop_assert_eq!(recal, want);
            for day in 0..4u64 {
                let d = base + chrono::Days::new(day);
                let got: Vec<u64> = s.sessions(u, Some(d)).unwrap().into_iter().map(|x| x.id).collect();
                let want: Vec<u64> = rows.iter().filter(|r| r.0 == d).map(|r| r.2).collect();
                prop_assert_eq!(got, want);
                prop_assert_eq!(s.recalibrations(u, Some(d)).unwrap().len(),
                    rows.iter().filter(|r| r.0 == d).count());
            }
        }
    }
}

#[test]
fn donning_checks_are_recorded_per_user_and_day_with_their_override_reason() {
    use myoteleop::protocol::donning::ChecklistItem;
    use myoteleop::signal::quality::ContactVerdict;
    use myoteleop::store::DonningRecord;
    let dir = tempfile::tempdir().unwrap();
    let store = myoteleop::store::Store::open(&dir.path().join("db")).unwrap();
    let t = myoteleop::profile::ProfileTemplate::builtin("demo").unwrap();
    store
        .create_user(
            &myoteleop::store::User::from_template("p1", "P 1", &t, "2026-12-14T00:00:00Z".into())
                .unwrap(),
        )
        .unwrap();
    let date = chrono::NaiveDate::from_ymd_opt(2026, 12, 14).unwrap();
    let mut verdicts = vec![ContactVerdict::Ok; 256];
    verdicts[7] = ContactVerdict::Dead;
    let rec = DonningRecord {
        user: "p1".into(),
        date,
        at_utc: "2026-12-14T09:00:00Z".into(),
        checklist: ChecklistItem::ALL.to_vec(),
        verdicts,
        bad_per_arm: vec![1, 0],
        passed: false,
        override_reason: Some("seam over electrode 7, checked by hand".into()),
    };
    store.add_donning(&rec).unwrap();
    let second = DonningRecord {
        passed: true,
        override_reason: None,
        ..rec.clone()
    };
    store.add_donning(&second).unwrap();
    let got = store.donnings("p1", Some(date)).unwrap();
    assert_eq!(got, vec![rec, second]);
    assert!(
        store
            .donnings("p1", Some(date.succ_opt().unwrap()))
            .unwrap()
            .is_empty()
    );
    assert!(store.donnings("nobody", None).is_err());
}

#[test]
fn a_task_trial_with_impossible_times_is_refused_naming_the_field_and_nothing_is_stored() {
    let (_d, _path, s) = temp_store();
    s.create_user(&user("P01")).unwrap();
    let day = date(2026, 12, 20);
    let good = task_trial(
        "P01",
        day,
        "open-door",
        myoteleop::autonomy::Condition::Teleop,
    );
    let mut cases = Vec::new();
    for held in [f64::NAN, -1.0, good.time_s + 1.0] {
        let mut t = good.clone();
        t.contact_rest_s = Some([0.0, held]);
        cases.push((t, "contact_rest_s"));
    }
    let mut t = good.clone();
    t.time_s = f64::INFINITY;
    cases.push((t, "time_s"));
    for (t, field) in cases {
        let e = s.add_task_trial(&t).unwrap_err();
        assert!(matches!(e, StoreError::Invalid(_)), "{e}");
        let msg = e.to_string();
        assert!(
            msg.contains("task trial open-door") && msg.contains(field),
            "{msg}"
        );
    }
    assert!(s.task_trials("P01", None).unwrap().is_empty());
    // a hold of the whole trial is possible (an arm whose contacts were bad throughout)
    let mut t = good.clone();
    t.contact_rest_s = Some([good.time_s, 0.0]);
    assert_eq!(s.add_task_trial(&t).unwrap(), 1);
    assert_eq!(s.task_trials("P01", None).unwrap(), vec![t]);
}
