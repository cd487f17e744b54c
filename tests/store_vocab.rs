//! Vocabulary decisions and screening windows through the store's public API.

#[path = "common/store_fixtures.rs"]
mod fixtures;

use fixtures::*;
use myoteleop::gesture::Gesture;
use myoteleop::signal::Arm;
use myoteleop::store::{SessionKind, Store, StoreError, VocabDecision};

fn decision(user: &str, d: chrono::NaiveDate) -> VocabDecision {
    use Gesture::*;
    VocabDecision {
        user: user.into(),
        date: d,
        arm: Arm::Left,
        candidates: vec![Rest, WristFlexion, Fist],
        similarity: vec![
            vec![1.0, 0.3, 0.2],
            vec![0.3, 1.0, 0.9],
            vec![0.2, 0.9, 1.0],
        ],
        mean_heatmaps_uv: vec![vec![1.5; 128]; 3],
        windows: vec![10, 12, 11],
        size: 2,
        automatic: vec![Rest, Fist],
        chosen: vec![Rest, WristFlexion],
        overridden: true,
        override_reason: Some("fist is tiring for this participant".into()),
        source_sessions: vec![1],
        at_utc: "2025-03-01T10:00:00Z".into(),
    }
}

#[test]
fn decisions_round_trip_by_day_and_survive_reopening() {
    let (_d, path, s) = temp_store();
    s.create_user(&user("p01")).unwrap();
    let a = decision("p01", date(2025, 3, 1));
    let mut b = decision("p01", date(2025, 3, 2));
    b.chosen = b.automatic.clone();
    b.overridden = false;
    b.override_reason = None;
    s.add_vocab_decision(&a).unwrap();
    s.add_vocab_decision(&b).unwrap();
    s.add_vocab_decision(&a).unwrap();
    assert_eq!(
        s.vocab_decisions("p01", None).unwrap(),
        vec![a.clone(), a.clone(), b.clone()]
    );
    drop(s);
    let s = Store::open(&path).unwrap();
    assert_eq!(
        s.vocab_decisions("p01", Some(date(2025, 3, 2))).unwrap(),
        vec![b]
    );
    assert!(matches!(
        s.vocab_decisions("nobody", None),
        Err(StoreError::UnknownUser { .. })
    ));
}

#[test]
fn inconsistent_decisions_are_refused_with_the_reason() {
    let (_d, _p, s) = temp_store();
    s.create_user(&user("p01")).unwrap();
    let d = date(2025, 3, 1);
    type Change = Box<dyn Fn(&mut VocabDecision)>;
    let cases: Vec<(&str, Change)> = vec![
        (
            "not 3 x 3",
            Box::new(|v| v.similarity.pop().map(|_| ()).unwrap()),
        ),
        (
            "128 values",
            Box::new(|v| v.mean_heatmaps_uv[1].pop().map(|_| ()).unwrap()),
        ),
        ("lacks rest", Box::new(|v| v.chosen = vec![Gesture::Fist])),
        (
            "not a candidate",
            Box::new(|v| v.chosen.push(Gesture::Pinch)),
        ),
        (
            "needs a reason",
            Box::new(|v| v.override_reason = Some(" ".into())),
        ),
        ("overridden must be set", Box::new(|v| v.overridden = false)),
    ];
    for (msg, change) in cases {
        let mut v = decision("p01", d);
        change(&mut v);
        let e = s.add_vocab_decision(&v).unwrap_err();
        assert!(e.to_string().contains(msg), "{msg}: {e}");
    }
    assert!(s.vocab_decisions("p01", None).unwrap().is_empty());
}

#[test]
fn applying_a_decision_sets_the_arm_vocabulary_only() {
    let (_d, _p, s) = temp_store();
    let u = user("p01");
    s.create_user(&u).unwrap();
    let d = decision("p01", date(2025, 3, 1));
    // the user's mapping binds left gestures the new vocabulary drops: refused, nothing written
    let e = s.apply_vocab_decision(&d, None).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.starts_with(
            "the left arm's vocabulary rest, wrist-flexion does not fit the mode mapping ("
        ) && msg.contains(
            "binds wrist-extension on the left arm, which is not in that arm's vocabulary"
        ) && msg.ends_with("apply it with a mapping made for it"),
        "{msg}"
    );
    assert_eq!(s.user("p01").unwrap().unwrap(), u);
    // with a mapping made for it (the left arm keeps only its wrist-flexion bindings)
    let mut fitting = u.mapping.clone();
    fitting
        .bindings
        .retain(|b| b.arm != Arm::Left || d.chosen.contains(&b.gesture));
    let stored = s.apply_vocab_decision(&d, Some(&fitting)).unwrap();
    assert_eq!(stored.vocabulary[&Arm::Left], d.chosen);
    assert_eq!(stored.vocabulary[&Arm::Right], u.vocabulary[&Arm::Right]);
    assert_eq!(stored.mapping, fitting);
    assert_eq!(s.user("p01").unwrap().unwrap(), stored);
}

#[test]
fn screening_windows_are_the_days_screening_trials_without_replaced_ones() {
    let (_d, _p, s) = temp_store();
    s.create_user(&user("p01")).unwrap();
    let day = date(2025, 3, 1);
    // a collection session that day is not screening data
    let coll = s.begin_session(new_session("p01", day)).unwrap();
    s.commit_trial(coll.id, &trial(0), &heatmaps(0, 2)).unwrap();
    let mut scr = new_session("p01", day);
    scr.kind = SessionKind::Screening;
    let scr = s.begin_session(scr).unwrap();
    for i in 0..6 {
        // trial 5 redoes trial 2 (fixtures), so trial 2 is left out
        s.commit_trial(scr.id, &trial(i), &heatmaps(i, 3)).unwrap();
    }
    assert!(s.screening_days("p01").unwrap() == vec![day]);
    let w = s.screening_windows("p01", day).unwrap();
    assert_eq!(w.sessions, vec![scr.id]);
    assert_eq!(
        w.trials.iter().map(|(t, _)| t.index).collect::<Vec<_>>(),
        vec![0, 1, 3, 4, 5]
    );
    let left: Vec<(Gesture, &[f32])> = w.pairs(Arm::Left).collect();
    assert_eq!(left.len(), 5 * 3);
    assert_eq!(left[0].0, Gesture::WristFlexion);
    assert_eq!(left[0].1, &heatmaps(0, 3)[0].0[..128]);
    let right: Vec<Gesture> = w.pairs(Arm::Right).map(|(g, _)| g).collect();
    assert_eq!(
        right[3],
        Gesture::Rest,
        "trial 1 cued fist, the right arm rested"
    );
    assert!(
        s.screening_windows("p01", date(2025, 3, 2))
            .unwrap()
            .trials
            .is_empty()
    );
}
