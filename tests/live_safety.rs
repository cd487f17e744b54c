//! Safety of a live session, through the public API: when the stream stalls (a lost device, a
//! hung driver), no decision arrives and the watchdog stops the robot; the clinician's stop halts
//! it at once; whatever ends the trial, it is stored with its stops. Electrodes that went bad
//! hold their arm at Rest, in live control and in the Motion Test that checks it. The runner
//! hands the clinician's stop and the contact gate to the shared autonomy: a stop drops an
//! alignment in progress, and an alignment waits while the gate holds an arm.

use std::collections::BTreeMap;
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use myoteleop::clock::SystemClock;
use myoteleop::control::{ControlOutput, MotionSpeeds, Operator, StopReason};
use myoteleop::gesture::Gesture;
use myoteleop::learn::GestureClassifier;
use myoteleop::learn::MotionTestConfig;
use myoteleop::learn::classifier_choice::BuiltClassifiers;
use myoteleop::live::{LiveCommand, LiveRunner, LiveSetup, LiveUpdate, TimeBase};
use myoteleop::profile::template::ProfileTemplate;
use myoteleop::protocol::motion_runner::{MotionRunner, MotionSetup, MotionUpdate};
use myoteleop::robot::tasks::{Task, TaskId};
use myoteleop::signal::acquisition::AcquisitionConfig;
use myoteleop::signal::{SignalError, SignalSource, StreamInfo};
use myoteleop::store::{MotionTestRecord, Store, TaskTrialRecord, User};

#[path = "common/cup_fixtures.rs"]
mod cup_fixtures;
use cup_fixtures::beside_the_cup;

/// Quiet two-sleeve frames for `ok_frames`, then a read that hangs (until released).
struct StallingSource {
    info: StreamInfo,
    left: usize,
    release: Arc<Mutex<bool>>,
}

impl SignalSource for StallingSource {
    fn info(&self) -> &StreamInfo {
        &self.info
    }
    fn read_frames(&mut self, out: &mut Vec<f32>, max_frames: usize) -> Result<usize, SignalError> {
        if self.left == 0 {
            // the device stopped answering
            while !*self.release.lock().unwrap() {
                std::thread::sleep(Duration::from_millis(5));
            }
            return Ok(0);
        }
        let n = max_frames.min(self.left);
        self.left -= n;
        out.extend(std::iter::repeat_n(2.0f32, n * 256));
        Ok(n)
    }
}

/// Rest, always and confidently.
struct AlwaysRest(Vec<Gesture>);
impl GestureClassifier for AlwaysRest {
    fn classes(&self) -> &[Gesture] {
        &self.0
    }
    fn probabilities(&self, _: &[f32], out: &mut [f32]) {
        for (o, g) in out.iter_mut().zip(&self.0) {
            *o = if *g == Gesture::Rest { 1.0 } else { 0.0 };
        }
    }
}

/// A database with user P01 from the demo template.
fn demo_user(dir: &std::path::Path) -> (Store, ProfileTemplate) {
    let store = Store::open(&dir.join("db")).unwrap();
    let template = ProfileTemplate::builtin("demo").unwrap();
    let user = User::from_template("P01", "P01", &template, "2026-12-16T00:00:00Z".into()).unwrap();
    store.create_user(&user).unwrap();
    (store, template)
}

#[test]
fn a_stalled_stream_trips_the_watchdog_and_the_trial_is_stored_with_its_stops() {
    let dir = tempfile::tempdir().unwrap();
    let (store, template) = demo_user(dir.path());
    let mut per_arm: BTreeMap<_, Box<dyn GestureClassifier>> = BTreeMap::new();
    for (arm, classes) in &template.vocabulary {
        per_arm.insert(*arm, Box::new(AlwaysRest(classes.clone())));
    }
    let release = Arc::new(Mutex::new(false));
    let source = StallingSource {
        info: StreamInfo {
            sample_rate_hz: 4000.0,
            n_channels: 256,
            label: "stalls after 1 s".into(),
        },
        left: 4000,
        release: release.clone(),
    };
    let (tx, rx) = mpsc::channel();
    let runner = LiveRunner::start(
        LiveSetup {
            store,
            user: "P01".into(),
            date: "2026-12-16".parse().unwrap(),
            source: Box::new(source),
            pilot: None,
            clock: Arc::new(SystemClock::new()),
            time: TimeBase::Paced,
            acquisition: AcquisitionConfig::default(),
            classifiers: BuiltClassifiers {
                per_arm,
                description: BTreeMap::new(),
            },
            task: Task::new(TaskId::OpenDoor, 1),
            time_limit_s: 60.0,
            speeds: MotionSpeeds::default(),
            autonomy: myoteleop::autonomy::Condition::Teleop,
            maps_dir: None,
            snapshot_hz: 10.0,
            cameras: None,
        },
        move |u| tx.send(u).is_ok(),
    )
    .expect("live session starts");
    let start = Instant::now();
    let mut watchdog = false;
    let mut clinician = false;
    let mut trial = None;
    while start.elapsed() < Duration::from_secs(30) {
        let Ok(u) = rx.recv_timeout(Duration::from_millis(100)) else {
            continue;
        };
        match u {
            LiveUpdate::Control(ControlOutput::Stop { reason, .. }) => match reason {
                StopReason::Watchdog if !watchdog => {
                    watchdog = true;
                    runner.send(LiveCommand::Operator(Operator::Stop));
                }
                StopReason::Clinician => {
                    clinician = true;
                    // the device still hangs: ending the trial must store it all the same
                    runner.send(LiveCommand::EndTrial);
                }
                _ => {}
            },
            LiveUpdate::Snapshot(s) if watchdog => {
                assert!(s.decision_age_ms > s.decision_timeout_ms, "stalled: {s:?}");
                assert!(!s.safety.name().is_empty());
            }
            LiveUpdate::Ended(r, _) => {
                trial = Some(r);
                break;
            }
            LiveUpdate::Failed(e) => panic!("{e}"),
            _ => {}
        }
    }
    // now the device answers again, so its thread can be joined
    *release.lock().unwrap() = true;
    runner.join();
    assert!(
        watchdog,
        "the watchdog stopped the robot when decisions stopped"
    );
    assert!(clinician, "the clinician's stop was applied");
    let r = trial.expect("the trial was stored");
    assert!(!r.completed);
    assert!(
        r.ended_by.as_deref().unwrap_or("").contains("clinician"),
        "{r:?}"
    );
    assert!(r.stops.iter().any(|s| s.reason == StopReason::Watchdog));
    assert!(r.commands.is_empty(), "rest moves nothing");
}

/// Wrist flexion, always and confidently: in Arm+Drive the left arm drives forward.
struct AlwaysFlexion(Vec<Gesture>);
impl GestureClassifier for AlwaysFlexion {
    fn classes(&self) -> &[Gesture] {
        &self.0
    }
    fn probabilities(&self, _: &[f32], out: &mut [f32]) {
        for (o, g) in out.iter_mut().zip(&self.0) {
            *o = if *g == Gesture::WristFlexion {
                1.0
            } else {
                0.0
            };
        }
    }
}

/// User P01 on 2026-12-16 with [`AlwaysFlexion`] for each arm, and the day's simulated sleeves
/// with or without the demo's faulty contacts (four on each arm); no donning check that day.
struct Flexion {
    store: Store,
    date: chrono::NaiveDate,
    sleeves: myoteleop::signal::sim::SimulatedSleeves,
    per_arm: BTreeMap<myoteleop::signal::Arm, Box<dyn GestureClassifier>>,
}

fn always_flexion(dir: &std::path::Path, faults: bool) -> Flexion {
    let (store, template) = demo_user(dir);
    let mut per_arm: BTreeMap<_, Box<dyn GestureClassifier>> = BTreeMap::new();
    for (arm, classes) in &template.vocabulary {
        per_arm.insert(*arm, Box::new(AlwaysFlexion(classes.clone())));
    }
    let date: chrono::NaiveDate = "2026-12-16".parse().unwrap();
    let mut cfg = myoteleop::signal::sim::day_config(7, date, 60.0);
    if faults {
        cfg.donning = cfg.donning.clone().with_demo_faults(7);
    }
    let sleeves = myoteleop::signal::sim::SimulatedSleeves::new(cfg).unwrap();
    Flexion {
        store,
        date,
        sleeves,
        per_arm,
    }
}

/// A 3 s lockstep trial with a decoder that always says wrist flexion, on the simulated
/// sleeves with or without faulty contacts (four on each arm; no donning check that day).
fn trial_with_contacts(faults: bool) -> TaskTrialRecord {
    let dir = tempfile::tempdir().unwrap();
    let trial = three_second_trial(
        always_flexion(dir.path(), faults),
        Arc::new(myoteleop::clock::ManualClock::new()),
        TimeBase::Lockstep,
        AcquisitionConfig {
            drop_backlog: false,
            ..AcquisitionConfig::default()
        },
    );
    // nothing moves before the contacts have been judged once (the first half second)
    assert!(
        trial.commands.iter().all(|c| c.at_ms >= 500.0),
        "a command before the first contact verdict: {:?}",
        trial.commands.first()
    );
    trial
}

/// A 3 s turn-off-light trial of `f` with `time` on `clock`, to its stored record.
fn three_second_trial(
    f: Flexion,
    clock: Arc<dyn myoteleop::clock::Clock>,
    time: TimeBase,
    acquisition: AcquisitionConfig,
) -> TaskTrialRecord {
    let Flexion {
        store,
        date,
        sleeves,
        per_arm,
    } = f;
    let (tx, rx) = mpsc::channel();
    let runner = LiveRunner::start(
        LiveSetup {
            store,
            user: "P01".into(),
            date,
            source: Box::new(sleeves),
            pilot: None,
            clock,
            time,
            acquisition,
            classifiers: BuiltClassifiers {
                per_arm,
                description: BTreeMap::new(),
            },
            task: Task::new(TaskId::TurnOffLight, 1),
            time_limit_s: 3.0,
            speeds: MotionSpeeds::default(),
            autonomy: myoteleop::autonomy::Condition::Teleop,
            maps_dir: None,
            snapshot_hz: 0.0,
            cameras: None,
        },
        move |u| match u {
            LiveUpdate::Ended(..) | LiveUpdate::Failed(_) => tx.send(u).is_ok(),
            _ => true,
        },
    )
    .expect("live session starts");
    let trial = match rx
        .recv_timeout(Duration::from_secs(60))
        .expect("the trial ends")
    {
        LiveUpdate::Ended(r, _) => r,
        other => panic!("{other:?}"),
    };
    runner.join();
    *trial
}

#[test]
fn faulty_contacts_force_rest_whatever_the_decoder_says_and_the_trial_keeps_for_how_long() {
    let good = trial_with_contacts(false);
    assert!(
        !good.commands.is_empty(),
        "good contacts: the gesture drives"
    );
    assert_eq!(good.contact_rest_s, Some([0.0, 0.0]), "nothing held");
    let bad = trial_with_contacts(true);
    assert_eq!(
        bad.commands.len(),
        0,
        "electrodes bad (no donning check): the arm rests"
    );
    // Held from the first contact verdict (half a second of stream) to the end of the 3 s
    // trial: 2.5 s, give or take the stride (40 ms) either side. The first half second is not
    // counted: the contacts were not yet judged, not judged bad.
    assert!((bad.time_s - 3.0).abs() < 0.05, "{}", bad.time_s);
    let held = bad.contact_rest_s.expect("counted");
    for (arm, s) in ["left", "right"].iter().zip(held) {
        assert!((s - 2.5).abs() <= 0.081, "{arm} arm held {s} s");
    }
}

/// A short Motion Test with the decoder that always says wrist flexion, on the simulated
/// sleeves with or without faulty contacts (four on each arm; no donning check that day).
fn motion_test_with_contacts(faults: bool) -> MotionTestRecord {
    let dir = tempfile::tempdir().unwrap();
    let Flexion {
        store,
        date,
        sleeves,
        per_arm,
    } = always_flexion(dir.path(), faults);
    let (tx, rx) = mpsc::channel();
    let runner = MotionRunner::start(
        MotionSetup {
            store: store.clone(),
            user: "P01".into(),
            date,
            source: Box::new(sleeves),
            sim: None,
            clock: Arc::new(myoteleop::clock::ManualClock::new()),
            acquisition: AcquisitionConfig {
                drop_backlog: false,
                ..AcquisitionConfig::default()
            },
            classifiers: BuiltClassifiers {
                per_arm,
                description: BTreeMap::new(),
            },
            config: MotionTestConfig {
                prepare_ms: 1000.0,
                timeout_ms: 1500.0,
                correct_to_complete: 5,
                ..MotionTestConfig::default()
            },
        },
        move |u| match u {
            MotionUpdate::Ended { .. } | MotionUpdate::Failed(_) => tx.send(u).is_ok(),
            _ => true,
        },
    )
    .expect("the test starts");
    let record = match rx
        .recv_timeout(Duration::from_secs(60))
        .expect("the test ends")
    {
        MotionUpdate::Ended { record } => record,
        other => panic!("{other:?}"),
    };
    runner.join();
    assert_eq!(
        store.motion_tests("P01", Some(date)).unwrap(),
        vec![record.clone()]
    );
    record
}

#[test]
fn a_motion_test_decodes_through_the_contact_gate_and_keeps_for_how_long_it_held() {
    // good contacts: each arm's wrist flexion is decoded and completed, nothing is held
    let good = motion_test_with_contacts(false);
    let flexions: Vec<_> = good
        .results
        .iter()
        .filter(|r| r.gesture == Gesture::WristFlexion)
        .collect();
    assert_eq!(flexions.len(), 2, "{:?}", good.results);
    assert!(
        flexions
            .iter()
            .all(|r| r.completed && r.realtime_accuracy == 1.0)
    );
    let c = good.contact_rest.expect("counted");
    assert_eq!(c.held_s, [0.0, 0.0]);
    // the demo vocabulary's motions, each 1 s of preparation and at most 1.5 s of motion
    let n = good.results.len() as f64;
    assert!(
        c.test_s > n * 1.0 && c.test_s <= n * 2.5 + 0.5,
        "{} s",
        c.test_s
    );

    // electrodes bad (no donning check): both arms rest whatever the decoder says, as live
    // control would, so no motion is selected and the record says why
    let bad = motion_test_with_contacts(true);
    assert!(
        bad.results
            .iter()
            .all(|r| r.selection_time_ms.is_none() && r.realtime_accuracy == 0.0),
        "{:?}",
        bad.results
    );
    assert_eq!(bad.totals.completed, 0);
    let c = bad.contact_rest.expect("counted");
    // held from the first verdict (half a second) to the end, give or take a stride each side
    for (arm, s) in ["left", "right"].iter().zip(c.held_s) {
        assert!(
            (s - (c.test_s - 0.5)).abs() <= 0.081,
            "{arm} arm held {s} s of {}",
            c.test_s
        );
    }
}

/// [`AlwaysFlexion`] taking `delay` for every window (a decoder slower than the stream).
struct SlowFlexion(AlwaysFlexion, Duration);
impl GestureClassifier for SlowFlexion {
    fn classes(&self) -> &[Gesture] {
        self.0.classes()
    }
    fn probabilities(&self, w: &[f32], out: &mut [f32]) {
        std::thread::sleep(self.1);
        self.0.probabilities(w, out)
    }
}

/// A 3 s trial paced by the wall clock, whose decoder takes `delay` per window and arm.
fn paced_trial(delay: Duration) -> TaskTrialRecord {
    let dir = tempfile::tempdir().unwrap();
    let mut f = always_flexion(dir.path(), false);
    f.per_arm = std::mem::take(&mut f.per_arm)
        .into_iter()
        .map(|(arm, c)| {
            let slow: Box<dyn GestureClassifier> =
                Box::new(SlowFlexion(AlwaysFlexion(c.classes().to_vec()), delay));
            (arm, slow)
        })
        .collect();
    three_second_trial(
        f,
        Arc::new(SystemClock::new()),
        TimeBase::Paced,
        AcquisitionConfig::default(),
    )
}

#[test]
fn decisions_that_arrive_late_move_nothing_and_the_watchdog_stops_the_robot() {
    // a decoder that keeps up: the gesture drives
    let keeps_up = paced_trial(Duration::ZERO);
    assert!(!keeps_up.commands.is_empty(), "{keeps_up:?}");
    // one three times slower than the stream (120 ms for each 40 ms stride): its decisions
    // fall further behind with every stride; acting on them would replay the past
    let behind = paced_trial(Duration::from_millis(60));
    assert!(
        behind.commands.is_empty(),
        "a command from a late decision: {:?}",
        behind.commands.first()
    );
    assert!(
        behind
            .stops
            .iter()
            .any(|s| s.reason == StopReason::Watchdog),
        "{:?}",
        behind.stops
    );
}

/// What a paced drink-from-cup trial under `align` showed: the alignment's state and the
/// base's heading at each snapshot, with the controller's safety state.
struct AlignRun {
    /// (session ms, aligning?, heading rad, safety)
    seen: Vec<(f64, bool, f64, myoteleop::control::SafetyState)>,
    /// Session ms of the clinician's stop, if it was sent.
    stopped_at_ms: Option<f64>,
}

/// A paced trial, every arm confidently at rest, with or without the demo's faulty contacts:
/// the clinician asks to align to the cup once the contacts have been judged; with `stop`, the
/// clinician stops once the alignment has turned the base, then resumes.
fn align_then_stop(faults: bool, stop: bool) -> AlignRun {
    use myoteleop::autonomy::assist::AlignState;
    use myoteleop::control::SafetyState;
    let dir = tempfile::tempdir().unwrap();
    let mut f = always_flexion(dir.path(), faults);
    f.per_arm = std::mem::take(&mut f.per_arm)
        .into_iter()
        .map(|(arm, c)| {
            let rest: Box<dyn GestureClassifier> = Box::new(AlwaysRest(c.classes().to_vec()));
            (arm, rest)
        })
        .collect();
    let (tx, rx) = mpsc::channel();
    let runner = LiveRunner::start(
        LiveSetup {
            store: f.store,
            user: "P01".into(),
            date: f.date,
            source: Box::new(f.sleeves),
            pilot: None,
            clock: Arc::new(SystemClock::new()),
            time: TimeBase::Paced,
            acquisition: AcquisitionConfig::default(),
            classifiers: BuiltClassifiers {
                per_arm: f.per_arm,
                description: BTreeMap::new(),
            },
            // turned 0.3 rad clockwise, the lift 0.1 m above the cup: the cup is in view
            task: beside_the_cup(1, -0.3, 0.1).0,
            time_limit_s: 30.0,
            speeds: MotionSpeeds::default(),
            autonomy: myoteleop::autonomy::Condition::Align,
            maps_dir: None,
            snapshot_hz: 20.0,
            cameras: None,
        },
        move |u| tx.send(u).is_ok(),
    )
    .expect("live session starts");
    let mut run = AlignRun {
        seen: Vec::new(),
        stopped_at_ms: None,
    };
    let (mut asked, mut resumed_at) = (false, None);
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(40) {
        let Ok(u) = rx.recv_timeout(Duration::from_millis(100)) else {
            continue;
        };
        let s = match u {
            LiveUpdate::Snapshot(s) => s,
            LiveUpdate::Failed(e) => panic!("{e}"),
            LiveUpdate::Ended(..) => break,
            _ => continue,
        };
        let aligning = matches!(s.assist.align, AlignState::Aligning { .. });
        run.seen
            .push((s.now_ms, aligning, s.robot.base.heading_rad, s.safety));
        let t0 = run.seen[0].2;
        if !asked && s.now_ms > 700.0 {
            asked = true;
            runner.send(LiveCommand::Align("cup with straw".into()));
        } else if stop
            && run.stopped_at_ms.is_none()
            && aligning
            && (s.robot.base.heading_rad - t0).abs() > 0.02
        {
            run.stopped_at_ms = Some(s.now_ms);
            runner.send(LiveCommand::Operator(Operator::Stop));
        } else if s.safety == SafetyState::Halted && resumed_at.is_none() {
            resumed_at = Some(s.now_ms);
            runner.send(LiveCommand::Operator(Operator::Resume));
        }
        let watched_ms = resumed_at.or(asked.then_some(700.0)).map(|t| s.now_ms - t);
        if watched_ms.is_some_and(|ms| ms > 2500.0) {
            runner.send(LiveCommand::EndTrial);
        }
    }
    runner.join();
    run
}

#[test]
fn the_clinicians_stop_drops_an_alignment_and_nothing_moves_on_its_own_after_resume() {
    use myoteleop::control::SafetyState;
    let run = align_then_stop(false, true);
    let at = run
        .stopped_at_ms
        .expect("the alignment turned the base, then the clinician stopped");
    let after: Vec<_> = run.seen.iter().filter(|s| s.0 > at + 300.0).collect();
    assert!(
        after.iter().any(|s| s.3 == SafetyState::Live),
        "resumed and rested: {:?}",
        run.seen.last()
    );
    assert!(after.iter().all(|s| !s.1), "the alignment was dropped");
    let (first, last) = (after[0].2, after[after.len() - 1].2);
    assert!(
        (last - first).abs() < 0.005,
        "the base turned {} rad after the stop",
        last - first
    );
}

#[test]
fn an_alignment_waits_while_the_contact_gate_holds_an_arm() {
    let run = align_then_stop(true, false);
    assert!(
        run.seen.iter().any(|s| s.1),
        "the request was taken: {:?}",
        run.seen.last()
    );
    let headings: Vec<f64> = run.seen.iter().map(|s| s.2).collect();
    let turned = headings
        .iter()
        .map(|h| (h - headings[0]).abs())
        .fold(0.0, f64::max);
    assert!(
        turned < 1e-9,
        "the base turned {turned} rad with contacts in doubt"
    );
}
