//! Object alignment against the real simulation: the detector on head camera views of task
//! setups (centroids against the objects' true poses, nothing out of view, the cup/lid
//! confusion rate over seeds against the documented model), and the assist closing the loop on
//! a `SimRobot` at 25 Hz with a resting user.

use myoteleop::autonomy::align::{
    ASSISTED, AlignParams, Aligner, Detection, DetectorParams, detect, detect_in_head_view,
};
use myoteleop::control::MotionSpeeds;
use myoteleop::robot::camera::CameraId;
use myoteleop::robot::kinematics::{self, BasePose, GRASP_CENTRE_X_M};
use myoteleop::robot::tasks::{Task, TaskId};
use myoteleop::robot::{Dof, JointCommand, ObjectId, Robot, SimRobot};
use nalgebra::Vector3;

#[path = "common/cup_fixtures.rs"]
mod cup_fixtures;
use cup_fixtures::beside_the_cup;

const W: usize = 160;
const H: usize = 96;

/// [`beside_the_cup`]'s simulation and the plan's grasp base pose.
fn at_the_side_table(seed: u64, dheading_rad: f64, dlift_m: f64) -> (SimRobot, BasePose) {
    let (task, grasp_base) = beside_the_cup(seed, dheading_rad, dlift_m);
    (task.start().unwrap(), grasp_base)
}

/// (scene seed, heading offset rad, lift offset m) of the starts near the side table: turned
/// clockwise (turning the other way soon brings the base's corner to the table), the lift
/// above or just below the cup's grasp height (the retracted gripper is over the table).
const START_OFFSETS: [(u64, f64, f64); 3] = [(1, -0.3, 0.1), (2, -0.15, -0.02), (3, -0.45, 0.2)];

fn true_centre(sim: &SimRobot, id: ObjectId) -> Vector3<f64> {
    sim.object_pose(id).unwrap().translation.vector
}

fn head_detect(sim: &SimRobot, query: &str, seed: u64) -> Vec<Detection> {
    detect_in_head_view(sim, query, seed, W, H, &DetectorParams::default()).unwrap()
}

/// Φ(x), the standard normal CDF (Abramowitz–Stegun 7.1.26 erf, |error| < 1.5e-7).
fn phi(x: f64) -> f64 {
    let z = x.abs() / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.327_591_1 * z);
    let poly = t
        * (0.254_829_592
            + t * (-0.284_496_736
                + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    let erf = 1.0 - poly * (-z * z).exp();
    if x >= 0.0 {
        0.5 * (1.0 + erf)
    } else {
        0.5 * (1.0 - erf)
    }
}

#[test]
fn the_cup_and_lid_centroids_are_within_3_cm_of_the_objects() {
    for (seed, dheading, dlift) in START_OFFSETS {
        let (sim, _) = at_the_side_table(seed, dheading, dlift);
        let dets = head_detect(&sim, "cup", seed);
        for id in [ObjectId::Cup, ObjectId::Lid] {
            let d = dets
                .iter()
                .find(|d| d.object == id)
                .unwrap_or_else(|| panic!("seed {seed}: {id:?} not detected: {dets:?}"));
            let err = (d.centroid_world - true_centre(&sim, id)).norm();
            assert!(err < 0.03, "seed {seed} {id:?}: centroid off by {err} m");
            assert!(d.confidence > 0.0 && d.confidence <= 1.0 && d.label == "cup");
            assert!(d.bbox.col_min <= d.bbox.col_max && d.bbox.row_max < H);
        }
        // Sorted by confidence.
        assert!(dets.windows(2).all(|w| w[0].confidence >= w[1].confidence));
    }
}

#[test]
fn nothing_is_found_out_of_view() {
    // Drink-from-cup's start: the robot in the middle of the bedroom, head on the stowed
    // gripper; the energy drink is in the kitchen behind two walls.
    for (task, queries) in [
        (TaskId::DrinkFromCup, &["cup", "lid", "cup with straw"][..]),
        (TaskId::EnergyDrinkKitchen, &["energy drink", "can"][..]),
    ] {
        let sim = Task::new(task, 1).start().unwrap();
        let img = sim.render_depth(CameraId::Head, W, H).unwrap();
        let seen: Vec<ObjectId> = img.hit.iter().flatten().filter_map(|h| h.object).collect();
        assert!(seen.is_empty(), "{task}: objects in view {seen:?}");
        for q in queries {
            for seed in 0..20 {
                assert!(head_detect(&sim, q, seed).is_empty(), "{task} {q} {seed}");
            }
        }
    }
}

/// How often the top detection is not `wanted`, over detector seeds in three scenes.
fn confusion_rate(query: &str, wanted: ObjectId) -> f64 {
    let mut wrong = 0;
    let mut n = 0;
    for (scene, dheading, dlift) in START_OFFSETS {
        let (sim, _) = at_the_side_table(scene, dheading, dlift);
        let img = sim.render_depth(CameraId::Head, W, H).unwrap();
        let s = sim.state();
        let pose = kinematics::forward(&s.base, &s.joints).head_camera;
        for k in 0..300 {
            let seed = scene * 1000 + k;
            let dets = detect(&img, &pose, query, seed, &DetectorParams::default()).unwrap();
            n += 1;
            if dets.first().map(|d| d.object) != Some(wanted) {
                wrong += 1;
            }
        }
    }
    wrong as f64 / n as f64
}

#[test]
fn generic_queries_confuse_cup_and_lid_at_the_documented_rate_specific_ones_do_not() {
    // The documented model: text matches from the attribute weights ("cup": cup 1.0, lid 0.75;
    // "lid": lid 1.0, cup 0.7; "cup with straw": cup 1.0, lid (0.75 + 0)/2; "cup lid": lid
    // 1.0, cup 1.0/2), noise σ; both objects well visible, so the wrong one ranks first with
    // probability ≈ Φ(−Δ / (σ√2)).
    let sigma = DetectorParams::default().noise_sd;
    let expected = |delta: f64| phi(-delta / (sigma * std::f64::consts::SQRT_2));
    let n = 900.0;
    for (query, wanted, delta) in [
        ("cup", ObjectId::Cup, 0.25),
        ("lid", ObjectId::Lid, 0.3),
        ("cup with straw", ObjectId::Cup, 0.625),
        ("cup lid", ObjectId::Lid, 0.5),
    ] {
        let p = expected(delta);
        let rate = confusion_rate(query, wanted);
        eprintln!("{query:?}: confused in {rate:.3} of 900 seeds, model {p:.3}");
        // Binomial spread plus a margin for the visibility factors (not exactly 1).
        let tol = 4.0 * (p * (1.0 - p) / n).sqrt() + 0.02;
        assert!(
            (rate - p).abs() < tol,
            "{query:?}: confused in {rate:.3} of seeds, model {p:.3} ± {tol:.3}"
        );
    }
    // The specific query fixes most of it.
    assert!(
        confusion_rate("cup with straw", ObjectId::Cup)
            < confusion_rate("cup", ObjectId::Cup) / 4.0
    );
}

#[test]
fn a_resting_user_is_aligned_and_then_approaches_by_themselves() {
    let speeds = MotionSpeeds::default();
    for (seed, dheading, dlift) in START_OFFSETS {
        let (mut sim, grasp_base) = at_the_side_table(seed, dheading, dlift);
        let start = sim.state();
        let dets = head_detect(&sim, "cup with straw", seed);
        let top = dets.first().expect("the cup is in view");
        assert_eq!(top.object, ObjectId::Cup, "seed {seed}");
        let aligner = Aligner::from_detection(top, &start, AlignParams::default()).unwrap();
        assert!(
            aligner.alpha() > 0.9,
            "confident detection: α {}",
            aligner.alpha()
        );

        // 25 Hz ticks, the user resting (an empty command valid for the tick's slot).
        let mut t = 0.0;
        let mut done_at = None;
        for _ in 0..250 {
            let state = sim.state();
            let rest = JointCommand::new(t + 0.1);
            let (cmd, step) = aligner.command(&rest, &state, &speeds).unwrap();
            for dof in Dof::ALL {
                if !ASSISTED.contains(&dof) {
                    assert_eq!(cmd.get(dof), None, "{dof:?} commanded by the assist");
                }
            }
            if step.done && done_at.is_none() {
                done_at = Some(t);
            }
            sim.command(&cmd).unwrap();
            t += 0.04;
            sim.advance_to(t).unwrap();
        }
        let done_at = done_at.expect("aligned within 10 s");
        assert!(done_at < 4.0, "seed {seed}: aligned after {done_at} s");
        let end = sim.state();
        assert_eq!(end.collisions, 0);
        assert_eq!(end.user_contacts, 0);
        // Approach and grasp DOFs untouched; the base turned in place.
        assert_eq!(end.joints.arm_m, start.joints.arm_m);
        assert_eq!(end.joints.wrist_yaw_rad, start.joints.wrist_yaw_rad);
        assert_eq!(end.joints.wrist_pitch_rad, start.joints.wrist_pitch_rad);
        assert_eq!(end.joints.wrist_roll_rad, start.joints.wrist_roll_rad);
        assert_eq!(end.joints.gripper_m, start.joints.gripper_m);
        assert!((end.base.x_m - start.base.x_m).abs() < 1e-9);
        assert!((end.base.y_m - start.base.y_m).abs() < 1e-9);

        // Against the true cup: on the arm's line (lateral offset within what 2° and the
        // centroid's error allow at this distance) and at the grasp centre's height.
        let cup = true_centre(&sim, ObjectId::Cup);
        let g = Vector3::new(GRASP_CENTRE_X_M, 0.0, 0.0);
        let (lift, arm, lateral) = kinematics::arm_for_point(&end.base, 0.0, 0.0, 0.0, g, cup);
        let r = (cup.xy() - Vector3::new(end.base.x_m, end.base.y_m, 0.0).xy()).norm();
        assert!(
            lateral.abs() < r * 2f64.to_radians().sin() + 0.01,
            "seed {seed}: cup {lateral} m off the arm's line"
        );
        assert!(
            (lift - end.joints.lift_m).abs() < 0.02,
            "seed {seed}: lift off by {}",
            lift - end.joints.lift_m
        );
        // The task's own plan grasps from this spot at heading south.
        let dh = kinematics::wrap_pi(end.base.heading_rad - grasp_base.heading_rad);
        assert!(
            dh.abs() < 3f64.to_radians(),
            "seed {seed}: heading {dh} rad from the plan's"
        );

        // The user now extends the arm (the assist keeps holding heading and lift); the grasp
        // centre arrives at the cup.
        for _ in 0..200 {
            let state = sim.state();
            if state.joints.arm_m >= arm {
                break;
            }
            let extend = JointCommand::new(t + 0.1).with(Dof::Arm, 0.08);
            let (cmd, _) = aligner.command(&extend, &state, &speeds).unwrap();
            assert_eq!(cmd.get(Dof::Arm), Some(0.08));
            sim.command(&cmd).unwrap();
            t += 0.04;
            sim.advance_to(t).unwrap();
        }
        sim.stop();
        sim.advance_to(t + 0.5).unwrap();
        let reach = (sim.link_poses().grasp_centre() - true_centre(&sim, ObjectId::Cup)).norm();
        eprintln!(
            "seed {seed}: aligned after {done_at:.2} s, cup {lateral:+.4} m off the line, lift \
             error {:+.4} m, heading {:+.2}° from the plan's, grasp centre {reach:.4} m from the cup",
            lift - end.joints.lift_m,
            dh.to_degrees()
        );
        assert!(
            reach < 0.03,
            "seed {seed}: grasp centre {reach} m from the cup"
        );
        assert_eq!(sim.state().collisions, 0);
    }
}

#[test]
fn an_unsure_detection_assists_less() {
    let (sim, _) = at_the_side_table(1, -0.3, 0.1);
    let state = sim.state();
    let cup = true_centre(&sim, ObjectId::Cup);
    let speeds = MotionSpeeds::default();
    let rest = JointCommand::new(0.1);
    let sure = Aligner::new("cup", cup, 0.95, &state, AlignParams::default()).unwrap();
    let unsure = Aligner::new("cup", cup, 0.7, &state, AlignParams::default()).unwrap();
    let none = Aligner::new("cup", cup, 0.4, &state, AlignParams::default()).unwrap();
    let w = |a: &Aligner| {
        a.command(&rest, &state, &speeds)
            .unwrap()
            .0
            .get(Dof::BaseAngular)
            .unwrap_or(0.0)
    };
    assert!(w(&sure) > 0.0);
    assert!((w(&unsure) - 0.5 * w(&sure)).abs() < 1e-9);
    assert_eq!(w(&none), 0.0);
}

#[test]
fn alignment_pauses_while_contacts_are_doubtful_and_an_explicit_stop_drops_it() {
    use myoteleop::autonomy::assist::AlignState;
    use myoteleop::autonomy::collision::MonitorConfig;
    use myoteleop::autonomy::{Condition, SharedAutonomy};
    let (seed, dheading, dlift) = START_OFFSETS[0];
    let (mut sim, _) = at_the_side_table(seed, dheading, dlift);
    let mut a = SharedAutonomy::new(
        Condition::Align,
        MonitorConfig::default(),
        MotionSpeeds::default(),
        seed,
    );
    assert!(matches!(
        a.request_align("cup with straw", &sim),
        AlignState::Aligning { .. }
    ));
    let heading = |s: &SimRobot| s.state().base.heading_rad;
    let start = heading(&sim);
    let mut t = 0.0;
    let mut run = |a: &mut SharedAutonomy, sim: &mut SimRobot, secs: f64| {
        let mut moved = false;
        for _ in 0..(secs / 0.04).round() as usize {
            t += 0.04;
            // the user rests: no command of theirs
            if let Some(cmd) = a.step(t, None, &*sim, true) {
                moved |= Dof::ALL
                    .iter()
                    .any(|&d| cmd.get(d).is_some_and(|v| v != 0.0));
                sim.command(&cmd).unwrap();
            }
            sim.advance_to(t).unwrap();
        }
        moved
    };
    // an arm held at Rest for bad contacts: the user could not object, nothing moves
    a.set_contacts_doubtful(true);
    assert!(
        !run(&mut a, &mut sim, 1.0),
        "alignment moved with contacts in doubt"
    );
    assert_eq!(heading(&sim), start);
    assert!(matches!(a.align_state(), AlignState::Aligning { .. }));
    // contacts good again: the request the user made goes on
    a.set_contacts_doubtful(false);
    assert!(run(&mut a, &mut sim, 0.4));
    assert_ne!(heading(&sim), start);
    // the clinician's stop (or the watchdog) drops it: nothing moves on its own afterwards
    a.cancel_all();
    assert!(matches!(a.align_state(), AlignState::Idle));
    let stopped = heading(&sim);
    sim.stop();
    assert!(!run(&mut a, &mut sim, 1.0));
    assert!(
        (heading(&sim) - stopped).abs() < 0.02,
        "only coasting to a stop"
    );
}
