//! The simulated Stretch: limits, the base rule, command slots, stop, collisions, lidar,
//! cameras, grasping and free fall, determinism.

use myoteleop::robot::camera::CameraId;
use myoteleop::robot::home::{self, Kind, ObjectId};
use myoteleop::robot::kinematics::{self, BasePose, GRASP_CENTRE_X_M, JointState};
use myoteleop::robot::{Dof, JointCommand, Robot, RobotError, SimConfig, SimRobot};
use nalgebra::Vector3;

fn sim_at(base: BasePose, joints: JointState) -> SimRobot {
    SimRobot::with_config(&SimConfig {
        base,
        joints,
        jitter_m: 0.0,
        ..SimConfig::default()
    })
    .unwrap()
}

/// Facing the bedroom's east wall (inner face x = 4.95) from the room, in free space.
fn facing_east_wall(x_m: f64) -> SimRobot {
    sim_at(BasePose::new(x_m, 3.6, 0.0), JointState::default())
}

#[test]
fn lift_stops_at_its_range_and_obeys_acceleration() {
    let mut s = facing_east_wall(4.0);
    s.command(&JointCommand::new(30.0).with(Dof::Lift, 1.0))
        .unwrap();
    s.advance_to(0.1).unwrap();
    let v = s.state().velocity[Dof::Lift.index()];
    assert!(
        v <= 0.3 * 0.1 + 1e-9,
        "lift accelerated faster than 0.3 m/s²: {v}"
    );
    s.advance_to(20.0).unwrap();
    let st = s.state();
    assert!(
        (st.joints.lift_m - 1.10).abs() < 1e-9,
        "{}",
        st.joints.lift_m
    );
    assert_eq!(st.velocity[Dof::Lift.index()], 0.0);
    // The commanded 1 m/s was clamped to Stretch's 0.15 m/s.
    let mut s = facing_east_wall(4.0);
    s.command(&JointCommand::new(30.0).with(Dof::Lift, 1.0))
        .unwrap();
    s.advance_to(2.0).unwrap();
    assert!((s.state().velocity[Dof::Lift.index()] - 0.15).abs() < 1e-9);
}

#[test]
fn base_is_capped_when_the_lift_is_high() {
    let mut s = sim_at(
        BasePose::new(3.9, 3.6, std::f64::consts::PI),
        JointState {
            lift_m: 0.6,
            ..JointState::default()
        },
    );
    assert!(s.state().base_capped);
    s.command(&JointCommand::new(3.0).with(Dof::BaseLinear, 0.3))
        .unwrap();
    s.advance_to(2.5).unwrap();
    let v = s.state().velocity[Dof::BaseLinear.index()];
    assert!((v - 0.1).abs() < 1e-9, "capped base speed {v}");
}

#[test]
fn a_command_expires_after_its_slot_and_the_robot_stops_by_itself() {
    let mut s = facing_east_wall(3.9);
    s.command(&JointCommand::new(1.0).with(Dof::BaseLinear, -0.2))
        .unwrap();
    s.advance_to(1.0).unwrap();
    assert!(s.state().velocity[0] < -0.19);
    s.advance_to(3.0).unwrap();
    let st = s.state();
    assert_eq!(st.velocity[0], 0.0, "still moving after the slot");
    // 0.2 m/s reached in 0.667 s at 0.3 m/s², held to 1 s, braked in 0.667 s:
    // 0.0667 + 0.0667 + 0.0667 = 0.2 m.
    assert!((3.9 - st.base.x_m - 0.2).abs() < 0.005, "{}", st.base.x_m);
}

#[test]
fn stop_halts_at_the_emergency_deceleration() {
    let mut s = facing_east_wall(3.9);
    s.command(&JointCommand::new(10.0).with(Dof::Arm, 0.3))
        .unwrap();
    s.advance_to(1.0).unwrap();
    assert!((s.state().velocity[Dof::Arm.index()] - 0.3).abs() < 1e-9);
    s.stop();
    s.advance_to(1.2).unwrap();
    let st = s.state();
    assert!(st.stopped);
    // 0.3 m/s at 0.8 m/s² stops in 0.375 s; 0.2 s in, 0.14 m/s remain.
    assert!(
        (st.velocity[Dof::Arm.index()] - 0.14).abs() < 1e-6,
        "{}",
        st.velocity[3]
    );
    s.advance_to(1.5).unwrap();
    assert_eq!(s.state().velocity[Dof::Arm.index()], 0.0);
}

#[test]
fn bad_input_is_an_error_naming_the_field() {
    let mut s = facing_east_wall(3.9);
    let err = s
        .command(&JointCommand::new(1.0).with(Dof::WristPitch, f64::NAN))
        .unwrap_err();
    assert!(err.to_string().contains("wrist-pitch"), "{err}");
    assert!(s.advance_to(f64::INFINITY).is_err());
    let err = SimRobot::with_config(&SimConfig {
        joints: JointState {
            arm_m: 0.9,
            ..JointState::default()
        },
        ..SimConfig::default()
    })
    .err()
    .unwrap();
    assert!(
        matches!(err, RobotError::OutOfRange { field: "arm", .. }),
        "{err}"
    );
    assert!(s.render_depth(CameraId::Head, 0, 10).is_err());
}

#[test]
fn the_base_is_blocked_by_a_wall_and_counts_one_collision() {
    let mut s = facing_east_wall(4.5);
    s.command(&JointCommand::new(6.0).with(Dof::BaseLinear, 0.2))
        .unwrap();
    s.advance_to(6.0).unwrap();
    let st = s.state();
    let front = st.base.x_m + kinematics::BASE_X_MAX_M;
    assert!(
        front <= 4.95 + 1.01e-3 && front > 4.94,
        "front of the base at {front}"
    );
    assert_eq!(st.collisions, 1, "one contact, one event");
    // Pushing again after backing off is a second event.
    s.command(&JointCommand::new(7.0).with(Dof::BaseLinear, -0.1))
        .unwrap();
    s.advance_to(7.5).unwrap();
    s.command(&JointCommand::new(10.0).with(Dof::BaseLinear, 0.1))
        .unwrap();
    s.advance_to(10.0).unwrap();
    assert_eq!(s.state().collisions, 2);
}

#[test]
fn lidar_measures_the_wall_ahead() {
    let s = facing_east_wall(4.5);
    let scan = s.lidar();
    assert_eq!(scan.ranges_m.len(), 360);
    // Ray 0 points forward (east): wall face at x = 4.95, laser at the base origin.
    assert!(
        (scan.ranges_m[0] as f64 - 0.45).abs() < 2e-3,
        "{}",
        scan.ranges_m[0]
    );
    // 30° off axis the same plane is 0.45 / cos 30° away.
    let r30 = scan.ranges_m[30] as f64;
    assert!(
        (r30 - 0.45 / 30f64.to_radians().cos()).abs() < 3e-3,
        "{r30}"
    );
}

#[test]
fn head_camera_sees_the_wall_at_its_depth() {
    let s = facing_east_wall(4.2);
    let (w, h) = (80, 40);
    let img = s.render_depth(CameraId::Head, w, h).unwrap();
    let cam = s.link_poses().head_camera;
    let (hfov, vfov) = CameraId::Head.fov_rad();
    let o = cam.translation.vector;
    let mut checked = 0;
    for row in 0..h {
        for col in 0..w {
            let (d, hit) = img.at(col, row).unwrap();
            if hit.map(|h| h.kind) != Some(Kind::Wall) {
                continue;
            }
            // The pixel's ray, as the camera model defines it, meets the wall plane x = 4.95.
            let u = 1.0 - 2.0 * (col as f64 + 0.5) / w as f64;
            let v = 1.0 - 2.0 * (row as f64 + 0.5) / h as f64;
            let d_cam = Vector3::new(1.0, u * (hfov / 2.0).tan(), v * (vfov / 2.0).tan());
            let dir = cam.rotation * d_cam;
            let t = (4.95 - o.x) / dir.x;
            let hit_point = o + dir * t;
            if hit_point.y > 2.95 && hit_point.y < 4.9 && hit_point.z < 2.3 {
                // Depth along the optical axis is t (d_cam has unit x).
                assert!(
                    (d as f64 - t).abs() < 0.01,
                    "pixel ({col}, {row}): {d} vs {t}"
                );
                checked += 1;
            }
        }
    }
    assert!(checked > 100, "only {checked} wall pixels checked");
}

/// The pose from which the grasp centre is at the cup with the arm at 0.25 m, facing south.
fn at_cup(gripper_m: f64) -> SimRobot {
    let cup = home::ObjectId::Cup.default_place();
    let target = Vector3::new(cup.x_m, cup.y_m, cup.surface_m + 0.06);
    let g = Vector3::new(GRASP_CENTRE_X_M, 0.0, 0.0);
    let heading = -std::f64::consts::FRAC_PI_2;
    let base = kinematics::base_for_point(heading, 0.25, 0.0, 0.0, 0.0, g, target);
    let (lift, arm, lateral) = kinematics::arm_for_point(&base, 0.0, 0.0, 0.0, g, target);
    assert!(lateral.abs() < 1e-9);
    sim_at(
        base,
        JointState {
            lift_m: lift,
            arm_m: arm,
            wrist_yaw_rad: 0.0,
            wrist_pitch_rad: 0.0,
            wrist_roll_rad: 0.0,
            gripper_m,
            ..JointState::default()
        },
    )
}

#[test]
fn wrist_camera_sees_the_cup_between_the_fingers() {
    let s = at_cup(0.09);
    let img = s.render_depth(CameraId::Wrist, 80, 40).unwrap();
    let (d, hit) = img.at(40, 20).unwrap();
    assert_eq!(hit.and_then(|h| h.object), Some(ObjectId::Cup), "{hit:?}");
    // Camera 0.15 m behind the grasp centre along the fingers, the cup's near side 0.04 m
    // closer; depth along the axis tilted 0.35 rad.
    let expected = (GRASP_CENTRE_X_M - 0.04) / 0.35f64.cos();
    assert!(
        (d as f64 - expected).abs() < 0.02,
        "depth {d}, expected ≈ {expected}"
    );
}

#[test]
fn grasp_holds_and_release_drops_under_gravity() {
    let mut s = at_cup(0.09);
    s.command(&JointCommand::new(2.0).with(Dof::Gripper, -0.1))
        .unwrap();
    s.advance_to(2.0).unwrap();
    assert_eq!(s.state().held, Some(ObjectId::Cup));
    assert!((s.state().joints.gripper_m - 0.08).abs() < 1e-9);
    let z0 = s.object_pose(ObjectId::Cup).unwrap().translation.z;
    s.command(&JointCommand::new(4.0).with(Dof::Lift, 0.15))
        .unwrap();
    s.advance_to(4.5).unwrap();
    let z1 = s.object_pose(ObjectId::Cup).unwrap().translation.z;
    assert!(
        z1 - z0 > 0.25,
        "the cup did not follow the lift: {z0} → {z1}"
    );
    // Open: the cup is let go once the fingers clear it, then falls freely.
    s.command(&JointCommand::new(10.0).with(Dof::Gripper, 0.1))
        .unwrap();
    let mut t = 4.5;
    while s.state().held.is_some() {
        t += 0.01;
        s.advance_to(t).unwrap();
        assert!(t < 6.0, "never released");
    }
    let z_release = s.object_pose(ObjectId::Cup).unwrap().translation.z;
    s.advance_to(t + 0.15).unwrap();
    let drop = z_release - s.object_pose(ObjectId::Cup).unwrap().translation.z;
    let free_fall = 0.5 * 9.81 * 0.15f64.powi(2);
    assert!(
        (drop - free_fall).abs() < 0.15 * free_fall,
        "fell {drop} m in 0.15 s, free fall {free_fall}"
    );
    s.advance_to(t + 2.0).unwrap();
    let rest = s.object_pose(ObjectId::Cup).unwrap().translation.z;
    // On the table, upright (centre 6 cm up) or tipped over on its side (4 cm up).
    let above = rest - home::SIDE_TABLE_TOP_M;
    assert!((0.035..0.065).contains(&above), "cup rests at {rest}");
}

#[test]
fn same_seed_same_run_other_seed_other_placement() {
    let run = |seed| {
        let mut s = SimRobot::new(seed);
        s.command(
            &JointCommand::new(2.0)
                .with(Dof::BaseAngular, 0.5)
                .with(Dof::Lift, 0.1),
        )
        .unwrap();
        s.advance_to(3.0).unwrap();
        (s.state(), s.object_pose(ObjectId::Cup).unwrap())
    };
    let (a, ca) = run(7);
    let (b, cb) = run(7);
    assert_eq!(a, b);
    assert_eq!(ca, cb);
    let (_, cc) = run(8);
    assert_ne!(ca.translation, cc.translation);
}

#[test]
fn the_arm_is_stopped_by_a_wall_and_counts_one_collision() {
    // Facing north 0.65 m from the bedroom's east wall: the arm reaches east, into it.
    let mut s = sim_at(
        BasePose::new(4.3, 3.6, std::f64::consts::FRAC_PI_2),
        JointState {
            lift_m: 0.8,
            arm_m: 0.0,
            wrist_yaw_rad: 0.0,
            wrist_pitch_rad: 0.0,
            wrist_roll_rad: 0.0,
            ..JointState::default()
        },
    );
    s.command(&JointCommand::new(5.0).with(Dof::Arm, 0.1))
        .unwrap();
    s.advance_to(5.0).unwrap();
    let st = s.state();
    // Fingertips at x = 4.3 + 0.19 (wrist) + arm + 0.24 (pitch-to-roll + fingers) = 4.95.
    assert!(
        (st.joints.arm_m - 0.22).abs() < 0.01,
        "arm stopped at {}",
        st.joints.arm_m
    );
    assert_eq!(st.collisions, 1);
    assert!(!st.base_blocked);
}
