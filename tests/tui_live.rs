//! The live-control screen through the TUI's public API: drawn from a synthetic snapshot of the
//! real simulated home (map, side view, cameras, mapping, safety) on a `TestBackend`, keys
//! turned into the runner's commands, a stop shown prominently, and one end-to-end trial on the
//! simulated participant decoded by the centroid baseline.

#[path = "common/tui_fixtures.rs"]
mod fixtures;
#[path = "common/store_fixtures.rs"]
mod store_fixtures;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use assert_cmd::Command;
use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use myoteleop::control::{Binding, CommandSlot, Mode, Motion, Operator, SafetyState};
use myoteleop::gesture::Gesture;
use myoteleop::live::snapshot::TaskView;
use myoteleop::live::{ArmView, LiveCommand, LiveSnapshot, LiveUpdate};
use myoteleop::robot::tasks::{Task, TaskId};
use myoteleop::robot::{CameraId, Robot, drawing};
use myoteleop::signal::layout::Arm;
use myoteleop::tui::screens::ScreenId;
use myoteleop::tui::screens::live::{Stage, command_for};
use myoteleop::tui::{App, AppEvent, CalibSetup, SourceSpec};
use ratatui::style::Color;

use fixtures::*;

/// A snapshot of the real home at the start of `open-door`, with both cameras rendered, the
/// left hand commanding base-forward in its slot.
fn snapshot(safety: SafetyState) -> LiveSnapshot {
    let task = Task::new(TaskId::OpenDoor, 1);
    let sim = task.start().unwrap();
    let bind = |arm, gesture, motion| Binding {
        mode: Mode::ArmDrive,
        arm,
        gesture,
        motion,
    };
    LiveSnapshot {
        now_ms: 12_340.0,
        mode: Mode::ArmDrive,
        bindings: vec![
            bind(Arm::Left, Gesture::WristFlexion, Motion::BaseForward),
            bind(Arm::Left, Gesture::WristExtension, Motion::BaseBackward),
            bind(Arm::Right, Gesture::WristExtension, Motion::ArmExtend),
        ],
        safety,
        arms: vec![
            ArmView {
                arm: Arm::Left,
                gesture: Gesture::WristFlexion,
                confidence: 0.91,
                votes: 9,
            },
            ArmView {
                arm: Arm::Right,
                gesture: Gesture::Rest,
                confidence: 0.97,
                votes: 11,
            },
        ],
        recent_commands: vec![CommandSlot {
            at_ms: 12_300.0,
            until_ms: 12_400.0,
            mode: Mode::ArmDrive,
            motions: vec![(Arm::Left, Motion::BaseForward)],
        }],
        decision_age_ms: if safety == SafetyState::Watchdog {
            260.0
        } else {
            20.0
        },
        decision_timeout_ms: 120.0,
        chord_held_ms: None,
        mode_switches: 3,
        switching_time_s: 4.5,
        robot: sim.state(),
        links: sim.link_poses().clone(),
        footprints: drawing::footprints(&sim),
        task: Some(TaskView {
            id: "open-door".into(),
            criterion: TaskId::OpenDoor.criterion().into(),
            elapsed_s: 12.34,
            time_limit_s: 300.0,
            complete: false,
            subgoals: Some((2, 5)),
        }),
        cameras: Some([
            sim.render_depth(CameraId::Head, 80, 40).unwrap(),
            sim.render_depth(CameraId::Wrist, 80, 40).unwrap(),
        ]),
        decode_us: 850.0,
        contact_new_bad: [0, 0],
        contact_reference: myoteleop::control::ContactReference::DonningCheck,
        lidar_points: myoteleop::robot::Robot::lidar(&sim).points_world(),
        vote_window: 11,
        assist: myoteleop::autonomy::AssistView {
            condition: myoteleop::autonomy::Condition::Align,
            monitor: Some(myoteleop::autonomy::collision::Verdict {
                v_mps: 0.075,
                w_radps: 0.0,
                scale: 0.5,
                zone: myoteleop::autonomy::collision::Zone::Slowdown,
                time_to_collision_s: Some(1.4),
            }),
            align: myoteleop::autonomy::assist::AlignState::Aligning {
                query: "cup".into(),
                label: "cup".into(),
                alpha: 0.8,
                object: myoteleop::robot::ObjectId::Cup,
            },
            nav: myoteleop::autonomy::assist::NavState::Idle,
            auto_mode: None,
            arm_guard: Vec::new(),
        },
        no_progress_s: 0.0,
        robot_holds: Vec::new(),
    }
}

#[test]
fn the_picker_chooses_the_autonomy_and_the_live_screen_takes_a_target_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let mut a = app(dir.path());
    a.update(key(KeyCode::Char('u')));
    a.update(key(KeyCode::Enter));
    a.update(key(KeyCode::Char('l')));
    assert!(text(&draw(&a, 120, 40)).contains("autonomy teleop"));
    a.update(key(KeyCode::Char('a')));
    assert!(text(&draw(&a, 120, 40)).contains("autonomy align"));
    a.update(key(KeyCode::Esc));
    // the choice stays for the next trial
    start_open_door_with(&mut a, 0);
    feed(&mut a, snapshot(SafetyState::Live));
    let s = text(&draw(&a, 120, 40));
    assert!(s.contains("align → 'cup' α 0.80"), "{s}");
    assert!(s.contains("monitor slow-down ×0.50 1.4 s"), "{s}");
    assert!(s.contains("a align to"), "key bar offers alignment:\n{s}");
    // a opens the field; typed keys are text, not commands (n is not "next mode" here)
    for c in ['a', 'm', 'u', 'g', 'n'] {
        a.update(key(KeyCode::Char(c)));
    }
    a.update(key(KeyCode::Backspace));
    let s = text(&draw(&a, 120, 40));
    assert!(
        s.contains("align to: mug") && s.contains("Enter align to it"),
        "{s}"
    );
    a.update(key(KeyCode::Enter));
    a.update(key(KeyCode::Char('x')));
    // room navigation is off in an align trial: w is no key here
    a.update(key(KeyCode::Char('w')));
    assert_eq!(
        a.live().sent(),
        &[LiveCommand::Align("mug".into()), LiveCommand::CancelAlign]
    );
    a.update(key(KeyCode::Esc));
    a.update(key(KeyCode::Esc));
    // two presses on from align: room; w opens "go to", Enter sends the room
    a.update(key(KeyCode::Char('l')));
    a.update(key(KeyCode::Char('a')));
    a.update(key(KeyCode::Up));
    a.update(key(KeyCode::Enter));
    feed(&mut a, snapshot(SafetyState::Live));
    assert!(text(&draw(&a, 120, 40)).contains("w go to room"));
    a.update(key(KeyCode::Char('w')));
    for c in "kitchen".chars() {
        a.update(key(KeyCode::Char(c)));
    }
    assert!(text(&draw(&a, 120, 40)).contains("go to: kitchen"));
    a.update(key(KeyCode::Enter));
    a.update(key(KeyCode::Char('h')));
    assert_eq!(
        a.live().sent(),
        &[LiveCommand::Room("kitchen".into()), LiveCommand::CancelRoom]
    );
}

fn feed(a: &mut App, s: LiveSnapshot) {
    a.update(AppEvent::Live(LiveUpdate::Started {
        task: "open-door".into(),
        classifier: BTreeMap::new(),
        contact_reference: myoteleop::control::ContactReference::DonningCheck,
    }));
    a.update(AppEvent::Live(LiveUpdate::Snapshot(Box::new(s))));
}

#[test]
fn the_screen_draws_map_side_view_cameras_mapping_hands_commands_and_task() {
    let dir = tempfile::tempdir().unwrap();
    let mut a = app(dir.path());
    start_open_door(&mut a);
    // no model, no collection: the reason and what to do, not a panic
    let s = text(&draw(&a, 120, 40));
    assert!(
        s.contains("no trained model and no collection data on 2026-12-14"),
        "{s}"
    );
    feed(&mut a, snapshot(SafetyState::Live));
    assert_eq!(a.live().stage(), &Stage::Running);
    let buf = draw(&a, 120, 40);
    let s = text(&buf);
    for want in [
        "LIVE: gestures move the robot",
        "ARM-DRIVE",
        " map ",
        "user",
        "lift",
        "head camera",
        "wrist camera",
        "▀",
        "mapping: arm-drive",
        "▶ wrist-flexion   → base-forward",
        "base-forward",
        "votes 9/11",
        "0.91",
        "12.30 s  left base-forward",
        "open-door  12.3 / 300 s",
        "subgoals",
        "2/5",
        "mode switches 3  switching 4.5 s",
        "space STOP",
    ] {
        assert!(s.contains(want), "{want:?} missing:\n{s}");
    }
    // the map draws outlines (braille) and the cameras are shaded in colour
    assert!(s.chars().any(|c| ('\u{2801}'..='\u{28ff}').contains(&c)));
    let shaded = buf
        .content()
        .iter()
        .filter(|c| c.symbol() == "▀" && matches!(c.bg, Color::Rgb(..)))
        .count();
    assert!(shaded > 100, "{shaded} shaded camera cells");
    // the help lists the screen's keys
    a.update(key(KeyCode::Char('?')));
    let s = text(&draw(&a, 120, 40));
    assert!(
        s.contains("clinician stop") && s.contains("next mode"),
        "{s}"
    );
}

#[test]
fn the_ended_trial_says_how_long_bad_contacts_held_an_arm_at_rest() {
    let dir = tempfile::tempdir().unwrap();
    let mut a = app(dir.path());
    start_open_door(&mut a);
    feed(&mut a, snapshot(SafetyState::Live));
    let mut trial = store_fixtures::task_trial(
        "P01",
        chrono::NaiveDate::from_ymd_opt(2026, 12, 14).unwrap(),
        "open-door",
        myoteleop::autonomy::Condition::Teleop,
    );
    let ended = |a: &mut App, t: &myoteleop::store::TaskTrialRecord| {
        a.update(AppEvent::Live(LiveUpdate::Ended(Box::new(t.clone()), 1)));
        text(&draw(a, 120, 40))
    };
    let s = ended(&mut a, &trial);
    assert!(
        s.contains("COMPLETED") && s.contains("stored for today"),
        "{s}"
    );
    assert!(
        !s.contains("bad contacts"),
        "nothing held, nothing said:\n{s}"
    );
    trial.contact_rest_s = Some([0.0, 12.4]);
    let s = ended(&mut a, &trial);
    assert!(
        s.contains("held at rest for bad contacts: left 0.0 s, right 12.4 s"),
        "{s}"
    );
}

#[test]
fn a_held_arm_names_what_its_contacts_are_compared_with() {
    use myoteleop::control::ContactReference;
    let dir = tempfile::tempdir().unwrap();
    let mut a = app(dir.path());
    start_open_door(&mut a);
    let mut snap = snapshot(SafetyState::Live);
    snap.contact_new_bad = [0, 3];
    feed(&mut a, snap.clone());
    let s = text(&draw(&a, 120, 40));
    assert!(s.contains("HELD: 3 bad since check"), "{s}");
    // no check today: the screen says so, and what to do, instead of speaking of a check
    snap.contact_reference = ContactReference::NoCheck;
    feed(&mut a, snap);
    let s = text(&draw(&a, 120, 40));
    assert!(s.contains("HELD: 3 bad (no check)"), "{s}");
    assert!(!s.contains("since check"), "{s}");
}

#[test]
fn a_joint_the_arm_guard_holds_and_a_robot_that_does_not_move_are_on_screen() {
    use myoteleop::autonomy::GuardHold;
    use myoteleop::robot::Dof;
    let dir = tempfile::tempdir().unwrap();
    let mut a = app(dir.path());
    start_open_door(&mut a);
    let mut snap = snapshot(SafetyState::Live);
    snap.assist.arm_guard = vec![
        GuardHold {
            dof: Dof::Lift,
            scale: 0.0,
        },
        GuardHold {
            dof: Dof::Arm,
            scale: 0.4,
        },
    ];
    // commanded for less than the cue: the guard is named, no alarm yet
    snap.no_progress_s = myoteleop::live::stall::STALL_CUE_S - 1.0;
    feed(&mut a, snap.clone());
    let s = text(&draw(&a, 240, 40));
    assert!(s.contains("arm guard lift stopped, arm ×0.40"), "{s}");
    assert!(!s.contains("NO PROGRESS"), "{s}");
    // past it: a red line under the banner says what holds the robot
    snap.no_progress_s = 23.4;
    feed(&mut a, snap);
    let buf = draw(&a, 240, 40);
    let s = text(&buf);
    assert!(
        s.contains("NO PROGRESS: motion commanded for 23 s and the robot has not moved: held by the arm guard (lift stopped, arm ×0.40)"),
        "{s}"
    );
    let red = buf.content().iter().filter(|c| c.bg == Color::Red).count();
    assert!(red > 50, "{red} red cells");
    // what the robot itself reports is named too; with nothing known, where to look
    let mut snap = snapshot(SafetyState::Live);
    snap.no_progress_s = 40.0;
    snap.robot_holds = vec!["lift at its upper limit".into()];
    feed(&mut a, snap.clone());
    let s = text(&draw(&a, 240, 40));
    assert!(
        s.contains("for 40 s and the robot has not moved: held by lift at its upper limit"),
        "{s}"
    );
    snap.robot_holds.clear();
    feed(&mut a, snap);
    let s = text(&draw(&a, 240, 40));
    assert!(
        s.contains("check the robot for a contact or a joint at its limit"),
        "{s}"
    );
}

#[test]
fn small_and_tiny_terminals_draw_without_panicking() {
    let dir = tempfile::tempdir().unwrap();
    let mut a = app(dir.path());
    start_open_door(&mut a);
    feed(&mut a, snapshot(SafetyState::Halted));
    for (w, h) in [(60, 20), (72, 24), (200, 60), (30, 8)] {
        let s = text(&draw(&a, w, h));
        assert!(!s.trim().is_empty(), "{w}x{h}");
    }
    assert!(text(&draw(&a, 72, 24)).contains("STOPPED"));
}

#[test]
fn a_clinician_stop_and_the_watchdog_are_big_and_red() {
    let dir = tempfile::tempdir().unwrap();
    let mut a = app(dir.path());
    start_open_door(&mut a);
    for (safety, want) in [
        (SafetyState::Halted, "STOPPED BY CLINICIAN: r resumes"),
        (
            SafetyState::Watchdog,
            "WATCHDOG: no decision for 260 ms (timeout 120 ms)",
        ),
    ] {
        feed(&mut a, snapshot(safety));
        let buf = draw(&a, 120, 40);
        let s = text(&buf);
        assert!(s.contains(want), "{want} missing:\n{s}");
        // a full-width red banner, three rows high
        let red_rows = (0..buf.area.height)
            .filter(|&y| (5..115).all(|x| buf[(x, y)].bg == Color::Red))
            .count();
        assert!(red_rows >= 3, "{red_rows} red rows:\n{s}");
    }
    feed(&mut a, snapshot(SafetyState::Live));
    let buf = draw(&a, 120, 40);
    assert!(!buf.content().iter().any(|c| c.bg == Color::Red));
}

#[test]
fn keys_map_to_the_runners_commands() {
    let k = |c| KeyEvent::new(c, KeyModifiers::NONE);
    let op = LiveCommand::Operator;
    assert_eq!(
        command_for(k(KeyCode::Char(' ')), true),
        Some(op(Operator::Stop))
    );
    assert_eq!(
        command_for(k(KeyCode::Char('r')), true),
        Some(op(Operator::Resume))
    );
    assert_eq!(
        command_for(k(KeyCode::Char('n')), true),
        Some(op(Operator::NextMode))
    );
    assert_eq!(
        command_for(k(KeyCode::Char('g')), true),
        Some(op(Operator::GestureControlOff))
    );
    assert_eq!(
        command_for(k(KeyCode::Char('g')), false),
        Some(op(Operator::GestureControlOn))
    );
    assert_eq!(
        command_for(k(KeyCode::Esc), true),
        Some(LiveCommand::EndTrial)
    );
    assert_eq!(command_for(k(KeyCode::Char('x')), true), None);

    // through the app: g toggles, and the key bar says what g does next
    let dir = tempfile::tempdir().unwrap();
    let mut a = app(dir.path());
    start_open_door(&mut a);
    feed(&mut a, snapshot(SafetyState::Live));
    for c in [' ', 'r', 'n', 'g'] {
        a.update(key(KeyCode::Char(c)));
    }
    assert!(text(&draw(&a, 120, 40)).contains("g gesture control on"));
    a.update(key(KeyCode::Char('g')));
    assert_eq!(
        a.live().sent(),
        &[
            op(Operator::Stop),
            op(Operator::Resume),
            op(Operator::NextMode),
            op(Operator::GestureControlOff),
            op(Operator::GestureControlOn),
        ]
    );
    // Esc ends the trial; with nothing running the screen says so, and Esc goes back
    a.update(key(KeyCode::Esc));
    assert_eq!(a.live().sent().last(), Some(&LiveCommand::EndTrial));
    assert!(matches!(a.live().stage(), Stage::Failed(_)));
    a.update(key(KeyCode::Esc));
    assert_eq!(a.active(), ScreenId::Dashboard);
}

fn bin(dir: &Path) -> Command {
    let mut c = Command::cargo_bin("myoteleop").unwrap();
    c.env("MYOTELEOP_DB", db(dir));
    c
}

/// A shipped protocol with short phases and `sets` × `reps` (as `tests/cli_motion_test.rs`).
fn quick(dir: &Path, name: &str, sets: u32, reps: u32) -> PathBuf {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(repo.join("sessions").join(name)).unwrap();
    let text = text
        .replace("cue_s = 3.0", "cue_s = 0.5")
        .replace("hold_s = 5.0", "hold_s = 1.5")
        .replace("keep_s = 4.0", "keep_s = 1.0")
        .replace("rest_s = 2.0", "rest_s = 0.5")
        .replace("rest_s = 3.0", "rest_s = 0.5")
        .replace("sets = 5", &format!("sets = {sets}"))
        .replace("sets = 3", &format!("sets = {sets}"))
        .replace("repetitions = 3", &format!("repetitions = {reps}"));
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Receives and applies events until `done` holds; panics after `limit` (a hang, not a timing
/// assertion: the trial runs in real time and its first snapshot comes within a second).
fn run_until(
    a: &mut App,
    rx: &std::sync::mpsc::Receiver<AppEvent>,
    limit: Duration,
    what: &str,
    done: impl Fn(&App) -> bool,
) {
    let end = Instant::now() + limit;
    while !done(a) {
        assert!(
            Instant::now() < end,
            "{what} did not happen: {:?}",
            a.live()
        );
        if let Ok(ev) = rx.recv_timeout(Duration::from_millis(100)) {
            a.update(ev);
        }
    }
}

#[test]
fn a_live_trial_on_the_simulated_participant_streams_snapshots_and_ends_stored_on_esc() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    bin(d)
        .args(["user", "create", "--id", "P01", "--template"])
        .arg(repo.join("profiles/demo.toml"))
        .assert()
        .success();
    let args = ["--headless", "--speed", "100", "--date", DAY, "--no-redo"];
    for (protocol, sets, reps) in [("mvc.toml", 1, 1), ("daily-calibration.toml", 2, 2)] {
        bin(d)
            .args(["collect", "--user", "P01", "--protocol"])
            .arg(quick(d, protocol, sets, reps))
            .args(args)
            .arg("--no-recording")
            .assert()
            .success();
    }
    let (tx, rx) = myoteleop::tui::event::channel();
    let spec = SourceSpec::Sim {
        seed: 7,
        faults: false,
        mains_hz: 60.0,
    };
    let mut a = App::new(info(), None, "demo", DAY)
        .with_calibration(CalibSetup::new(Some(db(d)), Some(spec), day()))
        .with_events(tx);
    start_open_door(&mut a);
    run_until(&mut a, &rx, Duration::from_secs(60), "a snapshot", |a| {
        a.live().snapshot().is_some()
    });
    let s = text(&draw(&a, 120, 40));
    assert!(s.contains("centroid baseline"), "{s}");
    assert!(s.contains("open-door") && s.contains("head camera"), "{s}");
    a.update(key(KeyCode::Esc));
    run_until(
        &mut a,
        &rx,
        Duration::from_secs(60),
        "the trial's end",
        |a| matches!(a.live().stage(), Stage::Ended(_)),
    );
    let Stage::Ended(r) = a.live().stage() else {
        unreachable!()
    };
    assert_eq!(r.task, "open-door");
    assert_eq!(r.ended_by.as_deref(), Some("ended by the clinician"));
    let s = text(&draw(&a, 120, 40));
    assert!(
        s.contains("NOT COMPLETED") && s.contains("stored for today"),
        "{s}"
    );
    let stored = a.store().unwrap().task_trials("P01", Some(day())).unwrap();
    assert_eq!(stored.len(), 1);
    // the participant's NASA-TLX for it (SUS skipped), linked by the seq the runner reported
    assert!(s.contains("u questionnaires"), "{s}");
    a.update(key(KeyCode::Char('u')));
    assert_eq!(a.active(), ScreenId::Questionnaire);
    a.update(key(KeyCode::Char('s')));
    for c in "323212".chars() {
        a.update(key(KeyCode::Char(c)));
    }
    a.update(key(KeyCode::Enter));
    assert_eq!(a.active(), ScreenId::Live);
    let q = a
        .store()
        .unwrap()
        .questionnaires("P01", Some(day()))
        .unwrap();
    assert_eq!(
        (q.len(), q[0].task_trial_seq, q[0].task.as_str()),
        (1, Some(1), "open-door")
    );
    a.update(key(KeyCode::Enter));
    assert_eq!(a.active(), ScreenId::Dashboard);
}
