//! The donning checklist: the clinician confirms each step of putting the sleeves on, then an
//! automatic contact check judges every electrode from the signal at rest. Collection may start
//! only when the check passes, or when the clinician overrides it with a recorded reason.

use serde::{Deserialize, Serialize};

use crate::signal::quality::ContactVerdict;
use crate::signal::{Arm, CHANNELS_PER_ARM};

/// A step of putting the sleeves on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ChecklistItem {
    SleeveOn,
    ZipperClosed,
    VelcroStraps,
    ElectrodesWiped,
    HeadstageConnected,
}

impl ChecklistItem {
    pub const ALL: [ChecklistItem; 5] = [
        ChecklistItem::SleeveOn,
        ChecklistItem::ZipperClosed,
        ChecklistItem::VelcroStraps,
        ChecklistItem::ElectrodesWiped,
        ChecklistItem::HeadstageConnected,
    ];

    /// What the clinician checks.
    pub fn text(self) -> &'static str {
        match self {
            ChecklistItem::SleeveOn => "Sleeve on each forearm, electrodes on the skin",
            ChecklistItem::ZipperClosed => "Zipper closed",
            ChecklistItem::VelcroStraps => "Three Velcro straps snug on each sleeve",
            ChecklistItem::ElectrodesWiped => "Electrodes wiped with alcohol",
            ChecklistItem::HeadstageConnected => "Headstages connected",
        }
    }
}

/// Gate settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DonningConfig {
    /// Most electrodes per arm that may be faulty for the check to pass (of 128).
    pub max_bad_per_arm: usize,
    /// Quality spans (0.5 s each from the monitor) the check gathers before judging.
    pub spans: usize,
}

impl Default for DonningConfig {
    fn default() -> Self {
        DonningConfig {
            max_bad_per_arm: 6,
            spans: 6,
        }
    }
}

/// Where the gate stands.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", tag = "state")]
pub enum Gate {
    /// Some checklist steps are not confirmed.
    ChecklistIncomplete,
    /// Confirmed; gathering `have` of `need` quality spans at rest.
    Checking {
        have: usize,
        need: usize,
    },
    Passed,
    Failed {
        bad_per_arm: Vec<usize>,
    },
    Overridden {
        bad_per_arm: Vec<usize>,
        reason: String,
    },
}

impl Gate {
    /// May collection start?
    pub fn allows_collection(&self) -> bool {
        matches!(self, Gate::Passed | Gate::Overridden { .. })
    }
}

/// The donning checklist and contact check of one donning.
#[derive(Debug, Clone, PartialEq)]
pub struct DonningCheck {
    config: DonningConfig,
    confirmed: Vec<ChecklistItem>,
    spans: Vec<Vec<ContactVerdict>>,
    verdicts: Vec<ContactVerdict>,
    gate: Gate,
}

impl DonningCheck {
    pub fn new(config: DonningConfig) -> Self {
        DonningCheck {
            config,
            confirmed: Vec::new(),
            spans: Vec::new(),
            verdicts: Vec::new(),
            gate: Gate::ChecklistIncomplete,
        }
    }

    pub fn gate(&self) -> &Gate {
        &self.gate
    }

    pub fn is_confirmed(&self, item: ChecklistItem) -> bool {
        self.confirmed.contains(&item)
    }

    /// Per-channel verdict of the check (majority over its spans); empty before it has judged.
    pub fn verdicts(&self) -> &[ContactVerdict] {
        &self.verdicts
    }

    /// Ticks a step off (or on again); a change restarts the contact check.
    pub fn toggle(&mut self, item: ChecklistItem) {
        if let Some(i) = self.confirmed.iter().position(|c| *c == item) {
            self.confirmed.remove(i);
        } else {
            self.confirmed.push(item);
        }
        self.restart_check();
    }

    /// Starts the contact check again (after the clinician fixed a contact).
    pub fn restart_check(&mut self) {
        self.spans.clear();
        self.verdicts.clear();
        self.gate = if ChecklistItem::ALL
            .iter()
            .all(|i| self.confirmed.contains(i))
        {
            Gate::Checking {
                have: 0,
                need: self.config.spans,
            }
        } else {
            Gate::ChecklistIncomplete
        };
    }

    /// One span's verdicts from the monitor. Counted only while checking.
    pub fn on_quality(&mut self, verdicts: &[ContactVerdict]) {
        let Gate::Checking { need, .. } = self.gate else {
            return;
        };
        self.spans.push(verdicts.to_vec());
        if self.spans.len() < need {
            self.gate = Gate::Checking {
                have: self.spans.len(),
                need,
            };
            return;
        }
        // A channel's verdict is its most frequent one over the spans (ties: the worse, i.e. not ok).
        let n = verdicts.len();
        self.verdicts = (0..n)
            .map(|ch| {
                let mut counts: Vec<(ContactVerdict, usize)> = Vec::new();
                for s in &self.spans {
                    let v = s.get(ch).copied().unwrap_or(ContactVerdict::Invalid);
                    match counts.iter_mut().find(|(k, _)| *k == v) {
                        Some((_, c)) => *c += 1,
                        None => counts.push((v, 1)),
                    }
                }
                counts.sort_by_key(|(v, c)| (std::cmp::Reverse(*c), *v == ContactVerdict::Ok));
                counts[0].0
            })
            .collect();
        let bad = self.bad_per_arm();
        self.gate = if bad.iter().all(|b| *b <= self.config.max_bad_per_arm) {
            Gate::Passed
        } else {
            Gate::Failed { bad_per_arm: bad }
        };
    }

    /// Faulty electrodes per arm in the judged verdicts.
    pub fn bad_per_arm(&self) -> Vec<usize> {
        self.verdicts
            .chunks(CHANNELS_PER_ARM)
            .map(|a| a.iter().filter(|v| **v != ContactVerdict::Ok).count())
            .collect()
    }

    /// Lets collection start despite a failed check. The reason is required and recorded.
    pub fn override_gate(&mut self, reason: &str) -> Result<(), &'static str> {
        let reason = reason.trim();
        if reason.is_empty() {
            return Err("an override needs a reason");
        }
        match &self.gate {
            Gate::Failed { bad_per_arm } => {
                self.gate = Gate::Overridden {
                    bad_per_arm: bad_per_arm.clone(),
                    reason: reason.to_string(),
                };
                Ok(())
            }
            _ => Err("only a failed contact check can be overridden"),
        }
    }
}

/// The arm of channel `ch` of a two-sleeve stream.
pub fn arm_of(ch: usize) -> Arm {
    if ch < CHANNELS_PER_ARM {
        Arm::Left
    } else {
        Arm::Right
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn confirm_all(d: &mut DonningCheck) {
        for i in ChecklistItem::ALL {
            d.toggle(i);
        }
    }

    #[test]
    fn the_gate_opens_only_after_the_checklist_and_a_good_contact_check() {
        let mut d = DonningCheck::new(DonningConfig::default());
        d.on_quality(&[ContactVerdict::Ok; 256]);
        assert_eq!(*d.gate(), Gate::ChecklistIncomplete);
        confirm_all(&mut d);
        let mut v = vec![ContactVerdict::Ok; 256];
        v[3] = ContactVerdict::Dead;
        for _ in 0..5 {
            d.on_quality(&v);
        }
        assert_eq!(*d.gate(), Gate::Checking { have: 5, need: 6 });
        d.on_quality(&v);
        assert_eq!(*d.gate(), Gate::Passed);
        assert_eq!(d.bad_per_arm(), vec![1, 0]);
        assert!(d.gate().allows_collection());
        // unticking a step closes the gate again
        d.toggle(ChecklistItem::ZipperClosed);
        assert_eq!(*d.gate(), Gate::ChecklistIncomplete);
    }

    #[test]
    fn a_failed_check_needs_a_reason_to_override() {
        let mut d = DonningCheck::new(DonningConfig {
            max_bad_per_arm: 2,
            spans: 2,
        });
        confirm_all(&mut d);
        let mut v = vec![ContactVerdict::Ok; 256];
        v[130..134].fill(ContactVerdict::Noisy);
        d.on_quality(&v);
        // a transient fault in one span only is outvoted? (2 spans: tie goes to the fault)
        d.on_quality(&v);
        assert_eq!(
            *d.gate(),
            Gate::Failed {
                bad_per_arm: vec![0, 4]
            }
        );
        assert!(!d.gate().allows_collection());
        assert!(d.override_gate("  ").is_err());
        d.override_gate("right sleeve seam, rechecked by hand")
            .unwrap();
        assert!(d.gate().allows_collection());
        assert_eq!(arm_of(130), Arm::Right);
    }
}
