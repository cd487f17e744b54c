//! Alignment inverse kinematics (nalgebra, closed form on `robot::kinematics`): the base
//! heading that puts a world point on the arm's line and the lift height that puts the grasp
//! centre at the point's height, for the current wrist angles. No base translation, no arm
//! extension: the user approaches (arm) and grasps.
//!
//! Geometry: in the base frame the grasp centre lies at `x = ARM_X + d.x`, `y = MAST_Y −
//! ARM_TUBE − arm + d.y`, `z = ARM_Z0 + lift + d.z`, with `d` the wrist offset
//! (`kinematics::wrist_offset`) for the wrist angles. Turning about the base origin keeps the
//! point's horizontal distance `r`; the point lies on the arm's line when its base-frame
//! coordinates are `(c, −√(r² − c²))` with `c = ARM_X + d.x`, i.e. at heading
//! `atan2(Δy, Δx) − atan2(−√(r² − c²), c)`.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::AlignError;
use crate::robot::kinematics::{
    self, ARM_TUBE_M, ARM_X_M, ARM_Z0_M, BasePose, GRASP_CENTRE_X_M, JointState, MAST_Y_M,
};
use crate::robot::stretch::Dof;

/// The alignment configuration for a target.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AlignConfig {
    /// World heading (rad, in [−π, π)) that puts the target on the arm's line.
    pub heading_rad: f64,
    /// Lift (m) that puts the grasp centre at the target's height.
    pub lift_m: f64,
    /// Arm extension (m) the user will need to reach the target from the aligned pose; may
    /// exceed the arm's range (the heading and lift still help; see [`Self::within_arm_reach`]).
    pub arm_needed_m: f64,
}

impl AlignConfig {
    /// Whether the arm can reach the target once aligned (0 … 0.52 m).
    pub fn within_arm_reach(&self) -> bool {
        let (lo, hi) = Dof::Arm.limits().range.unwrap_or((0.0, 0.0));
        (lo..=hi).contains(&self.arm_needed_m)
    }
}

/// The alignment configuration for `target_world` (m) from the robot's base pose and joints
/// (only the wrist angles matter). Errors: non-finite input, a target closer than the retracted
/// gripper (or inside the circle the arm's line sweeps), a height the lift cannot reach.
pub fn align_config(
    base: &BasePose,
    joints: &JointState,
    target_world: Vector3<f64>,
) -> Result<AlignConfig, AlignError> {
    for (field, v) in [
        ("target.x", target_world.x),
        ("target.y", target_world.y),
        ("target.z", target_world.z),
        ("base.x_m", base.x_m),
        ("base.y_m", base.y_m),
        ("base.heading_rad", base.heading_rad),
        ("wrist_yaw_rad", joints.wrist_yaw_rad),
        ("wrist_pitch_rad", joints.wrist_pitch_rad),
        ("wrist_roll_rad", joints.wrist_roll_rad),
    ] {
        if !v.is_finite() {
            return Err(AlignError::NotFinite { field, value: v });
        }
    }
    let d = kinematics::wrist_offset(
        joints.wrist_yaw_rad,
        joints.wrist_pitch_rad,
        joints.wrist_roll_rad,
        Vector3::new(GRASP_CENTRE_X_M, 0.0, 0.0),
    );
    let c = ARM_X_M + d.x;
    // Distance along −y from the base origin to the retracted grasp centre.
    let h_min = -(MAST_Y_M - ARM_TUBE_M + d.y);
    let r_min = (h_min.max(0.0).powi(2) + c * c).sqrt();
    let dx = target_world.x - base.x_m;
    let dy = target_world.y - base.y_m;
    let r = dx.hypot(dy);
    if r <= r_min || r <= c.abs() + 1e-6 {
        return Err(AlignError::TooClose {
            distance_m: r,
            min_m: r_min.max(c.abs()),
        });
    }
    let h = (r * r - c * c).sqrt();
    let heading_rad = kinematics::wrap_pi(dy.atan2(dx) - (-h).atan2(c));
    let lift_m = target_world.z - d.z - ARM_Z0_M;
    let (lo, hi) = Dof::Lift.limits().range.unwrap_or((0.0, 0.0));
    if !(lo..=hi).contains(&lift_m) {
        return Err(AlignError::LiftOutOfRange {
            lift_m,
            target_z_m: target_world.z,
            min_m: lo,
            max_m: hi,
        });
    }
    Ok(AlignConfig {
        heading_rad,
        lift_m,
        arm_needed_m: h - h_min,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    fn joints(yaw: f64, pitch: f64) -> JointState {
        JointState {
            lift_m: 0.4,
            arm_m: 0.0,
            wrist_yaw_rad: yaw,
            wrist_pitch_rad: pitch,
            wrist_roll_rad: 0.0,
            ..JointState::default()
        }
    }

    #[test]
    fn a_point_straight_ahead_needs_a_quarter_turn_left() {
        // Wrist straight out (d.x = 0): the arm's line is x = 0.01 in the base frame. A point
        // 1 m ahead (east of a base facing east) comes onto it by turning ≈ +90° (the arm's
        // −y then points east), by hand: heading = 0 − atan2(−√(1 − 0.01²), 0.01).
        let base = BasePose::new(0.0, 0.0, 0.0);
        let cfg = align_config(&base, &joints(0.0, 0.0), Vector3::new(1.0, 0.0, 0.7)).unwrap();
        let expected = -(-(1.0f64 - 1e-4).sqrt()).atan2(0.01);
        assert!((cfg.heading_rad - expected).abs() < 1e-12);
        assert!((cfg.heading_rad - FRAC_PI_2).abs() < 0.011);
        // Grasp centre 0.07 below the arm axis, arm axis 0.21 above the lift.
        assert!((cfg.lift_m - (0.7 + 0.07 - 0.21)).abs() < 1e-12);
        // Retracted grasp centre at 0.32 − 0.13 + 0.04 + 0.15 = 0.38 m along −y.
        assert!((cfg.arm_needed_m - ((1.0f64 - 1e-4).sqrt() - 0.38)).abs() < 1e-9);
        assert!(!cfg.within_arm_reach());
    }

    #[test]
    fn the_aligned_pose_puts_the_target_on_the_arm_line_for_any_wrist() {
        // Independent check through forward kinematics: at the aligned heading, with the lift
        // and the needed extension, the grasp centre is on the target.
        for (yaw, pitch) in [(0.0, 0.0), (0.3, -0.4), (0.0, -1.57), (-0.5, 0.3)] {
            for heading in [0.0, 2.0, -2.5] {
                let base = BasePose::new(1.0, 2.0, heading);
                let target = Vector3::new(1.3, 1.4, 0.8);
                let j = joints(yaw, pitch);
                let cfg = align_config(&base, &j, target).unwrap();
                let aligned = BasePose::new(1.0, 2.0, cfg.heading_rad);
                let reach = JointState {
                    lift_m: cfg.lift_m,
                    arm_m: cfg.arm_needed_m,
                    ..j
                };
                let g = kinematics::forward(&aligned, &reach).grasp_centre();
                assert!((g - target).norm() < 1e-9, "{yaw} {pitch} {heading}: {g}");
                // The existing IK agrees: no lateral error left.
                let (lift, arm, lateral) = kinematics::arm_for_point(
                    &aligned,
                    yaw,
                    pitch,
                    0.0,
                    Vector3::new(GRASP_CENTRE_X_M, 0.0, 0.0),
                    target,
                );
                assert!(lateral.abs() < 1e-9 && (lift - cfg.lift_m).abs() < 1e-9);
                assert!((arm - cfg.arm_needed_m).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn unreachable_targets_are_errors() {
        let base = BasePose::new(0.0, 0.0, PI);
        let j = joints(0.0, 0.0);
        assert!(matches!(
            align_config(&base, &j, Vector3::new(0.2, 0.1, 0.7)),
            Err(AlignError::TooClose { .. })
        ));
        assert!(matches!(
            align_config(&base, &j, Vector3::new(1.0, 0.0, 1.6)),
            Err(AlignError::LiftOutOfRange { .. })
        ));
        assert!(matches!(
            align_config(&base, &j, Vector3::new(1.0, 0.0, 0.05)),
            Err(AlignError::LiftOutOfRange { .. })
        ));
        assert!(matches!(
            align_config(&base, &j, Vector3::new(f64::NAN, 0.0, 0.5)),
            Err(AlignError::NotFinite { .. })
        ));
    }
}
