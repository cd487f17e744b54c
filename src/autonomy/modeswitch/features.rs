//! The paper's two features (paper 000 §III-A) from the end-effector and goal poses.
//!
//! - `x1` = ‖p_ee − p_goal‖, the Euclidean distance (m) from the grasp centre to the goal.
//! - `x2` = 2·acos(|⟨q_ee, q_goal⟩|), the angle (rad, 0…π) of the rotation that takes the end
//!   effector's orientation to the goal's (the quaternion difference q_ee⁻¹·q_goal has scalar
//!   part ⟨q_ee, q_goal⟩; the absolute value makes q and −q the same orientation).
//!
//! Why the angle and not |⟨q_ee, q_goal⟩| itself: the inner product is cos(θ/2), which is flat
//! near alignment (10° off gives 0.996), so with γ = 10 the RBF kernel could barely tell
//! "aligned" from "10° off" — exactly where users switch between wrist and translation. The
//! angle is linear in the misalignment and has a scale (0…π rad) close to the distance's
//! (0…≈1.5 m), so one γ suits both axes.

use nalgebra::{Isometry3, Quaternion, UnitQuaternion, Vector3};

use super::demo::{DemoSample, ModeClass};
use crate::control::Mode;
use crate::robot::kinematics::LinkPoses;

/// The end effector of paper 000 on the Stretch: the grasp centre, with the gripper frame's
/// orientation (x along the fingers).
pub fn ee_pose(poses: &LinkPoses) -> Isometry3<f64> {
    Isometry3::from_parts(poses.grasp_centre().into(), poses.gripper.rotation)
}

/// A demonstration sample (for recording during live control: `poses` from
/// `robot::kinematics::forward` of the robot's state, the current goal, the user's mode).
pub fn demo_sample(t_s: f64, ee: &Isometry3<f64>, goal: &Isometry3<f64>, mode: Mode) -> DemoSample {
    let p = ee.translation.vector;
    let g = goal.translation.vector;
    DemoSample {
        t_s,
        ee_position_m: [p.x, p.y, p.z],
        ee_orientation_wxyz: wxyz(&ee.rotation),
        goal_position_m: [g.x, g.y, g.z],
        goal_orientation_wxyz: wxyz(&goal.rotation),
        mode: mode_class(mode),
    }
}

/// `[x1, x2]`: distance (m) and rotation angle (rad) from the end effector to the goal.
pub fn features(ee: &Isometry3<f64>, goal: &Isometry3<f64>) -> [f64; 2] {
    let d = (ee.translation.vector - goal.translation.vector).norm();
    [d, rotation_angle_rad(&ee.rotation, &goal.rotation)]
}

/// 2·acos(|⟨q1, q2⟩|) (rad, 0…π): the angle of the rotation between two orientations.
pub fn rotation_angle_rad(q1: &UnitQuaternion<f64>, q2: &UnitQuaternion<f64>) -> f64 {
    let dot = q1.coords.dot(&q2.coords).abs().min(1.0);
    2.0 * dot.acos()
}

/// The features of a recorded sample (its quaternions are renormalised; a zero quaternion is
/// read as the identity rather than producing NaN).
pub fn sample_features(s: &DemoSample) -> [f64; 2] {
    let ee = pose(s.ee_position_m, s.ee_orientation_wxyz);
    let goal = pose(s.goal_position_m, s.goal_orientation_wxyz);
    features(&ee, &goal)
}

/// An isometry from a position and a `[w, x, y, z]` quaternion.
pub fn pose(p: [f64; 3], wxyz: [f64; 4]) -> Isometry3<f64> {
    let q = Quaternion::new(wxyz[0], wxyz[1], wxyz[2], wxyz[3]);
    let r = if q.norm() > 1e-12 {
        UnitQuaternion::from_quaternion(q)
    } else {
        UnitQuaternion::identity()
    };
    Isometry3::from_parts(Vector3::new(p[0], p[1], p[2]).into(), r)
}

/// `[w, x, y, z]` of a rotation (the order `DemoSample` stores).
pub fn wxyz(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.w, q.i, q.j, q.k]
}

/// A control mode's class: Arm+Drive and Arm+Gripper move the position, Wrist the orientation.
pub fn mode_class(m: Mode) -> ModeClass {
    match m {
        Mode::ArmDrive | Mode::ArmGripper => ModeClass::Translation,
        Mode::Wrist => ModeClass::Wrist,
    }
}

impl ModeClass {
    /// The paper's label: 0 translation, 1 wrist.
    pub fn label(self) -> u8 {
        self as u8
    }

    /// The class of a 0/1 label; `None` for anything else.
    pub fn from_label(l: u8) -> Option<ModeClass> {
        match l {
            0 => Some(ModeClass::Translation),
            1 => Some(ModeClass::Wrist),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            ModeClass::Translation => "translation",
            ModeClass::Wrist => "wrist",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn distance_and_angle_of_hand_made_poses() {
        let a = pose([0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]);
        // 90° about z, 3-4-5 offset
        let h = (PI / 4.0).cos();
        let b = pose([3.0, 4.0, 0.0], [h, 0.0, 0.0, h]);
        let [d, ang] = features(&a, &b);
        assert!((d - 5.0).abs() < 1e-12);
        assert!((ang - PI / 2.0).abs() < 1e-12);
        // q and −q are one orientation
        let c = pose([3.0, 4.0, 0.0], [-h, 0.0, 0.0, -h]);
        assert!((features(&a, &c)[1] - PI / 2.0).abs() < 1e-12);
        // a half turn is the largest angle
        let e = pose([0.0; 3], [0.0, 1.0, 0.0, 0.0]);
        assert!((features(&a, &e)[1] - PI).abs() < 1e-9);
        assert_eq!(features(&a, &a), [0.0, 0.0]);
        // a zero quaternion does not give NaN
        let z = pose([0.0; 3], [0.0; 4]);
        assert!(features(&a, &z).iter().all(|v| v.is_finite()));
    }

    #[test]
    fn a_recorded_sample_gives_the_poses_features() {
        use crate::robot::kinematics::{BasePose, JointState, forward};
        let poses = forward(&BasePose::new(1.0, 2.0, 0.3), &JointState::default());
        let ee = ee_pose(&poses);
        assert!((ee.translation.vector - poses.grasp_centre()).norm() < 1e-12);
        let goal = pose([1.5, 2.0, 0.8], [0.0, 0.0, 1.0, 0.0]);
        let s = demo_sample(2.5, &ee, &goal, Mode::ArmGripper);
        assert_eq!(s.mode, ModeClass::Translation);
        let (a, b) = (sample_features(&s), features(&ee, &goal));
        assert!((a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-9);
    }

    #[test]
    fn modes_map_to_the_papers_classes() {
        assert_eq!(mode_class(Mode::ArmDrive), ModeClass::Translation);
        assert_eq!(mode_class(Mode::ArmGripper), ModeClass::Translation);
        assert_eq!(mode_class(Mode::Wrist), ModeClass::Wrist);
        assert_eq!(ModeClass::from_label(1), Some(ModeClass::Wrist));
        assert_eq!(ModeClass::from_label(2), None);
        assert_eq!(ModeClass::Wrist.label(), 1);
    }
}
