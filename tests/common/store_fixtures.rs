//! Shared builders for the `store_*` integration tests (included with `#[path]`; kept in
//! `tests/common/`, so cargo builds no empty test target of it).
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use chrono::NaiveDate;
use myoteleop::gesture::Gesture;
use myoteleop::profile::ProfileTemplate;
use myoteleop::signal::Arm;
use myoteleop::store::{
    CollectionSession, EffortBand, Heatmap, SessionKind, SessionStatus, Store, Trial, User,
};

/// A fresh store in a temporary folder (kept alive by the returned guard).
pub fn temp_store() -> (tempfile::TempDir, PathBuf, Store) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("data").join("myoteleop.db");
    let store = Store::open(&path).unwrap();
    (dir, path, store)
}

pub fn date(y: i32, m: u32, d: u32) -> NaiveDate {
    NaiveDate::from_ymd_opt(y, m, d).unwrap()
}

pub fn user(id: &str) -> User {
    let t = ProfileTemplate::builtin("study-participant").unwrap();
    let mut u = User::from_template(id, "Participant", &t, "2025-03-01T09:00:00Z".into()).unwrap();
    u.mvc_reference_uv
        .entry(Arm::Left)
        .or_default()
        .insert(Gesture::Fist, 123.5);
    u.active_model.insert(Arm::Right, 7);
    u
}

pub fn new_session(user: &str, date: NaiveDate) -> CollectionSession {
    CollectionSession {
        id: 0,
        user: user.into(),
        date,
        seq_in_day: 0,
        kind: SessionKind::Collection,
        protocol: "standard-5x3".into(),
        protocol_toml: "name = \"standard-5x3\"\nsets = 5\n".into(),
        effort_band: Some(EffortBand {
            low_pct: 15.0,
            high_pct: 30.0,
        }),
        gestures: vec![Gesture::Rest, Gesture::WristFlexion, Gesture::Fist],
        planned_trials: 45,
        status: SessionStatus::InProgress,
        started_utc: "2025-03-01T09:10:00Z".into(),
        ended_utc: None,
        recording: Some("recordings/p01-2025-03-01-1.rhd".into()),
        sample_rate_hz: 4000.0,
        notes: "note, with \"quotes\"".into(),
    }
}

/// Trial `index`: cued `Fist` on odd indices (left vocabulary only → right label rest).
pub fn trial(index: u32) -> Trial {
    let gesture = if index % 2 == 1 {
        Gesture::Fist
    } else {
        Gesture::WristFlexion
    };
    let mut labels = BTreeMap::new();
    labels.insert(Arm::Left, gesture);
    labels.insert(
        Arm::Right,
        if gesture == Gesture::Fist {
            Gesture::Rest
        } else {
            gesture
        },
    );
    let mut effort = BTreeMap::new();
    effort.insert(Arm::Left, 20.5 + index as f32);
    effort.insert(Arm::Right, 18.25);
    let cue = u64::from(index) * 8000;
    Trial {
        index,
        set: index / 3,
        rep: index % 3,
        gesture,
        labels,
        cue_start_ms: cue,
        hold_start_ms: cue + 3000,
        hold_end_ms: cue + 8000,
        kept_start_ms: cue + 4000,
        kept_start_sample: (cue + 4000) * 4,
        effort_pct_mvc: effort,
        in_band: index % 4 != 3,
        redo_of: if index == 5 { Some(2) } else { None },
        marked_for_redo: index == 2,
    }
}

/// `n` distinct, reproducible heatmaps for trial `index`.
pub fn heatmaps(index: u32, n: usize) -> Vec<Heatmap> {
    (0..n)
        .map(|w| {
            Heatmap(
                (0..Heatmap::LEN)
                    .map(|c| (index as f32) * 1000.0 + (w as f32) + (c as f32) * 0.001 + 0.1)
                    .collect(),
            )
        })
        .collect()
}

/// A stored-looking task trial of `task` under `autonomy` (no commands: what questionnaires
/// and exports need of a trial is who, when, which task and which condition).
pub fn task_trial(
    user: &str,
    date: NaiveDate,
    task: &str,
    autonomy: myoteleop::autonomy::Condition,
) -> myoteleop::store::TaskTrialRecord {
    myoteleop::store::TaskTrialRecord {
        user: user.into(),
        date,
        at_utc: format!("{date}T10:00:00Z"),
        task: task.into(),
        pilot: myoteleop::store::Pilot::Scripted,
        completed: true,
        time_s: 95.0,
        time_limit_s: 300.0,
        mode_switches: 3,
        switching_time_s: 4.5,
        collisions: 0,
        ended_by: None,
        commands: Vec::new(),
        mode_changes: Vec::new(),
        stops: Vec::new(),
        classifier: BTreeMap::new(),
        stability: Default::default(),
        autonomy,
        assist: Default::default(),
        contact_rest_s: Some([0.0, 0.0]),
    }
}

/// The database opened with sled itself (to read or corrupt it behind the store's back), once
/// the store just dropped has let go of it: sled releases its file lock from a background
/// thread shortly after the last handle drops (sled#1234), so an immediate reopen can find it
/// still held — on a loaded machine for longer than a moment.
pub fn raw_sled(path: &Path) -> sled::Db {
    let started = std::time::Instant::now();
    loop {
        match sled::open(path) {
            Ok(db) => return db,
            Err(e) if started.elapsed() > std::time::Duration::from_secs(10) => {
                panic!("sled::open {}: {e}", path.display())
            }
            Err(_) => std::thread::sleep(std::time::Duration::from_millis(20)),
        }
    }
}
