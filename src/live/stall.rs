//! "No progress": the user keeps commanding motion and the robot does not move. Something
//! holds it — the LiDAR monitor's stop zone, the manipulator's guard, a contact, a joint at its
//! limit — and the user may not see which from the wheelchair. The clinician gets a cue on the
//! live screen and a line in the log, and can stop, reposition or help.
//!
//! Only commanded time counts (the user resting is not a stall), and only motion of the base
//! and the manipulator's joints counts as progress: a gripper closing on an object stops by
//! design, so gripper commands are left out.

use crate::robot::kinematics::{BasePose, JointState, wrap_pi};
use crate::robot::{Dof, JointCommand, RobotState};

/// Commanded time without progress after which the clinician is told, s.
pub const STALL_CUE_S: f64 = 15.0;
/// Motion of a prismatic joint or of the base that counts as progress, m.
pub const PROGRESS_M: f64 = 0.01;
/// Rotation of the base or a wrist joint that counts as progress, rad (about 1.1°).
pub const PROGRESS_RAD: f64 = 0.02;

/// Watches commands against motion.
#[derive(Debug, Clone, Default)]
pub struct StallWatch {
    /// Where the robot was when it last made progress.
    anchor: Option<(BasePose, JointState)>,
    /// Commanded time since then, ms.
    commanded_ms: f64,
    last_ms: Option<f64>,
}

impl StallWatch {
    /// The robot's state at `now_ms` under the user's `command` (still in its slot, or `None`
    /// while the user rests). Returns the commanded time without progress, s.
    pub fn observe(&mut self, now_ms: f64, command: Option<&JointCommand>, st: &RobotState) -> f64 {
        let dt_ms = self.last_ms.map_or(0.0, |t| (now_ms - t).max(0.0));
        self.last_ms = Some(now_ms);
        let moved = self
            .anchor
            .as_ref()
            .is_none_or(|(b, j)| progressed(b, j, &st.base, &st.joints));
        if moved {
            self.anchor = Some((st.base, st.joints));
            self.commanded_ms = 0.0;
        } else if command.is_some_and(commands_motion) {
            self.commanded_ms += dt_ms;
        }
        self.commanded_ms / 1000.0
    }

    /// Whether the clinician should be told.
    pub fn stalled(&self) -> bool {
        self.commanded_ms / 1000.0 >= STALL_CUE_S
    }
}

/// What the robot itself reports holding it under `command`: a commanded joint at the end of its
/// range in the commanded direction (`lift at its upper limit`), or a contact blocking the base
/// or the manipulator. (The safety layers' holds — the LiDAR monitor, the manipulator's guard —
/// are theirs to name.)
pub fn robot_holds(command: &JointCommand, st: &RobotState) -> Vec<String> {
    let j = &st.joints;
    let mut out = Vec::new();
    for (dof, at) in [
        (Dof::Lift, j.lift_m),
        (Dof::Arm, j.arm_m),
        (Dof::WristYaw, j.wrist_yaw_rad),
        (Dof::WristPitch, j.wrist_pitch_rad),
        (Dof::WristRoll, j.wrist_roll_rad),
    ] {
        let (Some(v), Some((lo, hi))) = (command.get(dof), dof.limits().range) else {
            continue;
        };
        // within a thousandth of the range of its end
        let eps = (hi - lo) * 1e-3;
        if v > 0.0 && at >= hi - eps {
            out.push(format!("{} at its upper limit", dof.name()));
        } else if v < 0.0 && at <= lo + eps {
            out.push(format!("{} at its lower limit", dof.name()));
        }
    }
    if st.base_blocked {
        out.push("the base blocked by a contact".into());
    }
    if st.arm_blocked {
        out.push("the manipulator blocked by a contact".into());
    }
    out
}

/// A command that asks any DOF but the gripper to move.
fn commands_motion(c: &JointCommand) -> bool {
    Dof::ALL
        .into_iter()
        .filter(|&d| d != Dof::Gripper)
        .any(|d| c.get(d).is_some_and(|v| v != 0.0))
}

fn progressed(b0: &BasePose, j0: &JointState, b: &BasePose, j: &JointState) -> bool {
    let turned = wrap_pi(b.heading_rad - b0.heading_rad).abs() >= PROGRESS_RAD;
    (b.x_m - b0.x_m).hypot(b.y_m - b0.y_m) >= PROGRESS_M
        || turned
        || (j.lift_m - j0.lift_m).abs() >= PROGRESS_M
        || (j.arm_m - j0.arm_m).abs() >= PROGRESS_M
        || [
            (j.wrist_yaw_rad, j0.wrist_yaw_rad),
            (j.wrist_pitch_rad, j0.wrist_pitch_rad),
            (j.wrist_roll_rad, j0.wrist_roll_rad),
        ]
        .iter()
        .any(|(a, b)| (a - b).abs() >= PROGRESS_RAD)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state() -> RobotState {
        RobotState {
            time_s: 0.0,
            base: BasePose::new(1.0, 2.0, 0.5),
            joints: JointState::default(),
            velocity: [0.0; 8],
            held: None,
            collisions: 0,
            user_contacts: 0,
            base_capped: false,
            base_blocked: false,
            arm_blocked: false,
            stopped: false,
        }
    }

    fn forward() -> JointCommand {
        JointCommand::new(1e9).with(Dof::BaseLinear, 0.1)
    }

    #[test]
    fn commanded_time_without_motion_adds_up_and_rest_does_not() {
        let mut w = StallWatch::default();
        let st = state();
        let mut t = 0.0;
        // 10 s commanded, 30 s resting, 6 s commanded: 16 s without progress, over the cue
        for (secs, cmd) in [
            (10.0, Some(forward())),
            (30.0, None),
            (6.0, Some(forward())),
        ] {
            let end = t + secs * 1000.0;
            while t < end {
                t += 10.0;
                w.observe(t, cmd.as_ref(), &st);
            }
        }
        let held = w.observe(t, None, &st);
        assert!((held - 16.0).abs() < 0.05, "{held}");
        assert!(w.stalled());
    }

    #[test]
    fn a_centimetre_or_a_degree_of_motion_is_progress_and_the_gripper_is_not() {
        let moves: [fn(&mut RobotState); 4] = [
            |s| s.base.x_m += 0.011,
            |s| s.base.heading_rad -= 0.021,
            |s| s.joints.lift_m += 0.011,
            |s| s.joints.wrist_roll_rad += 0.021,
        ];
        for m in moves {
            let mut w = StallWatch::default();
            let mut st = state();
            w.observe(0.0, Some(&forward()), &st);
            assert!(w.observe(14_000.0, Some(&forward()), &st) > 13.9);
            m(&mut st);
            assert_eq!(w.observe(14_010.0, Some(&forward()), &st), 0.0);
            assert!(!w.stalled());
        }
        // less than that is not progress
        let mut w = StallWatch::default();
        let mut st = state();
        w.observe(0.0, Some(&forward()), &st);
        st.base.x_m += 0.009;
        st.joints.arm_m += 0.009;
        assert!(w.observe(20_000.0, Some(&forward()), &st) >= STALL_CUE_S);
        // a gripper command alone, e.g. squeezing a held cup, is not a stall
        let mut w = StallWatch::default();
        let squeeze = JointCommand::new(1e9).with(Dof::Gripper, -0.05);
        w.observe(0.0, Some(&squeeze), &st);
        assert_eq!(w.observe(60_000.0, Some(&squeeze), &st), 0.0);
    }

    #[test]
    fn a_joint_at_the_end_of_its_range_and_a_blocking_contact_are_named() {
        let mut st = state();
        let (lo, hi) = Dof::Lift.limits().range.expect("the lift has a range");
        st.joints.lift_m = hi;
        let up = JointCommand::new(1e9).with(Dof::Lift, 0.05);
        assert_eq!(robot_holds(&up, &st), ["lift at its upper limit"]);
        // down from the top is free
        let down = JointCommand::new(1e9).with(Dof::Lift, -0.05);
        assert!(robot_holds(&down, &st).is_empty());
        st.joints.lift_m = lo;
        assert_eq!(robot_holds(&down, &st), ["lift at its lower limit"]);
        st.joints.lift_m = 0.5 * (lo + hi);
        st.base_blocked = true;
        assert_eq!(
            robot_holds(&forward(), &st),
            ["the base blocked by a contact"]
        );
    }
}
