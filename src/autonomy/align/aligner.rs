//! The alignment assist: a target (world point and the detector's confidence), α from that
//! confidence, and each control tick `u_a` — saturated proportional commands on base rotation
//! and lift towards the alignment configuration, recomputed from the robot's state (the user
//! may drive, turn or change the wrist meanwhile).

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::AlignError;
use super::blend::{AlphaMap, AssistCommand, blend};
use super::detector::Detection;
use super::ik::{AlignConfig, align_config};
use crate::control::MotionSpeeds;
use crate::robot::home::ObjectId;
use crate::robot::kinematics::wrap_pi;
use crate::robot::{JointCommand, RobotState};

/// Gains, saturation, tolerances and the α mapping of the assist.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AlignParams {
    /// Turning rate per radian of heading error (1/s).
    pub heading_gain_per_s: f64,
    /// Lift rate per metre of height error (1/s).
    pub lift_gain_per_s: f64,
    /// Saturation of `u_a` (the teleoperation speeds of `MotionSpeeds::default()`).
    pub max_base_angular_radps: f64,
    pub max_lift_mps: f64,
    /// Within these the DOF counts as aligned (`done`).
    pub heading_tol_rad: f64,
    pub lift_tol_m: f64,
    /// The assist commands nothing on a DOF within this fraction of its tolerance: it settles
    /// well inside the tolerance, and leaves small disturbances alone.
    pub deadband_fraction: f64,
    pub alpha: AlphaMap,
}

impl Default for AlignParams {
    fn default() -> Self {
        Self {
            heading_gain_per_s: 1.5,
            lift_gain_per_s: 2.0,
            max_base_angular_radps: 0.4,
            max_lift_mps: 0.08,
            heading_tol_rad: 2f64.to_radians(),
            lift_tol_m: 0.01,
            deadband_fraction: 0.5,
            alpha: AlphaMap::default(),
        }
    }
}

/// One tick of the assist: its command and how far from aligned the robot is.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AssistStep {
    /// `u_a` before α (zero on a DOF within its deadband).
    pub u_a: AssistCommand,
    /// The alignment configuration for the robot's state now.
    pub config: AlignConfig,
    /// Target heading minus heading (rad, wrapped) and target lift minus lift (m).
    pub heading_error_rad: f64,
    pub lift_error_m: f64,
    /// Both DOFs within tolerance.
    pub done: bool,
}

/// The alignment assist for one named target.
#[derive(Clone, Debug, PartialEq)]
pub struct Aligner {
    label: String,
    object: Option<ObjectId>,
    target_world: Vector3<f64>,
    confidence: f64,
    alpha: f64,
    params: AlignParams,
    initial: AlignConfig,
}

fn p_control(error: f64, gain: f64, max: f64, tol: f64) -> f64 {
    if error.abs() <= tol {
        0.0
    } else {
        (gain * error).clamp(-max, max)
    }
}

impl Aligner {
    /// An assist towards `target_world` (m) detected with `confidence`; fails when the target
    /// cannot be aligned to from the robot's state now (see [`align_config`]).
    pub fn new(
        label: &str,
        target_world: Vector3<f64>,
        confidence: f64,
        state: &RobotState,
        params: AlignParams,
    ) -> Result<Self, AlignError> {
        if !confidence.is_finite() {
            return Err(AlignError::NotFinite {
                field: "confidence",
                value: confidence,
            });
        }
        let initial = align_config(&state.base, &state.joints, target_world)?;
        Ok(Self {
            label: label.to_string(),
            object: None,
            target_world,
            confidence,
            alpha: params.alpha.alpha(confidence),
            params,
            initial,
        })
    }

    /// An assist towards a detection's centroid, α from its confidence.
    pub fn from_detection(
        det: &Detection,
        state: &RobotState,
        params: AlignParams,
    ) -> Result<Self, AlignError> {
        let mut a = Self::new(
            &det.label,
            det.centroid_world,
            det.confidence,
            state,
            params,
        )?;
        a.object = Some(det.object);
        Ok(a)
    }

    pub fn label(&self) -> &str {
        &self.label
    }

    /// The object the detection really was (evaluation only; `None` when built from a point).
    pub fn object(&self) -> Option<ObjectId> {
        self.object
    }

    pub fn target_world(&self) -> Vector3<f64> {
        self.target_world
    }

    pub fn confidence(&self) -> f64 {
        self.confidence
    }

    /// The blending weight α ∈ [0, 1].
    pub fn alpha(&self) -> f64 {
        self.alpha
    }

    /// The alignment configuration when the assist was created.
    pub fn initial_config(&self) -> &AlignConfig {
        &self.initial
    }

    /// `u_a` for the robot's state now: the configuration is recomputed (≤ µs), so the user's
    /// driving or wrist changes are followed. Errors when the target became unalignable.
    pub fn assist(&self, state: &RobotState) -> Result<AssistStep, AlignError> {
        let config = align_config(&state.base, &state.joints, self.target_world)?;
        let p = &self.params;
        let heading_error_rad = wrap_pi(config.heading_rad - state.base.heading_rad);
        let lift_error_m = config.lift_m - state.joints.lift_m;
        let u_a = AssistCommand {
            base_angular_radps: p_control(
                heading_error_rad,
                p.heading_gain_per_s,
                p.max_base_angular_radps,
                p.heading_tol_rad * p.deadband_fraction,
            ),
            lift_mps: p_control(
                lift_error_m,
                p.lift_gain_per_s,
                p.max_lift_mps,
                p.lift_tol_m * p.deadband_fraction,
            ),
        };
        Ok(AssistStep {
            u_a,
            config,
            heading_error_rad,
            lift_error_m,
            done: heading_error_rad.abs() <= p.heading_tol_rad
                && lift_error_m.abs() <= p.lift_tol_m,
        })
    }

    /// One control tick: `u = u_h + α·u_a` (see [`blend`]) and the assist's step.
    pub fn command(
        &self,
        u_h: &JointCommand,
        state: &RobotState,
        speeds: &MotionSpeeds,
    ) -> Result<(JointCommand, AssistStep), AlignError> {
        let step = self.assist(state)?;
        Ok((blend(u_h, &step.u_a, self.alpha, speeds), step))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::{Robot, SimRobot};

    #[test]
    fn commands_point_towards_the_configuration_and_stop_within_tolerance() {
        let sim = SimRobot::new(0);
        let mut state = sim.state();
        state.joints.wrist_yaw_rad = 0.0;
        state.joints.wrist_pitch_rad = 0.0;
        // A point 0.7 m to the robot's left-front, 0.8 m high.
        let b = state.base;
        let target = b.to_world(Vector3::new(0.5, 0.5, 0.8));
        let a = Aligner::new("cup", target, 0.8, &state, AlignParams::default()).unwrap();
        assert!((a.alpha() - 0.75).abs() < 1e-12);
        let s = a.assist(&state).unwrap();
        // The arm (−y) must swing round to the front-left: a turn left beyond 90°, saturated.
        assert!(s.heading_error_rad > std::f64::consts::FRAC_PI_2);
        assert_eq!(s.u_a.base_angular_radps, 0.4);
        // Grasp centre height 0.3 + 0.21 − 0.07 = 0.44 now, target 0.8: lift up, saturated.
        assert!((s.lift_error_m - 0.36).abs() < 1e-9);
        assert_eq!(s.u_a.lift_mps, 0.08);
        assert!(!s.done);
        // At the configuration: nothing to do.
        state.base.heading_rad = s.config.heading_rad + 0.01;
        state.joints.lift_m = s.config.lift_m - 0.004;
        let s = a.assist(&state).unwrap();
        assert!(s.done && s.u_a == AssistCommand::default());
        // Done (within 2° and 1 cm) but outside the deadband (half of those): still settling.
        state.base.heading_rad = s.config.heading_rad - 0.03;
        let s = a.assist(&state).unwrap();
        assert!(s.done && (s.u_a.base_angular_radps - 0.045).abs() < 1e-9);
        assert!(Aligner::new("cup", target, f64::NAN, &state, AlignParams::default()).is_err());
    }
}
