//! Models in the store: ids, listing without weights, weights back byte for byte, activation
//! and rollback with their log, and clear errors for what does not exist.

#[path = "common/store_fixtures.rs"]
mod fixtures;

use fixtures::*;
use myoteleop::gesture::Gesture;
use myoteleop::signal::Arm;
use myoteleop::store::{
    ModelActivation, ModelMetrics, ModelRecord, Normalisation, NormalisationSource, Store,
    StoreError, TrainingScope,
};

fn record(user: &str, arm: Arm, day: u32, acc: f32) -> ModelRecord {
    ModelRecord {
        id: 0,
        user: user.into(),
        arm,
        date: date(2025, 3, day),
        created_utc: "2025-03-01T10:00:00Z".into(),
        classes: vec![
            Gesture::Rest,
            Gesture::WristFlexion,
            Gesture::WristExtension,
        ],
        normalisation: Normalisation {
            scale_uv: 42.0,
            source: NormalisationSource::MvcReference,
        },
        scope: TrainingScope::Today,
        sessions: vec![1, 2],
        seed: 1,
        architecture: "test".into(),
        metrics: ModelMetrics {
            test_accuracy: acc,
            confusion: vec![vec![3, 0, 0], vec![0, 2, 1], vec![0, 0, 3]],
            train_loss: vec![0.9, 0.5, 0.4],
            val_loss: vec![0.8, 0.45, 0.47],
            best_epoch: 1,
            train_windows: 100,
            val_windows: 33,
            test_windows: 9,
            train_seconds: 1.5,
        },
    }
}

#[test]
fn models_round_trip_and_an_earlier_one_can_be_reactivated() {
    let (_d, path, s) = temp_store();
    s.create_user(&user("p01")).unwrap();
    let w1: Vec<u8> = (0..50_000u32).map(|i| (i % 251) as u8).collect();
    let w2 = vec![7u8; 1000];
    let a = s.add_model(record("p01", Arm::Left, 1, 0.8), &w1).unwrap();
    let b = s.add_model(record("p01", Arm::Left, 2, 0.9), &w2).unwrap();
    let c = s
        .add_model(record("p01", Arm::Right, 2, 0.95), &w2)
        .unwrap();
    assert!(a < b && b < c, "ids are allocated in order: {a} {b} {c}");

    let left = s.models("p01", Some(Arm::Left)).unwrap();
    assert_eq!(left.iter().map(|m| m.id).collect::<Vec<_>>(), vec![a, b]);
    assert_eq!(left[0].metrics.test_accuracy, 0.8);
    assert_eq!(s.models("p01", None).unwrap().len(), 3);
    let (meta, weights) = s.model("p01", Arm::Left, a).unwrap().unwrap();
    assert_eq!(meta.id, a);
    assert_eq!(weights, w1);
    assert!(s.model("p01", Arm::Right, a).unwrap().is_none());

    let day2 = date(2025, 3, 2);
    assert_eq!(
        s.set_active_model("p01", Arm::Left, b, day2, None).unwrap(),
        None
    );
    assert_eq!(
        s.set_active_model("p01", Arm::Left, a, day2, Some(" b misfired "))
            .unwrap(),
        Some(b)
    );
    s.set_active_model("p01", Arm::Right, c, date(2025, 3, 3), None)
        .unwrap();
    let active = s.active_models("p01").unwrap();
    assert_eq!(active[&Arm::Left].0.id, a);
    assert_eq!(active[&Arm::Left].1, w1);
    assert_eq!(active[&Arm::Right].0.id, c);

    // Durable across a reopen, with the log of which model decoded on which day.
    drop(s);
    let s = Store::open(&path).unwrap();
    assert_eq!(s.user("p01").unwrap().unwrap().active_model[&Arm::Left], a);
    assert_eq!(s.models("p01", None).unwrap().len(), 3);
    let log = s.model_activations("p01", None).unwrap();
    let brief = |l: &[ModelActivation]| -> Vec<_> {
        l.iter()
            .map(|e| (e.date.to_string(), e.arm, e.model_id, e.previous))
            .collect()
    };
    assert_eq!(
        brief(&log),
        vec![
            ("2025-03-02".to_string(), Arm::Left, b, None),
            ("2025-03-02".to_string(), Arm::Left, a, Some(b)),
            // the fixture user's record names right model 7 (no such model is stored)
            ("2025-03-03".to_string(), Arm::Right, c, Some(7)),
        ]
    );
    assert!(
        log.iter()
            .all(|e| e.user == "p01" && e.at_utc.ends_with('Z'))
    );
    // the reason, trimmed, with its activation only
    let reasons: Vec<_> = log.iter().map(|e| e.reason.as_deref()).collect();
    assert_eq!(reasons, vec![None, Some("b misfired"), None]);
    assert_eq!(s.model_activations("p01", Some(day2)).unwrap().len(), 2);
    assert!(
        s.model_activations("p01", Some(date(2025, 3, 1)))
            .unwrap()
            .is_empty()
    );
}

#[test]
fn bad_model_requests_are_clear_errors() {
    let (_d, _p, s) = temp_store();
    s.create_user(&user("p01")).unwrap();
    let e = s
        .add_model(record("nobody", Arm::Left, 1, 0.5), b"w")
        .unwrap_err();
    assert!(matches!(e, StoreError::UnknownUser { .. }), "{e}");
    let e = s
        .add_model(record("p01", Arm::Left, 1, 0.5), b"")
        .unwrap_err();
    assert!(e.to_string().contains("weights"), "{e}");
    let mut one_class = record("p01", Arm::Left, 1, 0.5);
    one_class.classes.truncate(1);
    assert!(s.add_model(one_class, b"w").is_err());
    let e = s
        .set_active_model("p01", Arm::Right, 42, date(2025, 3, 1), None)
        .unwrap_err();
    assert!(e.to_string().contains("no right arm model 42"), "{e}");
    assert!(s.models("p01", None).unwrap().is_empty());

    // a model cannot decode on a day before the one it was trained for; nothing is written
    let m = s.add_model(record("p01", Arm::Left, 5, 0.5), b"w").unwrap();
    let e = s
        .set_active_model("p01", Arm::Left, m, date(2025, 3, 4), None)
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        format!(
            "left arm model {m} was trained for 2025-03-05, after 2025-03-04, \
             the day it would decode for"
        )
    );
    let nothing_written = || {
        assert!(
            !s.user("p01")
                .unwrap()
                .unwrap()
                .active_model
                .contains_key(&Arm::Left)
        );
        assert!(s.model_activations("p01", None).unwrap().is_empty());
    };
    nothing_written();
    // a blank, overlong or multi-line reason is refused, and nothing is written
    let day = date(2025, 3, 5);
    for (reason, says) in [
        ("  ", "reason is empty"),
        (&"x".repeat(501)[..], "501 characters long; at most 500"),
        ("first line\nsecond", "control character"),
    ] {
        let e = s
            .set_active_model("p01", Arm::Left, m, day, Some(reason))
            .unwrap_err();
        assert!(e.to_string().contains(says), "{e}");
    }
    nothing_written();
    let e = s
        .set_active_model("nobody", Arm::Left, m, date(2025, 3, 5), None)
        .unwrap_err();
    assert!(matches!(e, StoreError::UnknownUser { .. }), "{e}");
}

#[test]
fn a_model_for_other_gestures_than_the_vocabulary_does_not_decode() {
    use myoteleop::learn::{ClassifierChoice, build_classifiers};
    let (_d, _p, s) = temp_store();
    let mut u = user("p01");
    u.active_model.clear();
    s.create_user(&u).unwrap();
    // trained for rest, wrist flexion and extension; the left vocabulary has five gestures
    let m = s.add_model(record("p01", Arm::Left, 1, 0.9), b"w").unwrap();
    s.set_active_model("p01", Arm::Left, m, date(2025, 3, 1), None)
        .unwrap();
    let e = build_classifiers(ClassifierChoice::Cnn, &s, "p01", date(2025, 3, 1)).unwrap_err();
    let msg = e.to_string();
    let vocabulary: Vec<&str> = u.vocabulary[&Arm::Left].iter().map(|g| g.name()).collect();
    assert!(
        msg.starts_with(&format!(
            "the left arm's active model {m} decodes rest, wrist-flexion, wrist-extension, but \
             p01's left arm vocabulary is {}:",
            vocabulary.join(", ")
        )),
        "{msg}"
    );
}
