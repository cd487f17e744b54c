//! Hello Robot Stretch 3: joint ranges, speed and acceleration limits, and the base speed rule.
//!
//! Sources (all from Hello Robot's `stretch_body`, file `robot_params_SE3.py` and
//! `robot_params_SE3_eoa.py`, the Stretch 3 nominal parameters):
//! - ranges: lift `range_m [0.0, 1.10]`, arm `range_m [0.0, 0.52]`, gripper
//!   `open_aperture_m 0.09`; wrist yaw −1.75…4.0 rad, pitch −1.57…0.56, roll ±3.14 (Stretch 3
//!   hardware guide, as given in the issue);
//! - base `wheel_separation_m 0.3153`, `motion.max {vel_m 0.3, accel_m 0.3}`;
//! - lift `motion.max {vel_m 0.15, accel_m 0.3}`; arm `motion.max {vel_m 0.4, accel_m 0.4}`;
//! - wrist yaw `motion.max {vel 6.0, accel 10}` limited here to its `trajectory_max
//!   {vel_r 3.0, accel_r 3.0}`; pitch `max {vel 3.0, accel 10.0}`; roll `max {vel 4.5, accel 12}`;
//! - `base.sentry_max_velocity {limit_vel_m 0.1, limit_accel_m 0.15, max_lift_height_m 0.3,
//!   max_arm_extension_m 0.03}`: the base is slowed when the lift is high or the arm is out.
//!
//! The gripper's limits are in Dynamixel units in `stretch_body`; 0.1 m/s aperture rate and
//! 0.5 m/s² are our estimate (a full close in about a second, as on the robot).

use serde::{Deserialize, Serialize};

/// One degree of freedom the robot can be commanded in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Dof {
    BaseLinear,
    BaseAngular,
    Lift,
    Arm,
    WristYaw,
    WristPitch,
    WristRoll,
    Gripper,
}

impl Dof {
    pub const ALL: [Dof; 8] = [
        Dof::BaseLinear,
        Dof::BaseAngular,
        Dof::Lift,
        Dof::Arm,
        Dof::WristYaw,
        Dof::WristPitch,
        Dof::WristRoll,
        Dof::Gripper,
    ];

    /// Index into per-DOF arrays (`[f64; 8]`), in the order of [`Dof::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }

    pub fn name(self) -> &'static str {
        match self {
            Dof::BaseLinear => "base-linear",
            Dof::BaseAngular => "base-angular",
            Dof::Lift => "lift",
            Dof::Arm => "arm",
            Dof::WristYaw => "wrist-yaw",
            Dof::WristPitch => "wrist-pitch",
            Dof::WristRoll => "wrist-roll",
            Dof::Gripper => "gripper",
        }
    }

    /// The limits of this DOF on Stretch 3.
    pub fn limits(self) -> &'static JointLimits {
        &LIMITS[self.index()]
    }
}

/// Range (position DOFs only), speed, acceleration and emergency deceleration of one DOF.
/// Units: m, m/s, m/s² for prismatic DOFs and the base's linear motion; rad, rad/s, rad/s²
/// for revolute ones and the base's rotation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    /// `None` for the base (unbounded position).
    pub range: Option<(f64, f64)>,
    pub max_vel: f64,
    pub max_accel: f64,
    /// Deceleration after `stop()`: the steppers' and Dynamixels' fastest (`max` profile's
    /// acceleration doubled, our choice: a run-stop on Stretch cuts motion about that fast).
    pub emergency_decel: f64,
}

/// Base wheel separation (m).
pub const WHEEL_SEPARATION_M: f64 = 0.3153;
/// Teleoperation top speed of each wheel and of the base's translation (m/s).
pub const BASE_MAX_MPS: f64 = 0.3;
/// Base translation acceleration limit (m/s²).
pub const BASE_MAX_ACCEL_MPS2: f64 = 0.3;
/// The base's speed cap when the lift is high or the arm is out (`sentry_max_velocity`).
pub const BASE_CAPPED_MPS: f64 = 0.1;
/// The base's acceleration cap in the same condition (m/s²).
pub const BASE_CAPPED_ACCEL_MPS2: f64 = 0.15;
/// Lift height above which the base is capped (m).
pub const CAP_LIFT_ABOVE_M: f64 = 0.3;
/// Arm extension above which the base is capped (m). `stretch_body` uses 0.03 m: any real
/// extension counts.
pub const CAP_ARM_ABOVE_M: f64 = 0.03;

const HALF_SEP: f64 = WHEEL_SEPARATION_M / 2.0;

/// Per-DOF limits, indexed by [`Dof::index`]. The base's angular limits follow from the wheel
/// speed limit: ω = v_wheel / (separation / 2). Roll's ±3.14 is the published range, not π.
#[allow(clippy::approx_constant)]
pub const LIMITS: [JointLimits; 8] = [
    JointLimits {
        range: None,
        max_vel: BASE_MAX_MPS,
        max_accel: BASE_MAX_ACCEL_MPS2,
        emergency_decel: 0.6,
    },
    JointLimits {
        range: None,
        max_vel: BASE_MAX_MPS / HALF_SEP,
        max_accel: BASE_MAX_ACCEL_MPS2 / HALF_SEP,
        emergency_decel: 0.6 / HALF_SEP,
    },
    JointLimits {
        range: Some((0.0, 1.10)),
        max_vel: 0.15,
        max_accel: 0.3,
        emergency_decel: 0.6,
    },
    JointLimits {
        range: Some((0.0, 0.52)),
        max_vel: 0.4,
        max_accel: 0.4,
        emergency_decel: 0.8,
    },
    JointLimits {
        range: Some((-1.75, 4.0)),
        max_vel: 3.0,
        max_accel: 3.0,
        emergency_decel: 6.0,
    },
    JointLimits {
        range: Some((-1.57, 0.56)),
        max_vel: 3.0,
        max_accel: 10.0,
        emergency_decel: 20.0,
    },
    JointLimits {
        range: Some((-3.14, 3.14)),
        max_vel: 4.5,
        max_accel: 12.0,
        emergency_decel: 24.0,
    },
    JointLimits {
        range: Some((0.0, 0.09)),
        max_vel: 0.1,
        max_accel: 0.5,
        emergency_decel: 1.0,
    },
];

/// Stretch's own rule (`stretch_body` `base.sentry_max_velocity`): with the lift above 0.3 m or
/// the arm extended beyond 0.03 m, the base (each wheel) is capped at 0.1 m/s and 0.15 m/s².
/// `stretch_body` also caps when the wrist yaw is below 2.54 rad (not stowed); we leave that
/// condition out, as the issue states the rule without it.
pub fn base_speed_capped(lift_m: f64, arm_m: f64) -> bool {
    lift_m > CAP_LIFT_ABOVE_M || arm_m > CAP_ARM_ABOVE_M
}

/// The base's wheel-speed limit (m/s) for this lift height and arm extension.
pub fn base_speed_limit_mps(lift_m: f64, arm_m: f64) -> f64 {
    if base_speed_capped(lift_m, arm_m) {
        BASE_CAPPED_MPS
    } else {
        BASE_MAX_MPS
    }
}

/// The base's wheel acceleration limit (m/s²) for this lift height and arm extension.
pub fn base_accel_limit_mps2(lift_m: f64, arm_m: f64) -> f64 {
    if base_speed_capped(lift_m, arm_m) {
        BASE_CAPPED_ACCEL_MPS2
    } else {
        BASE_MAX_ACCEL_MPS2
    }
}

/// Scales a base twist so that neither wheel exceeds `wheel_limit_mps`
/// (wheel speeds are v ± ω·separation/2). Keeps the direction of the twist.
pub fn limit_base_twist(v_mps: f64, w_radps: f64, wheel_limit_mps: f64) -> (f64, f64) {
    let wheel = v_mps.abs() + w_radps.abs() * HALF_SEP;
    if wheel <= wheel_limit_mps || wheel == 0.0 {
        (v_mps, w_radps)
    } else {
        let k = wheel_limit_mps / wheel;
        (v_mps * k, w_radps * k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cap_rule_follows_stretch_body() {
        assert!(!base_speed_capped(0.3, 0.03));
        assert!(base_speed_capped(0.31, 0.0));
        assert!(base_speed_capped(0.0, 0.05));
        assert_eq!(base_speed_limit_mps(0.2, 0.0), 0.3);
        assert_eq!(base_speed_limit_mps(0.9, 0.0), 0.1);
    }

    #[test]
    fn twist_limited_per_wheel() {
        let (v, w) = limit_base_twist(0.3, 1.0, 0.3);
        assert!((v.abs() + w.abs() * HALF_SEP - 0.3).abs() < 1e-12);
        assert!((w / v - 1.0 / 0.3).abs() < 1e-9);
        assert_eq!(limit_base_twist(0.05, 0.0, 0.1), (0.05, 0.0));
    }
}
