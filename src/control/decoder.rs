//! The live decoder: per arm, one stride's 128 RMS values → the arm's classifier (the active
//! CNN) → [`StabilityFilter`] → a stable gesture. The Motion Test and live control run the same
//! decoder, so what the clinician checks after training is what drives the robot.

use std::collections::BTreeMap;

use crate::gesture::Gesture;
use crate::learn::GestureClassifier;
use crate::signal::Arm;

use super::stability::{StabilityError, StabilityFilter, StabilityParams};

/// One arm's decision for one stride.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmDecision {
    pub arm: Arm,
    /// The issued gesture (Rest unless the vote agreed).
    pub gesture: Gesture,
    /// The smoothed probability of the issued gesture (of Rest when nothing was issued).
    pub confidence: f32,
    /// Votes for the issued gesture among the last `vote_window` predictions.
    pub votes: usize,
}

/// One arm's classifier and filter.
pub struct ArmDecoder {
    arm: Arm,
    classifier: Box<dyn GestureClassifier>,
    filter: StabilityFilter,
    probs: Vec<f32>,
}

impl ArmDecoder {
    /// A decoder for `arm` with the user's stability parameters.
    pub fn new(
        arm: Arm,
        classifier: Box<dyn GestureClassifier>,
        params: &StabilityParams,
    ) -> Result<ArmDecoder, StabilityError> {
        let n = classifier.classes().len();
        let rest = classifier
            .classes()
            .iter()
            .position(|g| *g == Gesture::Rest)
            .unwrap_or(n);
        Ok(ArmDecoder {
            arm,
            filter: StabilityFilter::new(params, n, rest)?,
            probs: vec![0.0; n],
            classifier,
        })
    }

    pub fn arm(&self) -> Arm {
        self.arm
    }

    pub fn classes(&self) -> &[Gesture] {
        self.classifier.classes()
    }

    /// The filter's smoothed probabilities after the last stride, one per class.
    pub fn smoothed(&self) -> &[f32] {
        self.filter.smoothed()
    }

    /// Decides one stride from the whole stream's RMS values (both sleeves, µV).
    pub fn decide(&mut self, rms_uv: &[f32]) -> ArmDecision {
        let i = match rms_uv.get(self.arm.channels()) {
            Some(heatmap) => {
                self.classifier.probabilities(heatmap, &mut self.probs);
                self.filter.push(&self.probs)
            }
            // a short frame is doubt: the filter sees non-finite input and decides Rest at once
            None => self.filter.push(&[f32::NAN]),
        };
        let gesture = self
            .classifier
            .classes()
            .get(i)
            .copied()
            .unwrap_or(Gesture::Rest);
        let shown = if i < self.probs.len() {
            i
        } else {
            self.filter.rest_index()
        };
        ArmDecision {
            arm: self.arm,
            gesture,
            confidence: self.filter.smoothed().get(shown).copied().unwrap_or(0.0),
            votes: self.filter.votes_for(i),
        }
    }

    /// Forgets the filter's history (a new run, a re-donned sleeve).
    pub fn reset(&mut self) {
        self.filter.reset();
    }
}

/// Both arms' decoders.
pub struct Decoder {
    arms: Vec<ArmDecoder>,
}

/// Why a decoder cannot be built.
#[derive(Debug, thiserror::Error)]
pub enum DecoderError {
    #[error("no classifier for the {arm} arm; train one (`myoteleop train`) or choose another")]
    NoClassifier { arm: &'static str },
    #[error(transparent)]
    Stability(#[from] StabilityError),
}

impl Decoder {
    /// A decoder for each arm in `arms`, taking its classifier from `classifiers`.
    pub fn new(
        arms: impl IntoIterator<Item = Arm>,
        classifiers: &mut BTreeMap<Arm, Box<dyn GestureClassifier>>,
        params: &StabilityParams,
    ) -> Result<Decoder, DecoderError> {
        let mut out = Vec::new();
        for arm in arms {
            let c = classifiers
                .remove(&arm)
                .ok_or(DecoderError::NoClassifier { arm: arm.name() })?;
            out.push(ArmDecoder::new(arm, c, params)?);
        }
        Ok(Decoder { arms: out })
    }

    pub fn arms(&self) -> &[ArmDecoder] {
        &self.arms
    }

    /// Every arm's decision for one stride.
    pub fn decide(&mut self, rms_uv: &[f32]) -> Vec<ArmDecision> {
        self.arms.iter_mut().map(|d| d.decide(rms_uv)).collect()
    }

    pub fn reset(&mut self) {
        self.arms.iter_mut().for_each(ArmDecoder::reset);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::signal::CHANNELS_PER_ARM;

    /// Fixed probabilities whatever the heatmap: the filter alone decides.
    struct Fixed(Vec<Gesture>, Vec<f32>);
    impl GestureClassifier for Fixed {
        fn classes(&self) -> &[Gesture] {
            &self.0
        }
        fn probabilities(&self, _: &[f32], out: &mut [f32]) {
            out.copy_from_slice(&self.1);
        }
    }

    #[test]
    fn a_confident_gesture_is_issued_after_the_vote_and_a_short_frame_is_rest() {
        let mut classifiers: BTreeMap<Arm, Box<dyn GestureClassifier>> = BTreeMap::new();
        classifiers.insert(
            Arm::Left,
            Box::new(Fixed(vec![Gesture::Rest, Gesture::Fist], vec![0.1, 0.9])),
        );
        let mut d = Decoder::new([Arm::Left], &mut classifiers, &StabilityParams::default())
            .expect("decoder");
        let frame = vec![1.0f32; 2 * CHANNELS_PER_ARM];
        let out: Vec<_> = (0..6).map(|_| d.decide(&frame)[0].clone()).collect();
        assert!(out[..5].iter().all(|a| a.gesture == Gesture::Rest));
        assert_eq!(out[5].gesture, Gesture::Fist);
        assert_eq!(out[5].votes, 6);
        assert!((out[5].confidence - 0.9).abs() < 1e-6);
        // a frame without this arm's channels is doubt: Rest at once
        let short = vec![1.0f32; 10];
        assert_eq!(d.decide(&short)[0].gesture, Gesture::Rest);
        assert_eq!(
            d.decide(&frame)[0].gesture,
            Gesture::Rest,
            "warming up again"
        );
    }

    #[test]
    fn a_missing_classifier_is_named() {
        let mut none = BTreeMap::new();
        let e = Decoder::new([Arm::Right], &mut none, &StabilityParams::default())
            .err()
            .expect("error");
        assert!(e.to_string().contains("right"), "{e}");
    }
}
