//! The drink-from-cup scene with the robot beside the side table: the start that alignment
//! tests share (the detector sees the cup from there).

use myoteleop::robot::ObjectId;
use myoteleop::robot::kinematics::{BasePose, JointState};
use myoteleop::robot::tasks::{Subgoal, Task, TaskId};

/// The drink-from-cup task of `seed` started where its plan grasps the cup from (east of the
/// side table, facing south, arm over the table), turned by `dheading_rad` and with the lift
/// `dlift_m` above the cup's grasp height; wrist straight out, arm in, gripper open. Returns the
/// task and the plan's grasp base pose (computed by the task's own IK from the cup's true
/// position: an independent reference for the aligned heading).
pub fn beside_the_cup(seed: u64, dheading_rad: f64, dlift_m: f64) -> (Task, BasePose) {
    let mut task = Task::new(TaskId::DrinkFromCup, seed);
    let sim = task.start().unwrap();
    let grasp_base = task
        .plan(&sim)
        .iter()
        .find_map(|g| match g {
            Subgoal::DriveTo(b) if b.tol_m <= 0.01 => {
                Some(BasePose::new(b.x_m, b.y_m, b.heading_rad))
            }
            _ => None,
        })
        .unwrap();
    let cup = sim.object_pose(ObjectId::Cup).unwrap().translation.vector;
    task.setup.base = BasePose::new(
        grasp_base.x_m,
        grasp_base.y_m,
        grasp_base.heading_rad + dheading_rad,
    );
    // By hand: grasp centre 0.07 below the arm axis, which is 0.21 above the lift.
    task.setup.joints = JointState {
        lift_m: cup.z + 0.07 - 0.21 + dlift_m,
        arm_m: 0.0,
        wrist_yaw_rad: 0.0,
        wrist_pitch_rad: 0.0,
        wrist_roll_rad: 0.0,
        gripper_m: 0.09,
        ..JointState::default()
    };
    (task, grasp_base)
}
