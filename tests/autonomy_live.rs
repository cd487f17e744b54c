//! The shared autonomy as the live runner composes it (`autonomy::SharedAutonomy`), on the real
//! simulation at the control rate (25 Hz): the collision monitor stops a user driving into a
//! wall where plain teleoperation hits it, a pushing task creeps on, the manipulator guard
//! stops the lift above a table, room navigation advances only while the user commands
//! forward, alignment obeys the trial's condition. References are the home's geometry
//! (`robot::home`) and the simulator's own collision count, not the autonomy's output.

use myoteleop::autonomy::assist::{AlignState, NavMap, NavState};
use myoteleop::autonomy::collision::MonitorConfig;
use myoteleop::autonomy::navigate::{OccupancyGrid, RoomGoals, planner_for};
use myoteleop::autonomy::{Condition, SharedAutonomy};
use myoteleop::control::MotionSpeeds;
use myoteleop::robot::home::SIDE_TABLE_TOP_M;
use myoteleop::robot::kinematics::{BASE_X_MAX_M, BasePose, JointState};
use myoteleop::robot::tasks::{Task, TaskId};
use myoteleop::robot::{Dof, JointCommand, Robot, SimConfig, SimRobot};

const TICK_S: f64 = 0.04;

fn assist(condition: Condition, monitor: MonitorConfig) -> SharedAutonomy {
    SharedAutonomy::new(condition, monitor, MotionSpeeds::default(), 1)
}

/// Runs `secs` of control ticks with the user holding `user` (velocities per DOF); with
/// `assist` the command goes through it, without it straight to the robot.
fn hold(
    robot: &mut SimRobot,
    assist: Option<&mut SharedAutonomy>,
    user: &[(Dof, f64)],
    t0_s: f64,
    secs: f64,
) -> f64 {
    let mut a = assist;
    let mut t = t0_s;
    while t < t0_s + secs {
        t += TICK_S;
        let mut u = JointCommand::new(t + 0.1);
        for &(d, v) in user {
            u = u.with(d, v);
        }
        let cmd = match a.as_deref_mut() {
            Some(a) => a.step(t, (!user.is_empty()).then_some(&u), &*robot, true),
            None => (!user.is_empty()).then_some(u),
        };
        if let Some(c) = cmd {
            robot.command(&c).unwrap();
        }
        robot.advance_to(t).unwrap();
    }
    t
}

/// The robot in the empty south-east corner of the bedroom, facing the east wall (inner face
/// at x = 4.95) with 0.4 m between the bumper and the wall.
fn facing_the_wall() -> SimRobot {
    let cfg = SimConfig {
        base: BasePose::new(4.95 - BASE_X_MAX_M - 0.4, 1.0, 0.0),
        ..SimConfig::default()
    };
    SimRobot::with_config(&cfg).unwrap()
}

#[test]
fn the_monitor_stops_a_user_driving_into_a_wall_that_teleoperation_hits() {
    let forward = [(Dof::BaseLinear, 0.15)];
    let mut bare = facing_the_wall();
    hold(&mut bare, None, &forward, 0.0, 6.0);
    assert!(
        bare.state().collisions >= 1,
        "without the monitor the base hits the wall"
    );

    let mut robot = facing_the_wall();
    let mut a = assist(Condition::Teleop, MonitorConfig::default());
    hold(&mut robot, Some(&mut a), &forward, 0.0, 12.0);
    let st = robot.state();
    assert_eq!(st.collisions, 0);
    let gap_m = 4.95 - (st.base.x_m + BASE_X_MAX_M);
    // stopped before the wall, no further than the stop zone (plus braking) from it
    assert!(gap_m > 0.0 && gap_m < 0.1, "gap {gap_m}");
    assert!(st.velocity[Dof::BaseLinear.index()].abs() < 1e-6);
    assert!(a.stats().monitor_interventions >= 1 && a.stats().monitor_stops >= 1);
    // backing away is not limited
    let x = st.base.x_m;
    hold(
        &mut robot,
        Some(&mut a),
        &[(Dof::BaseLinear, -0.15)],
        12.0,
        1.0,
    );
    assert!(robot.state().base.x_m < x - 0.05);
}

#[test]
fn a_pushing_task_opens_the_door_at_creeping_speed() {
    let task = Task::new(TaskId::OpenDoor, 1);
    let mut robot = task.start().unwrap();
    let cfg = MonitorConfig {
        push_creep_mps: Some(0.04),
        ..MonitorConfig::default()
    };
    let mut a = assist(Condition::Teleop, cfg);
    // arm in, lift up as the plan's first step would leave it, then push east
    let mut t = hold(&mut robot, None, &[(Dof::Arm, -0.1)], 0.0, 1.0);
    // the trial ends when the door is open (the creep would push on into the next wall)
    while !task.is_complete(&robot) && t < 40.0 {
        t = hold(&mut robot, Some(&mut a), &[(Dof::BaseLinear, 0.15)], t, 0.2);
    }
    assert!(task.is_complete(&robot), "door pushed to 45° by t = {t} s");
    assert_eq!(robot.state().collisions, 0);
    // without the creep the same push stops short of the door
    let mut robot = task.start().unwrap();
    let mut a = assist(Condition::Teleop, MonitorConfig::default());
    let t = hold(&mut robot, None, &[(Dof::Arm, -0.1)], 0.0, 1.0);
    hold(
        &mut robot,
        Some(&mut a),
        &[(Dof::BaseLinear, 0.15)],
        t,
        40.0,
    );
    assert!(!task.is_complete(&robot));
}

#[test]
fn the_guard_stops_the_lift_above_the_table_that_lowering_hits_without_it() {
    // beside the side table (x 2.6–3.4, y 2.25–2.85) facing east, the arm out over it
    let cfg = SimConfig {
        base: BasePose::new(3.0, 3.25, 0.0),
        joints: JointState {
            lift_m: 0.75,
            arm_m: 0.3,
            wrist_yaw_rad: std::f64::consts::FRAC_PI_2,
            wrist_pitch_rad: 0.0,
            wrist_roll_rad: 0.0,
            ..JointState::default()
        },
        ..SimConfig::default()
    };
    let down = [(Dof::Lift, -0.08)];
    let mut bare = SimRobot::with_config(&cfg).unwrap();
    hold(&mut bare, None, &down, 0.0, 4.0);
    assert!(bare.state().collisions >= 1, "lowering hits the table top");
    let mut robot = SimRobot::with_config(&cfg).unwrap();
    let mut a = assist(Condition::Teleop, MonitorConfig::default());
    hold(&mut robot, Some(&mut a), &down, 0.0, 8.0);
    let st = robot.state();
    assert_eq!(st.collisions, 0);
    // the lift went down and stopped: the grasp line is within a few cm of the table top
    assert!(st.joints.lift_m < 0.7);
    let grasp_z = robot.link_poses().grasp_centre().z;
    assert!(
        grasp_z > SIDE_TABLE_TOP_M && grasp_z < SIDE_TABLE_TOP_M + 0.06,
        "z {grasp_z}"
    );
    assert!(a.stats().reach_interventions >= 1);
}

#[test]
fn room_navigation_advances_only_while_the_user_commands_forward() {
    let mut robot = Task::new(TaskId::EnergyDrinkKitchen, 1).start().unwrap();
    let grid = OccupancyGrid::paper_home();
    let map = NavMap {
        planner: std::sync::Arc::new(planner_for(&grid)),
        rooms: RoomGoals::paper_home(),
    };
    let mut a = assist(Condition::Room, MonitorConfig::default()).with_navigation(map);
    assert!(matches!(
        a.request_room("kitchen", &robot),
        NavState::Following { .. }
    ));
    // resting: nothing moves
    let start = robot.state().base;
    let t = hold(&mut robot, Some(&mut a), &[], 0.0, 3.0);
    let now = robot.state().base;
    assert!((now.x_m - start.x_m).hypot(now.y_m - start.y_m) < 1e-6);
    // forward only: the path is followed to the kitchen, round the door and the walls
    let mut t = t;
    while !matches!(a.nav_state(), NavState::Arrived { .. }) && t < 60.0 {
        t = hold(&mut robot, Some(&mut a), &[(Dof::BaseLinear, 0.15)], t, 1.0);
    }
    let goal = RoomGoals::paper_home().get("kitchen").unwrap().pose();
    let b = robot.state().base;
    assert!(
        matches!(a.nav_state(), NavState::Arrived { .. }),
        "{:?}",
        a.nav_state()
    );
    assert!((b.x_m - goal.x_m).hypot(b.y_m - goal.y_m) < 0.2, "at {b:?}");
    assert_eq!(robot.state().collisions, 0);
    // rooms the map does not know, and navigation off in the trial, are refused
    assert!(matches!(
        a.request_room("attic", &robot),
        NavState::NoPath { .. }
    ));
    let mut off = assist(Condition::Teleop, MonitorConfig::default());
    assert!(matches!(
        off.request_room("kitchen", &robot),
        NavState::NoPath { .. }
    ));
}

#[test]
fn alignment_is_refused_when_the_trial_does_not_align() {
    let robot = Task::new(TaskId::DrinkFromCup, 1).start().unwrap();
    let mut a = assist(Condition::Room, MonitorConfig::default());
    assert!(matches!(
        a.request_align("cup", &robot),
        AlignState::Refused { .. }
    ));
    assert!(
        a.request_align("cup", &robot)
            .describe()
            .contains("off in this trial")
    );
}
