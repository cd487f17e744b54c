//! Automatic mode switching in a live trial: the SVM's prediction from the end effector's pose
//! and the goal's, through the hysteresis of [`AutoSwitch`], to a mode for the controller.
//!
//! The model is the user's own when they have recorded enough teleoperation demonstrations in
//! live trials (`Store::demonstrations`), else a user-generic model fitted on the simulated
//! demonstrators (both strategies, both tasks) — paper 000's Table III: generic models carry
//! over to a new user better than another user's. Live trials use only the user's own (the
//! runner refuses below [`MIN_OWN_SAMPLES`]): the generic model ping-pongs on this robot. Training data are thinned to at most
//! [`MAX_TRAINING_SAMPLES`] samples so a trial starts within a second.

use nalgebra::Isometry3;

use super::auto::{AutoSwitch, AutoSwitchEvent, AutoSwitchParams};
use super::demo::{Demonstration, ModeClass};
use super::demonstrator::{DEFAULT_RATE_HZ, simulated_set};
use super::features::{features, mode_class, sample_features};
use super::svm::{ModeSwitchModel, ModelError, SvmParams};
use crate::control::Mode;

/// Thinning limit of the training set (samples).
pub const MAX_TRAINING_SAMPLES: usize = 4000;
/// Fewer live samples than this: use the generic model.
pub const MIN_OWN_SAMPLES: usize = 1000;

/// Where the model came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ModelSource {
    /// The user's own live demonstrations (samples).
    Own(usize),
    /// The simulated demonstrators (user-generic).
    Generic(usize),
}

impl std::fmt::Display for ModelSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ModelSource::Own(n) => write!(f, "the user's own demonstrations ({n} samples)"),
            ModelSource::Generic(n) => {
                write!(f, "simulated demonstrators, user-generic ({n} samples)")
            }
        }
    }
}

/// Every `k`-th sample so that at most `max` remain.
fn thinned(demos: &[Demonstration], max: usize) -> (Vec<[f64; 2]>, Vec<ModeClass>) {
    let n: usize = demos.iter().map(|d| d.samples.len()).sum();
    let k = n.div_ceil(max.max(1)).max(1);
    demos
        .iter()
        .flat_map(|d| d.samples.iter())
        .step_by(k)
        .map(|s| (sample_features(s), s.mode))
        .unzip()
}

/// What the switcher asks of the controller this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OnlineStep {
    /// The SVM's class now.
    pub predicted: ModeClass,
    /// Announced: a switch to this class at this time (ms).
    pub pending: Option<(ModeClass, f64)>,
    /// Switch to this mode now.
    pub switch_to: Option<Mode>,
}

/// One trial's automatic switching.
#[derive(Debug, Clone)]
pub struct OnlineSwitcher {
    model: ModeSwitchModel,
    source: ModelSource,
    auto: AutoSwitch,
    /// The translation-type mode the user last had (where a switch to translation goes).
    last_translation: Mode,
}

impl OnlineSwitcher {
    /// From the user's live demonstrations when there are enough, else the generic model.
    pub fn train(own: &[Demonstration], seed: u64) -> Result<Self, ModelError> {
        let own_n: usize = own.iter().map(|d| d.samples.len()).sum();
        let (demos, generic) = if own_n >= MIN_OWN_SAMPLES {
            (own.to_vec(), false)
        } else {
            (simulated_set(seed, 10, DEFAULT_RATE_HZ), true)
        };
        let (x, y) = thinned(&demos, MAX_TRAINING_SAMPLES);
        let model = ModeSwitchModel::fit_points(&x, &y, SvmParams::default())?;
        let source = if generic {
            ModelSource::Generic(x.len())
        } else {
            ModelSource::Own(x.len())
        };
        Ok(Self::with_model(model, source))
    }

    pub fn with_model(model: ModeSwitchModel, source: ModelSource) -> Self {
        OnlineSwitcher {
            model,
            source,
            auto: AutoSwitch::new(AutoSwitchParams::default()),
            last_translation: Mode::ArmDrive,
        }
    }

    pub fn source(&self) -> &ModelSource {
        &self.source
    }

    /// One tick: the end effector and goal poses (world), the user's mode now.
    pub fn update(
        &mut self,
        now_ms: f64,
        ee: &Isometry3<f64>,
        goal: &Isometry3<f64>,
        current: Mode,
    ) -> OnlineStep {
        if mode_class(current) == ModeClass::Translation {
            self.last_translation = current;
        }
        let predicted = self.model.predict(features(ee, goal));
        let ev = self.auto.update(now_ms, predicted, mode_class(current));
        let switch_to = match ev {
            AutoSwitchEvent::Switch(ModeClass::Wrist) => Some(Mode::Wrist),
            AutoSwitchEvent::Switch(ModeClass::Translation) => Some(self.last_translation),
            _ => None,
        };
        OnlineStep {
            predicted,
            pending: self.auto.pending(),
            switch_to,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::autonomy::modeswitch::DemoSource;
    use crate::autonomy::modeswitch::demo::DemoSample;

    /// Demonstrations where the user is in wrist mode exactly when the orientation is more
    /// than 0.5 rad off and within 0.2 m of the goal, translation otherwise.
    fn rule_demos() -> Vec<Demonstration> {
        let mut samples = Vec::new();
        for i in 0..40 {
            for j in 0..40 {
                let d = 0.02 * i as f64;
                let a = 0.05 * j as f64;
                let q = nalgebra::UnitQuaternion::from_euler_angles(a, 0.0, 0.0);
                let mode = if d < 0.2 && a > 0.5 {
                    ModeClass::Wrist
                } else {
                    ModeClass::Translation
                };
                samples.push(DemoSample {
                    t_s: 0.0,
                    ee_position_m: [d, 0.0, 0.0],
                    ee_orientation_wxyz: [q.w, q.i, q.j, q.k],
                    goal_position_m: [0.0; 3],
                    goal_orientation_wxyz: [1.0, 0.0, 0.0, 0.0],
                    mode,
                });
            }
        }
        vec![Demonstration {
            user: "u".into(),
            task: "t".into(),
            index: 0,
            source: DemoSource::Live,
            samples,
        }]
    }

    #[test]
    fn own_demonstrations_train_the_model_and_a_held_prediction_switches_after_notice() {
        let demos = rule_demos();
        let mut s = OnlineSwitcher::train(&demos, 1).unwrap();
        assert_eq!(s.source(), &ModelSource::Own(1600));
        let goal = Isometry3::identity();
        // near the goal, 1 rad off: wrist
        let ee = Isometry3::from_parts(
            nalgebra::Translation3::new(0.05, 0.0, 0.0),
            nalgebra::UnitQuaternion::from_euler_angles(1.0, 0.0, 0.0),
        );
        let p = AutoSwitchParams::default();
        let mut switched_at = None;
        let mut announced_at = None;
        for k in 0..100 {
            let t = k as f64 * 40.0;
            let st = s.update(t, &ee, &goal, Mode::ArmGripper);
            assert_eq!(st.predicted, ModeClass::Wrist);
            if st.pending.is_some() && announced_at.is_none() {
                announced_at = Some(t);
            }
            if let Some(m) = st.switch_to {
                assert_eq!(m, Mode::Wrist);
                switched_at = Some(t);
                break;
            }
        }
        let (a, w) = (announced_at.unwrap(), switched_at.unwrap());
        assert!(
            a >= p.hold_ms && w - a >= p.notice_ms - 40.0,
            "announced {a}, switched {w}"
        );
        // far from the goal the model says translation; back to the last translation mode
        let far = Isometry3::from_parts(
            nalgebra::Translation3::new(0.6, 0.0, 0.0),
            nalgebra::UnitQuaternion::identity(),
        );
        let mut back = None;
        for k in 0..400 {
            let t = w + 40.0 * (k + 1) as f64;
            if let Some(m) = s.update(t, &far, &goal, Mode::Wrist).switch_to {
                back = Some(m);
                break;
            }
        }
        assert_eq!(back, Some(Mode::ArmGripper));
    }

    #[test]
    fn without_own_demonstrations_the_generic_model_is_used() {
        let s = OnlineSwitcher::train(&[], 3).unwrap();
        assert!(
            matches!(s.source(), ModelSource::Generic(n) if *n > 1000 && *n <= MAX_TRAINING_SAMPLES)
        );
    }
}
