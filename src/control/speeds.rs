//! How fast each motion drives its degree of freedom, and turning a rate-limited command slot
//! into the robot's velocity targets.
//!
//! The defaults are teleoperation speeds for a novice gesture user, well inside Stretch 3's
//! limits (`robot::stretch`): slow enough that a 0.3–0.5 s reaction plus the vote's release
//! (≈ 0.25 s) overshoots by centimetres, not decimetres — base 0.15 m/s (Stretch's teleop ceiling
//! is 0.3 m/s), turning 0.4 rad/s, lift and arm 0.08 m/s, wrist 0.3 rad/s, gripper 0.05 m/s.

use serde::{Deserialize, Serialize};

use crate::robot::{Dof, JointCommand};

use super::controller::CommandSlot;

/// Speed per degree of freedom (m/s or rad/s), indexed by [`Dof::index`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MotionSpeeds {
    pub per_dof: [f64; 8],
}

impl Default for MotionSpeeds {
    fn default() -> Self {
        let mut per_dof = [0.0; 8];
        for (dof, v) in [
            (Dof::BaseLinear, 0.15),
            (Dof::BaseAngular, 0.4),
            (Dof::Lift, 0.08),
            (Dof::Arm, 0.08),
            (Dof::WristYaw, 0.3),
            (Dof::WristPitch, 0.3),
            (Dof::WristRoll, 0.3),
            (Dof::Gripper, 0.05),
        ] {
            per_dof[dof.index()] = v;
        }
        MotionSpeeds { per_dof }
    }
}

impl MotionSpeeds {
    pub fn of(&self, dof: Dof) -> f64 {
        self.per_dof[dof.index()]
    }

    /// The robot command for `slot`: each motion's DOF at its speed in its direction, valid
    /// until the slot ends; DOFs not named decelerate to rest.
    pub fn joint_command(&self, slot: &CommandSlot) -> JointCommand {
        let mut cmd = JointCommand::new(slot.until_ms / 1000.0);
        for (_, motion) in &slot.motions {
            let (dof, sign) = motion.axis();
            cmd = cmd.with(dof, sign * self.of(dof));
        }
        cmd
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::{Mode, Motion};
    use crate::signal::Arm;

    #[test]
    fn a_slot_becomes_signed_targets_valid_until_its_end() {
        let s = MotionSpeeds::default();
        let slot = CommandSlot {
            at_ms: 1000.0,
            until_ms: 1100.0,
            mode: Mode::ArmDrive,
            motions: vec![
                (Arm::Left, Motion::BaseBackward),
                (Arm::Right, Motion::ArmExtend),
            ],
        };
        let c = s.joint_command(&slot);
        assert_eq!(c.until_s, 1.1);
        assert_eq!(c.get(Dof::BaseLinear), Some(-0.15));
        assert_eq!(c.get(Dof::Arm), Some(0.08));
        assert_eq!(c.get(Dof::Lift), None);
        for dof in Dof::ALL {
            assert!(
                s.of(dof) <= dof.limits().max_vel,
                "{dof:?} within Stretch's limit"
            );
        }
    }
}
