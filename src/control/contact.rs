//! Contact safety for live control. A model decodes the electrode contacts it was trained on;
//! when electrodes go bad (a sleeve slips, a contact dries, a cable is pulled), a CNN may decode
//! rest as a confident gesture. So an arm whose electrodes are bad now that were good at the
//! day's donning check — or, with no check that day, any bad electrodes — is doubtful, and its
//! decisions are forced to Rest until its contacts recover. A single electrode may flicker
//! (a noisy reading over one half-second span); two or more make the arm doubtful. Before the
//! first verdict arrives (the first half second of a session) the contacts are unknown, and
//! unknown is doubt: nothing moves until they have been judged.

use super::decoder::ArmDecision;
use crate::gesture::Gesture;
use crate::signal::quality::ContactVerdict;
use crate::signal::{Arm, CHANNELS_PER_ARM};

/// Electrodes of one arm that may be newly bad before the arm is doubtful.
pub const MAX_NEW_BAD_PER_ARM: usize = 1;

/// What the gate compares an arm's contacts with, so that a screen names it truly.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactReference {
    /// The day's last donning check: electrodes bad now that were good then count.
    DonningCheck,
    /// No donning check that day: every bad electrode counts.
    NoCheck,
}

impl ContactReference {
    /// The reference of a gate built with or without a day's check.
    pub fn of(checked: bool) -> ContactReference {
        if checked {
            ContactReference::DonningCheck
        } else {
            ContactReference::NoCheck
        }
    }

    /// Which electrodes the gate counts, after "N electrodes": `bad since the donning check`.
    pub fn bad_electrodes(self) -> &'static str {
        match self {
            ContactReference::DonningCheck => "bad since the donning check",
            ContactReference::NoCheck => "bad (no donning check today)",
        }
    }

    /// The same in a narrow panel, after "N": `bad since check`.
    pub fn bad_electrodes_short(self) -> &'static str {
        match self {
            ContactReference::DonningCheck => "bad since check",
            ContactReference::NoCheck => "bad (no check)",
        }
    }

    /// What the clinician can do about a hold, for one sleeve or both.
    pub fn advice(self, sleeves: usize) -> &'static str {
        match (self, sleeves > 1) {
            (ContactReference::DonningCheck, false) => "check the sleeve",
            (ContactReference::DonningCheck, true) => "check the sleeves",
            (ContactReference::NoCheck, false) => "check the sleeve, or run a donning check",
            (ContactReference::NoCheck, true) => "check the sleeves, or run a donning check",
        }
    }
}

/// Tracks each arm's electrodes against the day's baseline.
#[derive(Debug, Clone)]
pub struct ContactGate {
    /// Bad at the donning check (all false without one).
    baseline_bad: Vec<bool>,
    reference: ContactReference,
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
            reference: ContactReference::of(baseline.is_some()),
            new_bad: [0; 2],
            judged: false,
        }
    }

    /// What the contacts are compared with.
    pub fn reference(&self) -> ContactReference {
        self.reference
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

    /// Per arm (left first), the electrodes bad now that were good at the check.
    pub fn new_bad_per_arm(&self) -> [usize; 2] {
        self.new_bad
    }

    /// Whether `arm`'s decisions must be Rest.
    pub fn doubtful(&self, arm: Arm) -> bool {
        !self.judged || Self::over_limit(self.new_bad(arm))
    }

    /// Forces `d` to Rest when its arm is doubtful; the decoder's filters keep running
    /// underneath, so the arm resumes from its current smoothing when the contacts recover.
    /// Live control and the Motion Test both gate through here, so the test scores what would
    /// have driven the robot.
    pub fn apply(&self, d: &mut ArmDecision) {
        if self.doubtful(d.arm) {
            d.gesture = Gesture::Rest;
            d.confidence = 0.0;
            d.votes = 0;
        }
    }
}

/// Per arm, the stream time a session's decisions were held at Rest because the arm's contacts
/// went bad ([`ContactGate::over_limit`]); the first half second, before any verdict, is not
/// counted. Kept with task trials and Motion Tests so the clinician can tell a hold from a
/// participant or a model that did not perform.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RestHold {
    held_ms: [f64; 2],
}

impl RestHold {
    /// One stride of `stride_ms` decided with `new_bad` electrodes bad per arm (left first).
    pub fn stride(&mut self, new_bad: [usize; 2], stride_ms: f64) {
        for (held, bad) in self.held_ms.iter_mut().zip(new_bad) {
            if ContactGate::over_limit(bad) {
                *held += stride_ms;
            }
        }
    }

    /// Seconds held per arm, each at most `session_s` (the strides' ends may overrun the
    /// session's end by part of a stride).
    pub fn seconds(&self, session_s: f64) -> [f64; 2] {
        self.held_ms.map(|ms| (ms / 1000.0).min(session_s))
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
        assert_eq!(g.reference(), ContactReference::DonningCheck);
        assert_eq!(
            g.reference().bad_electrodes(),
            "bad since the donning check"
        );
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
    fn a_doubtful_arm_decides_rest_and_its_judged_hold_is_timed() {
        use crate::gesture::Gesture;
        let decision = |arm| ArmDecision {
            arm,
            gesture: Gesture::WristFlexion,
            confidence: 0.9,
            votes: 3,
        };
        let mut g = ContactGate::new(None);
        let mut hold = RestHold::default();
        // unjudged: both rest, but no contact has been seen bad, so nothing is counted
        let mut d = decision(Arm::Left);
        g.apply(&mut d);
        assert_eq!((d.gesture, d.confidence, d.votes), (Gesture::Rest, 0.0, 0));
        hold.stride(g.new_bad_per_arm(), 50.0);
        g.update(&verdicts(&[130, 131]));
        for _ in 0..10 {
            hold.stride(g.new_bad_per_arm(), 50.0);
        }
        let (mut l, mut r) = (decision(Arm::Left), decision(Arm::Right));
        g.apply(&mut l);
        g.apply(&mut r);
        assert_eq!(l, decision(Arm::Left), "good contacts decide as decoded");
        assert_eq!(r.gesture, Gesture::Rest);
        assert_eq!(hold.seconds(10.0), [0.0, 0.5]);
        assert_eq!(
            hold.seconds(0.3),
            [0.0, 0.3],
            "never longer than the session"
        );
    }

    #[test]
    fn without_a_check_any_bad_electrodes_count_and_a_short_list_is_doubt() {
        let mut g = ContactGate::new(None);
        // the screens must not speak of a check that was not made
        assert_eq!(g.reference(), ContactReference::NoCheck);
        assert!(!g.reference().bad_electrodes().contains("since"));
        assert!(g.reference().advice(1).contains("run a donning check"));
        g.update(&verdicts(&[200, 201, 202, 203]));
        assert!(g.doubtful(Arm::Right));
        g.update(&[ContactVerdict::Ok; 10]);
        assert!(g.doubtful(Arm::Left) && g.doubtful(Arm::Right));
    }
}
