//! Contact safety for live control. A model decodes the electrode contacts it was trained on;
//! when electrodes go bad (a sleeve slips, a contact dries, a cable is pulled), a CNN may decode
//! rest as a confident gesture. So an arm whose electrodes are bad now that were good at the
//! day's donning check — or, with no check that day, any bad electrodes — is doubtful, and its
//! decisions are forced to Rest until its contacts recover. A single electrode may flicker
//! (a noisy reading over one half-second span); two or more make the arm doubtful. Before the
//! first verdict arrives (the first half second of a session) the contacts are unknown, and
//! unknown is doubt: nothing moves until they have been judged.

use crate::signal::quality::ContactVerdict;
use crate::signal::{Arm, CHANNELS_PER_ARM};

/// Electrodes of one arm that may be newly bad before the arm is doubtful.
pub const MAX_NEW_BAD_PER_ARM: usize = 1;

/// Tracks each arm's electrodes against the day's baseline.
#[derive(Debug, Clone)]
pub struct ContactGate {
    /// Bad at the donning check (all false without one).
    baseline_bad: Vec<bool>,
    /// Per arm, the electrodes bad now that were not at the check.
    new_bad: [usize; 2],
    /// Whether any verdict has arrived yet.
    judged: bool,
}

impl ContactGate {
    /// `baseline`: the verdicts of the day's donning check (256, left arm first), if any.
    pub fn new(baseline: Option<&[ContactVerdict]>) -> ContactGate {
        let mut baseline_bad = vec![false; 2 * CHANNELS_PER_ARM];
        if let Some(b) = baseline {
            for (flag, v) in baseline_bad.iter_mut().zip(b) {
                *flag = *v != ContactVerdict::Ok;
            }
        }
        ContactGate {
            baseline_bad,
            new_bad: [0; 2],
            judged: false,
        }
    }

    /// The latest verdicts (256, left arm first). A short list counts its missing electrodes
    /// as bad: on doubt, stop.
    pub fn update(&mut self, verdicts: &[ContactVerdict]) {
        self.judged = true;
        for arm in Arm::BOTH {
            self.new_bad[arm.index()] = arm
                .channels()
                .filter(|&c| {
                    let bad = verdicts.get(c).is_none_or(|v| *v != ContactVerdict::Ok);
                    bad && !self.baseline_bad[c]
                })
                .count();
        }
    }

    /// Electrodes of `arm` bad now that were good at the check.
    pub fn new_bad(&self, arm: Arm) -> usize {
        self.new_bad[arm.index()]
    }

    /// Whether `new_bad` electrodes bad since the check are too many for an arm (judged
    /// contacts gone bad, as against not yet judged): the time a trial spends so is kept with
    /// it, and the live screen says so.
    pub fn over_limit(new_bad: usize) -> bool {
        new_bad > MAX_NEW_BAD_PER_ARM
    }

    /// Whether `arm`'s decisions must be Rest.
    pub fn doubtful(&self, arm: Arm) -> bool {
        !self.judged || Self::over_limit(self.new_bad(arm))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn verdicts(bad: &[usize]) -> Vec<ContactVerdict> {
        let mut v = vec![ContactVerdict::Ok; 2 * CHANNELS_PER_ARM];
        for &c in bad {
            v[c] = ContactVerdict::Noisy;
        }
        v
    }

    #[test]
    fn electrodes_bad_since_the_check_make_their_arm_doubtful() {
        // two right-arm electrodes were already bad at the check: accepted
        let mut g = ContactGate::new(Some(&verdicts(&[130, 140])));
        assert!(g.doubtful(Arm::Left), "unknown contacts are doubt");
        g.update(&verdicts(&[130, 140]));
        assert!(!g.doubtful(Arm::Left) && !g.doubtful(Arm::Right));
        // one flickers on the left: tolerated; two: the left arm rests
        g.update(&verdicts(&[5, 130, 140]));
        assert!(!g.doubtful(Arm::Left));
        g.update(&verdicts(&[5, 6, 130, 140]));
        assert!(g.doubtful(Arm::Left));
        assert!(!g.doubtful(Arm::Right));
        assert_eq!(g.new_bad(Arm::Left), 2);
        // recovered
        g.update(&verdicts(&[]));
        assert!(!g.doubtful(Arm::Left));
    }

    #[test]
    fn without_a_check_any_bad_electrodes_count_and_a_short_list_is_doubt() {
        let mut g = ContactGate::new(None);
        g.update(&verdicts(&[200, 201, 202, 203]));
        assert!(g.doubtful(Arm::Right));
        g.update(&[ContactVerdict::Ok; 10]);
        assert!(g.doubtful(Arm::Left) && g.doubtful(Arm::Right));
    }
}
