//! Confidence-weighted blending, paper 001 eq. (1): `u = u_h + α·u_a`, on base rotation and
//! lift only. Every other DOF (base translation, arm, wrist, gripper: approach and grasp) is
//! the user's command unchanged.

use serde::{Deserialize, Serialize};

use crate::control::MotionSpeeds;
use crate::robot::{Dof, JointCommand};

/// The two DOFs the assist may command.
pub const ASSISTED: [Dof; 2] = [Dof::BaseAngular, Dof::Lift];

/// The confidence → α mapping: α = 0 at or below `zero_at`, 1 at or above `full_at`, linear
/// between. Below `zero_at` the detection is too uncertain to act on; above `full_at` the
/// assist is as strong as the user.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AlphaMap {
    pub zero_at: f64,
    pub full_at: f64,
}

impl Default for AlphaMap {
    fn default() -> Self {
        Self {
            zero_at: 0.5,
            full_at: 0.9,
        }
    }
}

impl AlphaMap {
    /// α ∈ [0, 1] for a detector confidence; non-finite confidence gives 0.
    pub fn alpha(&self, confidence: f64) -> f64 {
        if !confidence.is_finite() {
            return 0.0;
        }
        let span = (self.full_at - self.zero_at).max(1e-9);
        ((confidence - self.zero_at) / span).clamp(0.0, 1.0)
    }
}

/// The assist's own command `u_a` (before α): base angular rate and lift rate.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct AssistCommand {
    pub base_angular_radps: f64,
    pub lift_mps: f64,
}

impl AssistCommand {
    fn get(&self, dof: Dof) -> f64 {
        match dof {
            Dof::BaseAngular => self.base_angular_radps,
            Dof::Lift => self.lift_mps,
            _ => 0.0,
        }
    }
}

/// `u = u_h + α·u_a` on base rotation and lift, each clamped to ±`speeds` (itself within
/// Stretch's limits); every other DOF and `until_s` are `u_h`'s. α outside [0, 1] is clamped,
/// non-finite α or assist values count as 0. A DOF the user left `None` stays `None` when the
/// assist adds nothing to it.
pub fn blend(
    u_h: &JointCommand,
    u_a: &AssistCommand,
    alpha: f64,
    speeds: &MotionSpeeds,
) -> JointCommand {
    let alpha = if alpha.is_finite() {
        alpha.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let mut u = *u_h;
    for dof in ASSISTED {
        let a = u_a.get(dof);
        let add = if a.is_finite() { alpha * a } else { 0.0 };
        if add == 0.0 {
            continue;
        }
        let max = speeds.of(dof).abs().min(dof.limits().max_vel);
        let human = u_h.get(dof).filter(|v| v.is_finite()).unwrap_or(0.0);
        u.velocity[dof.index()] = Some((human + add).clamp(-max, max));
    }
    u
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn alpha_is_a_clamped_ramp() {
        let m = AlphaMap::default();
        assert_eq!(m.alpha(0.3), 0.0);
        assert_eq!(m.alpha(0.5), 0.0);
        assert!((m.alpha(0.7) - 0.5).abs() < 1e-12);
        assert_eq!(m.alpha(0.95), 1.0);
        assert_eq!(m.alpha(f64::NAN), 0.0);
    }

    #[test]
    fn the_user_and_the_assist_add_and_saturate() {
        let s = MotionSpeeds::default();
        let u_h = JointCommand::new(2.0)
            .with(Dof::BaseAngular, 0.4)
            .with(Dof::Arm, 0.08);
        let u_a = AssistCommand {
            base_angular_radps: 0.3,
            lift_mps: -0.05,
        };
        let u = blend(&u_h, &u_a, 0.5, &s);
        // 0.4 + 0.15 saturates at the teleop turning speed 0.4 rad/s.
        assert_eq!(u.get(Dof::BaseAngular), Some(0.4));
        assert!((u.get(Dof::Lift).unwrap() + 0.025).abs() < 1e-12);
        assert_eq!(u.get(Dof::Arm), Some(0.08));
        assert_eq!(u.until_s, 2.0);
        // Opposite intents cancel: the user turning right against an assist turning left.
        let u_h = JointCommand::new(2.0).with(Dof::BaseAngular, -0.2);
        let u = blend(&u_h, &u_a, 1.0, &s);
        assert!((u.get(Dof::BaseAngular).unwrap() - 0.1).abs() < 1e-12);
        // α = 0: the user's command unchanged.
        assert_eq!(blend(&u_h, &u_a, 0.0, &s), u_h);
        assert_eq!(blend(&u_h, &u_a, f64::NAN, &s), u_h);
    }

    proptest! {
        #[test]
        fn approach_and_grasp_are_never_touched(
            v in proptest::collection::vec(proptest::option::of(-1.0f64..1.0), 8),
            w in -3.0f64..3.0, l in -1.0f64..1.0, alpha in -0.5f64..1.5,
        ) {
            let mut u_h = JointCommand::new(1.0);
            for (k, x) in v.iter().enumerate() {
                u_h.velocity[k] = *x;
            }
            let s = MotionSpeeds::default();
            let u = blend(&u_h, &AssistCommand { base_angular_radps: w, lift_mps: l }, alpha, &s);
            for dof in Dof::ALL {
                if !ASSISTED.contains(&dof) {
                    prop_assert_eq!(u.get(dof), u_h.get(dof));
                } else if let Some(x) = u.get(dof) {
                    prop_assert!(x.abs() <= s.of(dof) + 1e-12 || u.get(dof) == u_h.get(dof));
                }
            }
        }
    }
}
