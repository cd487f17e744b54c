//! Online stability of the decoder (paper §4.1): smooth, gate and vote on the CNN's output so
//! that a transient misclassification never moves the robot — the parameters a profile carries
//! and [`StabilityFilter`], the per-arm filter that applies them.
//!
//! Per 40 ms stride, for one arm:
//! 1. **EMA**: `s ← α·p + (1 − α)·s` over the class probabilities `p`; the first stride (and the
//!    first after [`StabilityFilter::reset`]) starts the average at `p` itself.
//! 2. **Confidence gate**: the prediction is the class with the largest smoothed probability if
//!    that probability is at least `confidence_gate`; otherwise Rest. Two classes tied for the
//!    largest probability are Rest (no class wins).
//! 3. **Majority vote** over the last `vote_window` gated predictions: the class with the most
//!    votes is issued only if it has at least `vote_min_agree` of them; otherwise Rest. Rest's own
//!    votes never need a majority (Rest is the default). Two non-rest classes tied with enough
//!    votes (possible only when `vote_min_agree ≤ vote_window / 2`) are Rest.
//!
//! Warm-up: before the vote window has filled, votes are counted over the predictions so far
//! and the threshold stays `vote_min_agree`, so nothing but Rest can be issued before the
//! `vote_min_agree`-th stride. Bad input — the wrong number of probabilities, or any that is not
//! finite — is doubt about the whole data path: the filter forgets its average and its votes and
//! decides Rest at once (a running gesture does not coast on its old votes for ~200 ms), and
//! warms up again from the next good stride: on doubt, Rest.

use std::collections::VecDeque;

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
    /// Out-of-range values, as `(field, value, what is wrong)`; [`MAX_VOTE_WINDOW`] bounds the
    /// vote window (a longer one would hold every decision back for more than 10 s).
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
        if !(1..=MAX_VOTE_WINDOW).contains(&self.vote_window) {
            p.push((
                "vote_window",
                self.vote_window.to_string(),
                "must be 1 to 250 strides (10 s at 40 ms)",
            ));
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

/// Longest majority-vote window, strides.
pub const MAX_VOTE_WINDOW: usize = 250;

/// Why a [`StabilityFilter`] cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StabilityError {
    #[error("stability parameter {field} = {value}: {problem}")]
    Param {
        field: &'static str,
        value: String,
        problem: &'static str,
    },
    #[error("a stability filter needs at least one class")]
    NoClasses,
    #[error(
        "rest index {rest} is beyond the {n_classes} classes (use {n_classes} for no rest class)"
    )]
    RestIndex { rest: usize, n_classes: usize },
}

/// EMA → confidence gate → majority vote for one arm (module docs). Pure: fed one probability
/// vector per stride, it returns the decision for that stride.
#[derive(Debug, Clone)]
pub struct StabilityFilter {
    alpha: f32,
    gate: f32,
    window: usize,
    min_agree: usize,
    rest: usize,
    smoothed: Vec<f32>,
    primed: bool,
    votes: VecDeque<usize>,
    counts: Vec<usize>,
}

impl StabilityFilter {
    /// A filter over `n_classes` probabilities. `rest` is the index of the Rest class, or
    /// `n_classes` when the classifier has none (the filter then returns `n_classes` for Rest).
    pub fn new(
        params: &StabilityParams,
        n_classes: usize,
        rest: usize,
    ) -> Result<StabilityFilter, StabilityError> {
        if let Some((field, value, problem)) = params.problems().into_iter().find(|(f, _, _)| {
            matches!(
                *f,
                "ema_alpha" | "confidence_gate" | "vote_window" | "vote_min_agree"
            )
        }) {
            return Err(StabilityError::Param {
                field,
                value,
                problem,
            });
        }
        if n_classes == 0 {
            return Err(StabilityError::NoClasses);
        }
        if rest > n_classes {
            return Err(StabilityError::RestIndex { rest, n_classes });
        }
        Ok(StabilityFilter {
            alpha: params.ema_alpha as f32,
            gate: params.confidence_gate as f32,
            window: params.vote_window,
            min_agree: params.vote_min_agree,
            rest,
            smoothed: vec![0.0; n_classes],
            primed: false,
            votes: VecDeque::with_capacity(params.vote_window),
            counts: vec![0; n_classes + 1],
        })
    }

    /// The index this filter returns for Rest.
    pub fn rest_index(&self) -> usize {
        self.rest
    }

    /// The smoothed probabilities after the last stride (zeros before the first).
    pub fn smoothed(&self) -> &[f32] {
        &self.smoothed
    }

    /// Predictions for `class` (or the rest index) among the last `vote_window` strides.
    pub fn votes_for(&self, class: usize) -> usize {
        self.counts.get(class).copied().unwrap_or(0)
    }

    /// Forgets the average and the votes (a new test, a re-donned sleeve).
    pub fn reset(&mut self) {
        self.primed = false;
        self.smoothed.iter_mut().for_each(|v| *v = 0.0);
        self.votes.clear();
        self.counts.iter_mut().for_each(|c| *c = 0);
    }

    /// Takes one stride's probabilities; returns the decision: a class index, or the rest index.
    pub fn push(&mut self, probs: &[f32]) -> usize {
        if probs.len() != self.smoothed.len() || !probs.iter().all(|p| p.is_finite()) {
            self.reset();
            return self.rest;
        }
        if self.primed {
            for (s, p) in self.smoothed.iter_mut().zip(probs) {
                *s = self.alpha * p + (1.0 - self.alpha) * *s;
            }
        } else {
            self.smoothed.copy_from_slice(probs);
            self.primed = true;
        }
        let prediction = self.gated();
        if self.votes.len() == self.window
            && let Some(old) = self.votes.pop_front()
        {
            self.counts[old] -= 1;
        }
        self.votes.push_back(prediction);
        self.counts[prediction] += 1;
        self.vote()
    }

    fn gated(&self) -> usize {
        let mut best = self.rest;
        let mut best_p = f32::NEG_INFINITY;
        let mut tied = false;
        for (i, &p) in self.smoothed.iter().enumerate() {
            if p > best_p {
                (best, best_p, tied) = (i, p, false);
            } else if p == best_p {
                tied = true;
            }
        }
        if tied || best_p < self.gate {
            self.rest
        } else {
            best
        }
    }

    fn vote(&self) -> usize {
        let mut best = self.rest;
        let mut best_n = 0;
        let mut tied = false;
        for (i, &n) in self.counts.iter().enumerate() {
            if i == self.rest || n < self.min_agree {
                continue;
            }
            if n > best_n {
                (best, best_n, tied) = (i, n, false);
            } else if n == best_n {
                tied = true;
            }
        }
        if tied { self.rest } else { best }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn filter(n: usize, rest: usize) -> StabilityFilter {
        StabilityFilter::new(&StabilityParams::default(), n, rest).unwrap()
    }

    #[test]
    fn a_confident_class_is_issued_on_the_sixth_stride_and_held_until_the_votes_fade() {
        // classes [rest, a, b]; every stride says "a" at 0.9
        let mut f = filter(3, 0);
        let a = [0.05, 0.9, 0.05];
        let out: Vec<usize> = (0..7).map(|_| f.push(&a)).collect();
        assert_eq!(out, vec![0, 0, 0, 0, 0, 1, 1], "warm-up: 6 votes needed");
        // now "rest" at 1.0: EMA of a goes 0.9 → 0.45 (gated to rest at once)
        // votes for a: 7 in the window; each rest stride pushes one a out only once the
        // window is full (11), so a stays issued while ≥ 6 of the last 11 are a
        let r = [1.0, 0.0, 0.0];
        let out: Vec<usize> = (0..6).map(|_| f.push(&r)).collect();
        // windows: 8 votes (7a), 9 (7a), 10 (7a), 11 (7a), 11 (6a: first a out), 11 (5a)
        assert_eq!(out, vec![1, 1, 1, 1, 1, 0]);
    }

    #[test]
    fn the_ema_carries_a_confident_class_through_one_doubtful_stride() {
        let mut f = filter(2, 0);
        f.push(&[0.0, 1.0]);
        assert_eq!(f.smoothed(), &[0.0, 1.0]);
        f.push(&[0.6, 0.4]);
        // 0.5·0.4 + 0.5·1.0 = 0.7 < 0.75: gated to rest
        assert!((f.smoothed()[1] - 0.7).abs() < 1e-6);
        f.push(&[0.0, 1.0]);
        // 0.5·1 + 0.5·0.7 = 0.85 ≥ 0.75
        assert!((f.smoothed()[1] - 0.85).abs() < 1e-6);
        assert_eq!(f.gated(), 1);
    }

    #[test]
    fn ties_bad_input_and_no_rest_class_are_rest() {
        let p = StabilityParams {
            confidence_gate: 0.4,
            vote_window: 4,
            vote_min_agree: 2,
            ..StabilityParams::default()
        };
        let mut f = StabilityFilter::new(&p, 3, 0).unwrap();
        f.push(&[0.0, 0.5, 0.5]);
        assert_eq!(f.gated(), 0, "a tie of smoothed probabilities is rest");
        // α = 1: each stride's own prediction; window [a, a, b, b] ties a and b at 2 votes
        let p = StabilityParams {
            ema_alpha: 1.0,
            ..p
        };
        let mut f = StabilityFilter::new(&p, 3, 0).unwrap();
        let (a, b) = ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
        let out: Vec<usize> = [a, a, b, b].iter().map(|x| f.push(x)).collect();
        assert_eq!(out, vec![0, 1, 1, 0], "2 a, then tied with 2 b: rest");
        let mut f = filter(2, 2);
        assert_eq!(f.rest_index(), 2);
        for _ in 0..10 {
            assert_eq!(f.push(&[f32::NAN, 1.0]), 2);
            assert_eq!(f.push(&[1.0]), 2);
        }
        assert_eq!(f.smoothed(), &[0.0, 0.0], "bad input forgets the average");
        assert!(matches!(
            StabilityFilter::new(
                &StabilityParams {
                    vote_min_agree: 0,
                    ..StabilityParams::default()
                },
                2,
                0
            ),
            Err(StabilityError::Param {
                field: "vote_min_agree",
                ..
            })
        ));
        assert!(StabilityFilter::new(&StabilityParams::default(), 2, 3).is_err());
        assert!(StabilityFilter::new(&StabilityParams::default(), 0, 0).is_err());
    }

    #[test]
    fn one_bad_stride_stops_an_issued_class_at_once_and_warm_up_starts_again() {
        let mut f = filter(2, 0);
        let a = [0.0, 1.0];
        let out: Vec<usize> = (0..8).map(|_| f.push(&a)).collect();
        assert_eq!(out[7], 1, "issued");
        // 8 votes for a: a vote on Rest would keep a issued for 3 more strides
        assert_eq!(f.push(&[f32::INFINITY, 0.0]), 0, "rest at once");
        assert_eq!(f.votes_for(1), 0);
        let out: Vec<usize> = (0..6).map(|_| f.push(&a)).collect();
        assert_eq!(out, vec![0, 0, 0, 0, 0, 1], "six good strides again");
        assert_eq!(f.push(&[1.0]), 0, "a short frame too");
    }

    #[test]
    fn reset_forgets_the_votes() {
        let mut f = filter(2, 0);
        for _ in 0..8 {
            f.push(&[0.0, 1.0]);
        }
        f.reset();
        assert_eq!(f.push(&[0.0, 1.0]), 0);
    }

    fn probs(n: usize) -> impl Strategy<Value = Vec<f32>> {
        proptest::collection::vec(0.0f32..1.0, n).prop_map(|v| {
            let s: f32 = v.iter().sum::<f32>() + 1e-6;
            v.into_iter().map(|x| x / s).collect()
        })
    }

    proptest! {
        #[test]
        fn never_issues_a_class_without_enough_votes_and_never_before_warm_up(
            seq in proptest::collection::vec(probs(4), 1..80),
            window in 1usize..15,
            agree_frac in 0.0f64..1.0,
            gate in 0.0f64..0.99,
            alpha in 0.05f64..1.0,
        ) {
            let min_agree = 1 + ((window - 1) as f64 * agree_frac) as usize;
            let p = StabilityParams { ema_alpha: alpha, confidence_gate: gate, vote_window: window, vote_min_agree: min_agree, ..StabilityParams::default() };
            let mut f = StabilityFilter::new(&p, 4, 0).unwrap();
            let mut gated = VecDeque::new();
            for (k, probs) in seq.iter().enumerate() {
                let d = f.push(probs);
                gated.push_back(f.gated());
                if gated.len() > window { gated.pop_front(); }
                prop_assert!(d < 4);
                if d != 0 {
                    let votes = gated.iter().filter(|g| **g == d).count();
                    prop_assert!(votes >= min_agree, "issued {d} with {votes} votes");
                    prop_assert!(k + 1 >= min_agree);
                }
                let s: f32 = f.smoothed().iter().sum();
                prop_assert!((s - 1.0).abs() < 1e-3, "the average stays a distribution");
            }
        }

        #[test]
        fn below_the_gate_everything_is_rest(seq in proptest::collection::vec(probs(3), 1..40)) {
            let p = StabilityParams { confidence_gate: 0.99, ..StabilityParams::default() };
            let mut f = StabilityFilter::new(&p, 3, 3).unwrap();
            for probs in &seq {
                if probs.iter().all(|x| *x < 0.99) {
                    // an average of values below the gate stays below it
                    prop_assert_eq!(f.push(probs), 3);
                }
            }
        }
    }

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
        // a vote window too long to allocate is refused by name, not a crash when the filter
        // is built
        let huge = StabilityParams {
            vote_window: usize::MAX,
            ..s
        };
        let p = huge.problems();
        assert_eq!(p[0].0, "vote_window", "{p:?}");
        assert_eq!(p[0].1, usize::MAX.to_string());
        let e = StabilityFilter::new(&huge, 3, 0).unwrap_err();
        assert!(e.to_string().contains("vote_window"), "{e}");
    }
}
