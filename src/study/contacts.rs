//! The researcher's contact checks: the morning's after donning (stored as the day's donning
//! check, the baseline of live control's contact gate) and a re-check before every
//! recalibration, whose rest RMS against the one the arm's model was calibrated at is the
//! signal's evidence of an impedance change ([`crate::signal::rest_check`]).
//!
//! A look at the sleeve shows a shift; it cannot show a contact that dried or loosened. So the
//! recalibration's reason is a sleeve shift when the researcher sees the sleeve moved, else an
//! impedance change when an arm's rest RMS has risen by [`REST_RMS_RISE`] or more since its
//! calibration or the re-check finds electrodes faulty that were not at the calibration's check
//! (a lifted contact), else fatigue or other; the note gives both arms' figures either way.

use chrono::NaiveDate;

use crate::protocol::donning::{ChecklistItem, DonningCheck, DonningConfig, Gate};
use crate::signal::quality::ContactVerdict;
use crate::signal::rest_check::RestCheck;
use crate::signal::{Arm, CHANNELS_PER_ARM};
use crate::store::DonningRecord;

/// A rest RMS this much above the calibration's is an impedance change. Every contact at 1.4×
/// its impedance raises the rest RMS by about a sixth (electrode noise 0.04 µV/kΩ against the
/// amplifier's 2.4 µV; `signal::rest_check`'s test), and the day's models of the simulated
/// default participant's right arm start to read rest as a motion between 1.4× and 1.6×
/// (docs/STUDY.md); a re-check's own scatter is under 2 %.
pub const REST_RMS_RISE: f64 = 1.10;
/// Seconds discarded before the check (the filters settle), spans judged and their length, s:
/// the donning checklist's six half-second spans.
pub const SETTLE_S: f64 = 0.5;
pub const SPANS: usize = 6;
pub const SPAN_S: f64 = 0.5;

/// One contact check as the researcher reads it.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactCheck {
    /// Each arm's rest RMS, µV ([`RestCheck::rest_rms_uv`]).
    pub rest_rms_uv: [Option<f64>; 2],
    /// The check as the day's donning record: every electrode's verdict over the check's
    /// spans, as the donning gate judges it (256).
    pub record: DonningRecord,
}

/// Each arm's contacts when its active model was calibrated.
#[derive(Debug, Clone, Default)]
pub struct Contacts {
    at_calibration_uv: [Option<f64>; 2],
    /// Electrodes faulty at the calibration's check (256; empty before the first).
    faulty_at_calibration: Vec<bool>,
}

impl ContactCheck {
    /// Whether electrode `c` (of 256) was anything but ok in this check (missing counts).
    fn faulty(&self, c: usize) -> bool {
        self.record
            .verdicts
            .get(c)
            .is_none_or(|v| *v != ContactVerdict::Ok)
    }
}

impl Contacts {
    /// The arms' models are (re)calibrated at the contacts of `check`.
    pub fn calibrated(&mut self, arms: &[Arm], check: &ContactCheck) {
        self.faulty_at_calibration
            .resize(2 * CHANNELS_PER_ARM, false);
        for arm in arms {
            self.at_calibration_uv[arm.index()] = check.rest_rms_uv[arm.index()];
            for c in arm.channels() {
                self.faulty_at_calibration[c] = check.faulty(c);
            }
        }
    }

    /// Per arm, the electrodes faulty in `now` that were ok at the arm's calibration.
    pub fn newly_faulty(&self, now: &ContactCheck) -> [usize; 2] {
        Arm::BOTH.map(|arm| {
            arm.channels()
                .filter(|&c| {
                    now.faulty(c) && !self.faulty_at_calibration.get(c).copied().unwrap_or(false)
                })
                .count()
        })
    }

    /// Each arm's rest RMS in `now` over its calibration's (`None` where either is unknown).
    pub fn rise(&self, now: &ContactCheck) -> [Option<f64>; 2] {
        Arm::BOTH.map(|arm| {
            let i = arm.index();
            match (now.rest_rms_uv[i], self.at_calibration_uv[i]) {
                (Some(n), Some(c)) if c > 0.0 => Some(n / c),
                _ => None,
            }
        })
    }

    /// Whether an arm's contacts have changed since its calibration, by the signal.
    pub fn impedance_changed(&self, now: &ContactCheck) -> bool {
        self.rise(now)
            .iter()
            .any(|r| r.is_some_and(|r| r >= REST_RMS_RISE))
            || self.newly_faulty(now).iter().any(|&n| n > 0)
    }

    /// `"; contact re-check: rest RMS left 3.3 µV (×1.01 the calibration's), right …"`, and
    /// the electrodes newly faulty per sleeve if any.
    pub fn note(&self, now: &ContactCheck) -> String {
        let rise = self.rise(now);
        let faulty = self.newly_faulty(now);
        let arms: Vec<String> = Arm::BOTH
            .iter()
            .map(|arm| {
                let i = arm.index();
                match (now.rest_rms_uv[i], rise[i]) {
                    (Some(uv), Some(r)) => {
                        format!("{} {uv:.1} µV (×{r:.2} the calibration's)", arm.name())
                    }
                    (Some(uv), None) => format!("{} {uv:.1} µV", arm.name()),
                    (None, _) => format!("{} no electrode ok", arm.name()),
                }
            })
            .collect();
        let faulty: Vec<String> = Arm::BOTH
            .iter()
            .filter(|arm| faulty[arm.index()] > 0)
            .map(|arm| format!("{} on the {} sleeve", faulty[arm.index()], arm.name()))
            .collect();
        let faulty = if faulty.is_empty() {
            String::new()
        } else {
            format!(
                "; electrodes faulty since the calibration: {}",
                faulty.join(", ")
            )
        };
        format!("; contact re-check: rest RMS {}{faulty}", arms.join(", "))
    }
}

/// The check as the researcher reads it: its rest RMS and its donning record
/// ([`donning_record`]).
pub fn judge(user: &str, date: NaiveDate, at_utc: String, check: &RestCheck) -> ContactCheck {
    ContactCheck {
        rest_rms_uv: check.rest_rms_uv,
        record: donning_record(user, date, at_utc, check),
    }
}

/// The check as the day's donning record: every checklist step confirmed (the researcher
/// donned the sleeves), the verdicts judged as the donning screen judges them. A failed check
/// is recorded as overridden: the simulated researcher goes on, and says so.
pub fn donning_record(
    user: &str,
    date: NaiveDate,
    at_utc: String,
    check: &RestCheck,
) -> DonningRecord {
    let mut d = DonningCheck::new(DonningConfig {
        spans: check.spans.len(),
        ..DonningConfig::default()
    });
    for item in ChecklistItem::ALL {
        d.toggle(item);
    }
    for span in &check.spans {
        d.on_quality(span);
    }
    let bad_per_arm = d.bad_per_arm();
    let passed = *d.gate() == Gate::Passed;
    DonningRecord {
        user: user.to_string(),
        date,
        at_utc,
        checklist: ChecklistItem::ALL.to_vec(),
        verdicts: d.verdicts().to_vec(),
        override_reason: (!passed).then(|| {
            format!(
                "simulated study: the researcher went on with {bad_per_arm:?} faulty electrodes"
            )
        }),
        bad_per_arm,
        passed,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::signal::quality::ContactVerdict;

    fn rest_check(left_uv: f64, right_uv: f64, bad_left: usize) -> RestCheck {
        let mut span = vec![ContactVerdict::Ok; 256];
        for v in span.iter_mut().take(bad_left) {
            *v = ContactVerdict::Noisy;
        }
        RestCheck {
            spans: vec![span; SPANS],
            rest_rms_uv: [Some(left_uv), Some(right_uv)],
        }
    }

    fn check(left_uv: f64, right_uv: f64, bad_left: usize) -> ContactCheck {
        let day: NaiveDate = "2026-12-14".parse().expect("date");
        judge(
            "p",
            day,
            "t".into(),
            &rest_check(left_uv, right_uv, bad_left),
        )
    }

    #[test]
    fn a_risen_rest_rms_is_an_impedance_change_until_the_arm_is_recalibrated() {
        let mut c = Contacts::default();
        let morning = check(3.3, 3.2, 0);
        assert!(
            !c.impedance_changed(&morning),
            "no calibration yet: unknown"
        );
        c.calibrated(&Arm::BOTH, &morning);
        assert!(!c.impedance_changed(&check(3.35, 3.25, 0)));
        let later = check(3.3, 4.0, 0);
        assert!(c.impedance_changed(&later));
        assert_eq!(
            c.note(&later),
            "; contact re-check: rest RMS left 3.3 µV (×1.00 the calibration's), \
             right 4.0 µV (×1.25 the calibration's)"
        );
        // the left arm alone recalibrated: the right still decodes with the morning's model
        c.calibrated(&[Arm::Left], &later);
        assert!(c.impedance_changed(&later));
        c.calibrated(&[Arm::Right], &later);
        assert!(!c.impedance_changed(&later));
    }

    #[test]
    fn electrodes_faulty_since_the_calibration_are_an_impedance_change() {
        let mut c = Contacts::default();
        let morning = check(3.3, 3.2, 1);
        c.calibrated(&Arm::BOTH, &morning);
        // the one faulty at the morning's check does not count
        assert_eq!(c.newly_faulty(&morning), [0, 0]);
        let lifted = check(3.3, 3.2, 3);
        assert_eq!(c.newly_faulty(&lifted), [2, 0]);
        assert!(c.impedance_changed(&lifted));
        assert!(
            c.note(&lifted)
                .ends_with("; electrodes faulty since the calibration: 2 on the left sleeve"),
            "{}",
            c.note(&lifted)
        );
        c.calibrated(&[Arm::Left], &lifted);
        assert!(!c.impedance_changed(&lifted));
    }

    #[test]
    fn the_donning_record_passes_or_says_why_the_researcher_went_on() {
        let day: NaiveDate = "2026-12-14".parse().expect("date");
        let ok = donning_record("p", day, "t".into(), &rest_check(3.3, 3.3, 0));
        assert!(ok.passed && ok.override_reason.is_none());
        assert_eq!(ok.verdicts.len(), 256);
        assert_eq!(ok.checklist.len(), ChecklistItem::ALL.len());
        // more than the gate's six faulty electrodes on the left
        let bad = donning_record("p", day, "t".into(), &rest_check(3.3, 3.3, 7));
        assert!(!bad.passed);
        assert_eq!(bad.bad_per_arm, vec![7, 0]);
        assert!(bad.override_reason.unwrap().contains("[7, 0] faulty"));
    }
}
