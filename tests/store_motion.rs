//! Motion Test records in the store: round trip, per-day order, the latest test, validation,
//! and the online accuracy that targeted re-collection plans from.

#[path = "common/store_fixtures.rs"]
mod fixtures;

use std::collections::BTreeMap;

use fixtures::*;
use myoteleop::control::StabilityParams;
use myoteleop::gesture::Gesture;
use myoteleop::signal::Arm;
use myoteleop::store::{
    ContactRest, GestureMotionResult, MotionTestRecord, MotionTestTotals, Store, StoreError,
};

fn result(arm: Arm, gesture: Gesture, accuracy: f64, completed: bool) -> GestureMotionResult {
    GestureMotionResult {
        arm,
        gesture,
        selection_time_ms: Some(200.0),
        completion_time_ms: completed.then_some(1200.0),
        completed,
        realtime_accuracy: accuracy,
        decisions: 24,
        correct_decisions: 20,
        other_arm_active: 0,
        resting_arm_decisions: 0,
    }
}

fn record(user: &str, day: u32, at: &str, results: Vec<GestureMotionResult>) -> MotionTestRecord {
    MotionTestRecord {
        user: user.into(),
        date: date(2026, 12, day),
        at_utc: at.into(),
        classifier: BTreeMap::from([(Arm::Left, "centroid".to_string())]),
        totals: MotionTestTotals::of(&results),
        results,
        stability: StabilityParams::default(),
        prepare_ms: 3000.0,
        timeout_ms: 10_000.0,
        correct_to_complete: 20,
        contact_rest: Some(ContactRest {
            held_s: [0.0, 4.5],
            test_s: 60.0,
        }),
    }
}

#[test]
fn tests_round_trip_by_day_and_the_latest_is_the_last_of_the_latest_day() {
    let (_d, path, s) = temp_store();
    s.create_user(&user("p01")).unwrap();
    s.create_user(&user("p01b")).unwrap();
    assert_eq!(s.latest_motion_test("p01").unwrap(), None);
    let a = record(
        "p01",
        14,
        "2026-12-14T09:00:00Z",
        vec![result(Arm::Left, Gesture::WristFlexion, 0.9, true)],
    );
    let b = record(
        "p01",
        14,
        "2026-12-14T15:00:00Z",
        vec![
            result(Arm::Left, Gesture::WristFlexion, 0.8, true),
            result(Arm::Right, Gesture::WristFlexion, 0.3, false),
        ],
    );
    let c = record("p01", 13, "2026-12-13T09:00:00Z", vec![]);
    for r in [&a, &b, &c] {
        s.add_motion_test(r).unwrap();
    }
    s.add_motion_test(&record("p01b", 20, "x", vec![])).unwrap();
    assert_eq!(
        s.motion_tests("p01", Some(date(2026, 12, 14))).unwrap(),
        vec![a.clone(), b.clone()]
    );
    assert_eq!(s.motion_tests("p01", None).unwrap(), vec![c, a, b.clone()]);
    assert_eq!(s.latest_motion_test("p01").unwrap(), Some(b.clone()));
    // the lowest accuracy over the arms that perform a gesture
    assert_eq!(
        b.online_accuracy(),
        BTreeMap::from([(Gesture::WristFlexion, 0.3)])
    );
    assert_eq!(b.totals.completed, 1);
    assert_eq!(b.totals.completion_rate, 0.5);
    assert_eq!(b.totals.mean_completion_time_ms, Some(1200.0));
    drop(s);
    let s = Store::open(&path).unwrap();
    assert_eq!(s.latest_motion_test("p01").unwrap(), Some(b));
}

#[test]
fn inconsistent_results_and_unknown_users_are_refused() {
    let (_d, _p, s) = temp_store();
    s.create_user(&user("p01")).unwrap();
    let mut bad = result(Arm::Left, Gesture::Pronation, 1.5, true);
    let e = s
        .add_motion_test(&record("p01", 14, "t", vec![bad.clone()]))
        .unwrap_err();
    assert!(e.to_string().contains("realtime_accuracy 1.5"), "{e}");
    bad.realtime_accuracy = 0.5;
    bad.completion_time_ms = None;
    let e = s
        .add_motion_test(&record("p01", 14, "t", vec![bad]))
        .unwrap_err();
    assert!(e.to_string().contains("completed = true"), "{e}");
    // a contact hold that is not a time, or longer than the test, names the field
    for (held, test, want) in [
        (f64::NAN, 60.0, "contact_rest.held_s = NaN"),
        (-1.0, 60.0, "contact_rest.held_s = -1"),
        (61.0, 60.0, "contact_rest.held_s = 61"),
        (0.0, f64::INFINITY, "contact_rest.test_s = inf"),
    ] {
        let mut r = record("p01", 14, "t", vec![]);
        r.contact_rest = Some(ContactRest {
            held_s: [0.0, held],
            test_s: test,
        });
        let e = s.add_motion_test(&r).unwrap_err().to_string();
        assert!(e.contains(want), "{want}: {e}");
    }
    assert!(matches!(
        s.add_motion_test(&record("nobody", 14, "t", vec![])),
        Err(StoreError::UnknownUser { .. })
    ));
    assert!(s.motion_tests("p01", None).unwrap().is_empty());
    assert!(matches!(
        s.latest_motion_test("nobody"),
        Err(StoreError::UnknownUser { .. })
    ));
}

#[test]
fn the_resting_arm_is_scored_from_the_other_arms_motions() {
    // the right arm rests through the left's two motions (60 decisions, 15 not rest) and the
    // left through the right's one (30, none); a test without counts gives no score
    let mut l1 = result(Arm::Left, Gesture::WristFlexion, 0.9, true);
    (l1.resting_arm_decisions, l1.other_arm_active) = (20, 5);
    let mut l2 = result(Arm::Left, Gesture::WristExtension, 0.9, true);
    (l2.resting_arm_decisions, l2.other_arm_active) = (40, 10);
    let mut r1 = result(Arm::Right, Gesture::WristFlexion, 0.9, true);
    (r1.resting_arm_decisions, r1.other_arm_active) = (30, 0);
    let t = record("p01", 14, "2026-12-14T09:00:00Z", vec![l1, l2, r1]);
    let rest = t.resting_accuracy();
    assert_eq!(rest.len(), 2);
    assert!((rest[&Arm::Right] - 0.75).abs() < 1e-12);
    assert_eq!(rest[&Arm::Left], 1.0);
    let old = record(
        "p01",
        14,
        "2026-12-14T09:00:00Z",
        vec![result(Arm::Left, Gesture::WristFlexion, 0.9, true)],
    );
    assert!(old.resting_accuracy().is_empty());
}
