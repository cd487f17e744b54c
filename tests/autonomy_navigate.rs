//! Gated room navigation on the real simulation: the Energy Drink Kitchen start in the bedroom,
//! a simulated user who keeps commanding forward at 0.15 m/s, the navigator's twist sent to a
//! `SimRobot` at 10 Hz until it reaches the kitchen; and a resting user, who must not move it.

use std::sync::Arc;

use myoteleop::autonomy::navigate::{
    BaseTwist, GateInput, GateParams, GatedNavigator, NavStatus, OccupancyGrid,
    RegulatedPurePursuit, RoomGoals, planner_for,
};
use myoteleop::robot::tasks::{Task, TaskId};
use myoteleop::robot::{Dof, JointCommand, Robot, SimRobot, base_speed_limit_mps};

fn kitchen_navigator() -> GatedNavigator {
    let grid = OccupancyGrid::paper_home();
    let rooms = RoomGoals::paper_home();
    let goal = rooms.get("kitchen").expect("the kitchen goal").pose();
    GatedNavigator::new(
        Arc::new(planner_for(&grid)),
        RegulatedPurePursuit::default(),
        GateParams::default(),
        goal,
    )
}

/// Runs the loop for up to `limit_s` of robot time; returns the robot, the time of arrival and
/// the largest speed commanded.
fn drive(
    user: impl Fn(f64) -> BaseTwist,
    limit_s: f64,
) -> (SimRobot, Option<f64>, f64, GatedNavigator) {
    let mut robot = Task::new(TaskId::EnergyDrinkKitchen, 1).start().unwrap();
    let mut nav = kitchen_navigator();
    let mut arrived = None;
    let mut max_v: f64 = 0.0;
    let mut t = 0.0;
    while t < limit_s {
        let s = robot.state();
        let out = nav.step(&GateInput {
            t_s: t,
            pose: s.base,
            user: user(t),
            wheel_limit_mps: base_speed_limit_mps(s.joints.lift_m, s.joints.arm_m),
        });
        assert_ne!(out.status, NavStatus::NoPath, "{:?}", out.error);
        if out.status == NavStatus::Arrived {
            arrived = Some(t);
            break;
        }
        max_v = max_v.max(out.twist.v_mps.abs());
        robot
            .command(
                &JointCommand::new(t + 0.2)
                    .with(Dof::BaseLinear, out.twist.v_mps)
                    .with(Dof::BaseAngular, out.twist.w_radps),
            )
            .unwrap();
        t += 0.1;
        robot.advance_to(t).unwrap();
    }
    (robot, arrived, max_v, nav)
}

#[test]
fn a_user_commanding_forward_reaches_the_kitchen_without_a_collision() {
    let (robot, arrived, max_v, nav) = drive(|_| BaseTwist::new(0.15, 0.0), 90.0);
    let s = robot.state();
    let t = arrived.unwrap_or_else(|| panic!("not arrived; robot at {:?}", s.base));
    assert_eq!(s.collisions, 0, "collisions on the way");
    eprintln!(
        "arrived after {t:.1} s at {:?}; path {:?}",
        s.base,
        nav.path().map(|p| &p.points)
    );
    let goal = nav.goal();
    assert!(
        (s.base.x_m - goal.x_m).hypot(s.base.y_m - goal.y_m) < 0.15,
        "{:?}",
        s.base
    );
    // About 4 m of path at ≤ 0.3 m/s, with turns: no faster than the cap, well under a minute.
    let len = nav.path().unwrap().length_m();
    assert!(len > 3.5 && len < 5.0, "{len}");
    assert!(t >= (len - 0.1) / 0.3 && t < 60.0, "arrived after {t} s");
    assert!(max_v <= 0.3 + 1e-9, "{max_v}");
}

#[test]
fn a_user_who_turns_away_and_resumes_forward_still_arrives() {
    // Forward 3 s, then turning left alone for 2 s (override: the robot turns in place), then
    // forward with a slight right turn for 2 s (modulate), then plain forward.
    let user = |t: f64| match t {
        t if t < 3.0 => BaseTwist::new(0.15, 0.0),
        t if t < 5.0 => BaseTwist::new(0.0, 0.6),
        t if t < 7.0 => BaseTwist::new(0.15, -0.2),
        _ => BaseTwist::new(0.15, 0.0),
    };
    let (robot, arrived, _, _) = drive(user, 120.0);
    let s = robot.state();
    assert!(arrived.is_some(), "not arrived; robot at {:?}", s.base);
    assert_eq!(s.collisions, 0);
}

#[test]
fn a_resting_user_does_not_move_the_robot() {
    let (robot, arrived, max_v, _) = drive(|_| BaseTwist::ZERO, 10.0);
    let s = robot.state();
    assert!(arrived.is_none());
    assert_eq!(max_v, 0.0);
    assert!(
        (s.base.x_m - 4.3).abs() < 1e-9 && (s.base.y_m - 2.45).abs() < 1e-9,
        "{:?}",
        s.base
    );
}

#[test]
fn the_map_command_saves_nav2_files_and_lists_the_rooms() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("home");
    let o = assert_cmd::Command::cargo_bin("myoteleop")
        .unwrap()
        .args([
            "--db",
            dir.path().join("db").to_str().unwrap(),
            "map",
            "--out",
        ])
        .arg(&out)
        .args(["--format", "json"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["width_cells"], 202);
    assert_eq!(v["height_cells"], 102);
    let rooms = v["rooms"].as_array().unwrap();
    assert!(rooms.iter().all(|r| r["free"] == true));
    assert!(rooms.iter().any(|r| r["name"] == "kitchen"));
    let grid = OccupancyGrid::load_ros(&out.join("map.yaml")).unwrap();
    assert_eq!(grid, OccupancyGrid::paper_home());
    assert_eq!(
        RoomGoals::load(&out.join("rooms.toml")).unwrap(),
        RoomGoals::paper_home()
    );
}
