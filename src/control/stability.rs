//! Online-stability parameters of the decoder (paper §4.1): smooth, gate and vote on the CNN's
//! output so that a transient misclassification never moves the robot.

use serde::{Deserialize, Serialize};

/// How decisions are stabilised. Defaults are the paper's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StabilityParams {
    /// Weight of the newest probabilities in the exponential moving average.
    pub ema_alpha: f64,
    /// Below this smoothed probability the decision is Rest.
    pub confidence_gate: f64,
    /// Predictions in the majority vote.
    pub vote_window: usize,
    /// Votes a gesture needs to be issued; otherwise Rest.
    pub vote_min_agree: usize,
    /// Most robot commands per second.
    pub command_rate_hz: f64,
    /// With no decision for this long, all motion stops.
    pub decision_timeout_ms: f64,
    /// Holding wrist extension on both hands this long switches to the next mode.
    pub mode_switch_hold_ms: f64,
}

impl Default for StabilityParams {
    fn default() -> Self {
        StabilityParams {
            ema_alpha: 0.5,
            confidence_gate: 0.75,
            vote_window: 11,
            vote_min_agree: 6,
            command_rate_hz: 10.0,
            decision_timeout_ms: 120.0,
            mode_switch_hold_ms: 200.0,
        }
    }
}

impl StabilityParams {
    /// Out-of-range values, as `(field, value, what is wrong)`.
    pub fn problems(&self) -> Vec<(&'static str, String, &'static str)> {
        let mut p = Vec::new();
        if !(self.ema_alpha > 0.0 && self.ema_alpha <= 1.0) {
            p.push(("ema_alpha", self.ema_alpha.to_string(), "must be in (0, 1]"));
        }
        if !(self.confidence_gate >= 0.0 && self.confidence_gate < 1.0) {
            p.push((
                "confidence_gate",
                self.confidence_gate.to_string(),
                "must be in [0, 1)",
            ));
        }
        if self.vote_window == 0 {
            p.push(("vote_window", "0".into(), "must be at least 1"));
        }
        if self.vote_min_agree == 0 || self.vote_min_agree > self.vote_window {
            p.push((
                "vote_min_agree",
                self.vote_min_agree.to_string(),
                "must be between 1 and vote_window",
            ));
        }
        if !(self.command_rate_hz > 0.0 && self.command_rate_hz <= 100.0) {
            p.push((
                "command_rate_hz",
                self.command_rate_hz.to_string(),
                "must be in (0, 100]",
            ));
        }
        if !(self.decision_timeout_ms > 0.0 && self.decision_timeout_ms <= 1000.0) {
            p.push((
                "decision_timeout_ms",
                self.decision_timeout_ms.to_string(),
                "must be in (0, 1000]",
            ));
        }
        if !(self.mode_switch_hold_ms >= 0.0 && self.mode_switch_hold_ms <= 5000.0) {
            p.push((
                "mode_switch_hold_ms",
                self.mode_switch_hold_ms.to_string(),
                "must be in [0, 5000]",
            ));
        }
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_papers_and_valid() {
        let s = StabilityParams::default();
        assert!(s.problems().is_empty());
        assert_eq!((s.vote_window, s.vote_min_agree), (11, 6));
        let bad = StabilityParams {
            vote_min_agree: 12,
            ema_alpha: 0.0,
            ..s
        };
        assert_eq!(bad.problems().len(), 2);
    }
}
