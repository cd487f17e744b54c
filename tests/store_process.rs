//! The store against real second processes: the test binary re-runs itself with
//! `STORE_CHILD_ROLE` set, and `child_role` below then plays the other process.

#[path = "common/store_fixtures.rs"]
mod fixtures;

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Command, Stdio};
use std::time::{Duration, Instant};

use fixtures::*;
use myoteleop::store::{Store, StoreError};

const ROLE: &str = "STORE_CHILD_ROLE";
const DB: &str = "STORE_CHILD_DB";
const WINDOWS: usize = 100;

/// Not a test on its own: does nothing unless run as a child by the tests below.
#[test]
fn child_role() {
    let Ok(role) = std::env::var(ROLE) else {
        return;
    };
    let db = PathBuf::from(std::env::var(DB).unwrap());
    let deadline = Instant::now() + Duration::from_secs(60); // never outlive a dead parent long
    let store = Store::open(&db).unwrap();
    // libtest has written "test child_role ... " without a newline: start a fresh line
    println!();
    match role.as_str() {
        "hold" => {
            println!("OPENED");
            while Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(50));
            }
        }
        "commit" => {
            if store.user("p01").unwrap().is_none() {
                store.create_user(&user("p01")).unwrap();
            }
            let sess = store
                .begin_session(new_session("p01", date(2025, 3, 1)))
                .unwrap();
            println!("SESSION {}", sess.id);
            let mut i = 0;
            while Instant::now() < deadline {
                store
                    .commit_trial(sess.id, &trial(i), &heatmaps(i, WINDOWS))
                    .unwrap();
                println!("COMMITTED {i}");
                i += 1;
            }
        }
        other => panic!("unknown role {other}"),
    }
}

fn spawn(role: &str, db: &Path) -> (Child, std::io::Lines<BufReader<ChildStdout>>) {
    let mut child = Command::new(std::env::current_exe().unwrap())
        .args(["child_role", "--exact", "--nocapture", "--test-threads=1"])
        .env(ROLE, role)
        .env(DB, db)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let lines = BufReader::new(child.stdout.take().unwrap()).lines();
    (child, lines)
}

#[test]
fn a_second_process_gets_in_use_at_once() {
    let (_d, path, s) = temp_store();
    drop(s);
    let (mut child, mut lines) = spawn("hold", &path);
    assert!(
        lines
            .by_ref()
            .map_while(Result::ok)
            .any(|l| l.trim() == "OPENED"),
        "child did not open the store"
    );
    let t = Instant::now();
    let e = Store::open(&path).unwrap_err();
    let took = t.elapsed();
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(matches!(e, StoreError::InUse { .. }), "{e}");
    assert_eq!(
        e.to_string(),
        format!(
            "database {} is in use by another myoteleop process",
            path.display()
        )
    );
    assert!(took < Duration::from_secs(2), "took {took:?}");
    // the lock dies with its process
    Store::open(&path).unwrap();
}

#[test]
fn trials_reported_committed_survive_kill_9_whole() {
    let (_d, path, s) = temp_store();
    drop(s);
    let mut sessions = Vec::new();
    // (commits to see, then extra time so the kill lands at varied points of later commits)
    for (kill_after, extra_ms) in [(5u32, 0u64), (9, 3), (2, 11), (4, 26)] {
        let (mut child, mut lines) = spawn("commit", &path);
        let mut session = None;
        let mut reported: Vec<u32> = Vec::new();
        for line in lines.by_ref() {
            let line = line.unwrap();
            if let Some(id) = line.trim().strip_prefix("SESSION ") {
                session = Some(id.parse::<u64>().unwrap());
            } else if let Some(i) = line.trim().strip_prefix("COMMITTED ") {
                reported.push(i.parse().unwrap());
                if reported.len() as u32 == kill_after {
                    break;
                }
            }
        }
        std::thread::sleep(Duration::from_millis(extra_ms));
        child.kill().unwrap(); // SIGKILL on unix: no destructors, no flush
        child.wait().unwrap();
        // lines the child wrote before dying are commits too
        for line in lines.map_while(Result::ok) {
            if let Some(i) = line.trim().strip_prefix("COMMITTED ") {
                reported.push(i.parse().unwrap());
            }
        }
        let session = session.expect("child reported its session");
        sessions.push(session);

        let s = Store::open(&path).unwrap();
        let trials = s.trials(session).unwrap();
        eprintln!(
            "session {session}: {} reported, {} stored",
            reported.len(),
            trials.len()
        );
        assert!(
            trials.len() >= reported.len(),
            "{} stored < {} reported",
            trials.len(),
            reported.len()
        );
        assert!(
            trials.len() <= reported.len() + 1,
            "at most the trial in flight is extra"
        );
        for (i, t) in trials.iter().enumerate() {
            assert_eq!(t, &trial(i as u32), "trial {i} of session {session}");
            assert_eq!(
                s.trial_windows(session, t.index).unwrap(),
                heatmaps(t.index, WINDOWS)
            );
        }
        for r in &reported {
            assert!(
                trials.iter().any(|t| t.index == *r),
                "reported trial {r} lost"
            );
        }
        drop(s);
        // no partial trial: every window in the database belongs to a stored trial
        let db = raw_sled(&path);
        let n_trials = db.open_tree("trials").unwrap().len();
        assert_eq!(db.open_tree("windows").unwrap().len(), n_trials * WINDOWS);
    }
    let s = Store::open(&path).unwrap();
    let ids: Vec<u64> = s
        .sessions("p01", None)
        .unwrap()
        .iter()
        .map(|x| x.id)
        .collect();
    assert_eq!(ids, sessions);
}
