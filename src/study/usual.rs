//! What the researcher remembers of the participant's task times: a trial that takes far
//! longer than usual shows that online control degraded even when the trial was completed and
//! the Motion Test after it passed (the paper recalibrated "when online performance degraded";
//! a Motion Test of a few seconds per gesture passes models that double a task's time — day 12
//! of the seed-8 run of 2026-12-22, docs/STUDY.md).
//!
//! "Usual" is the median of the participant's earlier completed trials of the same task, under
//! the same condition, in the same phase (the vocabulary and mapping change between phases, so
//! their times are not comparable). It needs at least [`MIN_EARLIER_TRIALS`] of them: one
//! earlier trial is no baseline.

use std::collections::BTreeMap;

use statrs::statistics::{Data, Median};

use crate::autonomy::Condition;
use crate::robot::tasks::TaskId;
use crate::store::Phase;

/// Earlier completed trials needed before a trial can be "slower than usual".
pub const MIN_EARLIER_TRIALS: usize = 2;

/// A trial that took longer than usual.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slower {
    pub time_s: f64,
    /// The median of the earlier trials it is compared with.
    pub usual_s: f64,
}

/// The completed trials' times, by task, condition and phase.
#[derive(Debug, Clone, Default)]
pub struct UsualTimes {
    times_s: BTreeMap<(TaskId, Condition, Phase), Vec<f64>>,
}

impl UsualTimes {
    /// Whether a completed trial of `time_s` took more than `factor` × the usual time; then
    /// remembers it (the comparison is with earlier trials only).
    pub fn compare_and_record(
        &mut self,
        task: TaskId,
        condition: Condition,
        phase: Phase,
        time_s: f64,
        factor: f64,
    ) -> Option<Slower> {
        let earlier = self.times_s.entry((task, condition, phase)).or_default();
        let usual_s =
            (earlier.len() >= MIN_EARLIER_TRIALS).then(|| Data::new(earlier.clone()).median());
        if time_s.is_finite() {
            earlier.push(time_s);
        }
        let usual_s = usual_s?;
        (time_s > factor * usual_s).then_some(Slower { time_s, usual_s })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CUP: TaskId = TaskId::DrinkFromCup;

    #[test]
    fn a_trial_is_compared_with_the_median_of_at_least_two_earlier_ones() {
        let mut u = UsualTimes::default();
        let std = Phase::Standardized;
        let teleop = Condition::Teleop;
        // no baseline yet: the first two trials are never "slower than usual"
        assert_eq!(u.compare_and_record(CUP, teleop, std, 200.0, 1.5), None);
        assert_eq!(u.compare_and_record(CUP, teleop, std, 900.0, 1.5), None);
        // median of 200 and 900 is 550: 800 is not 1.5 × that
        assert_eq!(u.compare_and_record(CUP, teleop, std, 800.0, 1.5), None);
        // earlier 200, 800, 900: median 800; 1201 > 1.5 × 800
        assert_eq!(
            u.compare_and_record(CUP, teleop, std, 1201.0, 1.5),
            Some(Slower {
                time_s: 1201.0,
                usual_s: 800.0
            })
        );
        // exactly 1.5 × is not more than it: earlier 200, 800, 900, 1201 → median 850
        assert_eq!(u.compare_and_record(CUP, teleop, std, 1275.0, 1.5), None);
    }

    #[test]
    fn another_condition_or_phase_has_its_own_baseline() {
        let mut u = UsualTimes::default();
        for t in [100.0, 110.0] {
            u.compare_and_record(CUP, Condition::Teleop, Phase::Exploratory, t, 1.5);
        }
        // the standardized phase and the aligned condition start without a baseline
        let std = Phase::Standardized;
        assert_eq!(
            u.compare_and_record(CUP, Condition::Teleop, std, 400.0, 1.5),
            None
        );
        assert_eq!(
            u.compare_and_record(CUP, Condition::Align, std, 400.0, 1.5),
            None
        );
        assert!(
            u.compare_and_record(CUP, Condition::Teleop, Phase::Exploratory, 400.0, 1.5)
                .is_some()
        );
    }
}
