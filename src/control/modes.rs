//! Control modes and what each gesture does in each. With few gestures per arm, the robot's
//! degrees of freedom are split into three modes (the paper's Arm+Drive, Arm+Gripper, Wrist);
//! the user cycles through them.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt;

use serde::{Deserialize, Serialize};

use crate::gesture::Gesture;
use crate::robot::Dof;
use crate::signal::Arm;

/// A control mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    ArmDrive,
    ArmGripper,
    Wrist,
}

impl Mode {
    /// In cycling order.
    pub const ALL: [Mode; 3] = [Mode::ArmDrive, Mode::ArmGripper, Mode::Wrist];

    pub fn name(self) -> &'static str {
        match self {
            Mode::ArmDrive => "arm-drive",
            Mode::ArmGripper => "arm-gripper",
            Mode::Wrist => "wrist",
        }
    }

    /// The mode after this one ("next mode").
    pub fn next(self) -> Mode {
        match self {
            Mode::ArmDrive => Mode::ArmGripper,
            Mode::ArmGripper => Mode::Wrist,
            Mode::Wrist => Mode::ArmDrive,
        }
    }
}

impl fmt::Display for Mode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// One joint motion a gesture can command (a direction of one degree of freedom).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Motion {
    BaseForward,
    BaseBackward,
    BaseRotateLeft,
    BaseRotateRight,
    LiftUp,
    LiftDown,
    ArmExtend,
    ArmRetract,
    GripperOpen,
    GripperClose,
    WristYawLeft,
    WristYawRight,
    WristPitchUp,
    WristPitchDown,
    WristRollLeft,
    WristRollRight,
}

impl Motion {
    /// Every motion, in declaration order.
    pub const ALL: [Motion; 16] = [
        Motion::BaseForward,
        Motion::BaseBackward,
        Motion::BaseRotateLeft,
        Motion::BaseRotateRight,
        Motion::LiftUp,
        Motion::LiftDown,
        Motion::ArmExtend,
        Motion::ArmRetract,
        Motion::GripperOpen,
        Motion::GripperClose,
        Motion::WristYawLeft,
        Motion::WristYawRight,
        Motion::WristPitchUp,
        Motion::WristPitchDown,
        Motion::WristRollLeft,
        Motion::WristRollRight,
    ];

    /// The degree of freedom this motion drives and its direction (+1 or −1). Positive is
    /// forward, left (counter-clockwise seen from above), up, out, open; Stretch's joint signs.
    pub fn axis(self) -> (Dof, f64) {
        match self {
            Motion::BaseForward => (Dof::BaseLinear, 1.0),
            Motion::BaseBackward => (Dof::BaseLinear, -1.0),
            Motion::BaseRotateLeft => (Dof::BaseAngular, 1.0),
            Motion::BaseRotateRight => (Dof::BaseAngular, -1.0),
            Motion::LiftUp => (Dof::Lift, 1.0),
            Motion::LiftDown => (Dof::Lift, -1.0),
            Motion::ArmExtend => (Dof::Arm, 1.0),
            Motion::ArmRetract => (Dof::Arm, -1.0),
            Motion::GripperOpen => (Dof::Gripper, 1.0),
            Motion::GripperClose => (Dof::Gripper, -1.0),
            Motion::WristYawLeft => (Dof::WristYaw, 1.0),
            Motion::WristYawRight => (Dof::WristYaw, -1.0),
            Motion::WristPitchUp => (Dof::WristPitch, 1.0),
            Motion::WristPitchDown => (Dof::WristPitch, -1.0),
            Motion::WristRollLeft => (Dof::WristRoll, 1.0),
            Motion::WristRollRight => (Dof::WristRoll, -1.0),
        }
    }

    /// The motion that drives `axis` in direction `sign` (> 0 positive).
    pub fn along(axis: Dof, sign: f64) -> Motion {
        let positive = sign > 0.0;
        Motion::ALL
            .into_iter()
            .find(|m| m.axis().0 == axis && (m.axis().1 > 0.0) == positive)
            .unwrap_or(Motion::BaseForward)
    }

    /// Kebab-case name, as in profiles.
    pub fn name(self) -> &'static str {
        match self {
            Motion::BaseForward => "base-forward",
            Motion::BaseBackward => "base-backward",
            Motion::BaseRotateLeft => "base-rotate-left",
            Motion::BaseRotateRight => "base-rotate-right",
            Motion::LiftUp => "lift-up",
            Motion::LiftDown => "lift-down",
            Motion::ArmExtend => "arm-extend",
            Motion::ArmRetract => "arm-retract",
            Motion::GripperOpen => "gripper-open",
            Motion::GripperClose => "gripper-close",
            Motion::WristYawLeft => "wrist-yaw-left",
            Motion::WristYawRight => "wrist-yaw-right",
            Motion::WristPitchUp => "wrist-pitch-up",
            Motion::WristPitchDown => "wrist-pitch-down",
            Motion::WristRollLeft => "wrist-roll-left",
            Motion::WristRollRight => "wrist-roll-right",
        }
    }
}

impl fmt::Display for Motion {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// "In `mode`, `gesture` on `arm` commands `motion`."
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Binding {
    pub mode: Mode,
    pub arm: Arm,
    pub gesture: Gesture,
    pub motion: Motion,
}

/// Every binding of a user, checked for consistency with their vocabulary.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(transparent)]
pub struct ModeMapping {
    pub bindings: Vec<Binding>,
}

impl ModeMapping {
    /// The motion `gesture` on `arm` commands in `mode`, if any.
    pub fn motion(&self, mode: Mode, arm: Arm, gesture: Gesture) -> Option<Motion> {
        self.bindings
            .iter()
            .find(|b| b.mode == mode && b.arm == arm && b.gesture == gesture)
            .map(|b| b.motion)
    }

    /// The bindings of `mode`, in profile order (what the screen shows for the current mode).
    pub fn of_mode(&self, mode: Mode) -> impl Iterator<Item = &Binding> {
        self.bindings.iter().filter(move |b| b.mode == mode)
    }

    /// Every binding that commands `motion`.
    pub fn bindings_for(&self, motion: Motion) -> impl Iterator<Item = &Binding> {
        self.bindings.iter().filter(move |b| b.motion == motion)
    }

    /// Problems, each as one sentence: rest bound to a motion, a gesture outside the arm's
    /// vocabulary (an arm missing from `vocabulary` has none), or the same gesture bound twice
    /// in one mode.
    pub fn problems(&self, vocabulary: &BTreeMap<Arm, Vec<Gesture>>) -> Vec<String> {
        let mut out = Vec::new();
        let mut seen = BTreeSet::new();
        for b in &self.bindings {
            if b.gesture == Gesture::Rest {
                out.push(format!(
                    "{} mode binds rest on the {} arm to {:?}; rest must stop motion",
                    b.mode,
                    b.arm.name(),
                    b.motion
                ));
            }
            if !vocabulary
                .get(&b.arm)
                .is_some_and(|v| v.contains(&b.gesture))
            {
                out.push(format!(
                    "{} mode binds {} on the {} arm, which is not in that arm's vocabulary",
                    b.mode,
                    b.gesture,
                    b.arm.name()
                ));
            }
            if !seen.insert((b.mode, b.arm.index(), b.gesture)) {
                out.push(format!(
                    "{} mode binds {} on the {} arm twice",
                    b.mode,
                    b.gesture,
                    b.arm.name()
                ));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn modes_cycle_and_bad_bindings_are_named() {
        assert_eq!(Mode::Wrist.next(), Mode::ArmDrive);
        let b = |gesture, motion| Binding {
            mode: Mode::Wrist,
            arm: Arm::Left,
            gesture,
            motion,
        };
        let m = ModeMapping {
            bindings: vec![
                b(Gesture::WristFlexion, Motion::WristPitchDown),
                b(Gesture::WristFlexion, Motion::WristPitchUp),
                b(Gesture::Rest, Motion::LiftUp),
                b(Gesture::Fist, Motion::GripperClose),
            ],
        };
        assert_eq!(
            m.motion(Mode::Wrist, Arm::Left, Gesture::WristFlexion),
            Some(Motion::WristPitchDown)
        );
        let p = m.problems(&BTreeMap::from([(
            Arm::Left,
            vec![Gesture::Rest, Gesture::WristFlexion],
        )]));
        assert_eq!(p.len(), 3, "{p:?}");
        assert!(p.iter().any(|s| s.contains("twice")));
        assert!(p.iter().any(|s| s.contains("rest must stop")));
        assert!(
            p.iter()
                .any(|s| s.contains("fist") && s.contains("vocabulary"))
        );
    }
}
