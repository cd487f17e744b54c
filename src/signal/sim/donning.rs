//! One donning of the sleeves: where the grid sits on each forearm today and how well each
//! electrode touches the skin.
//!
//! Between donnings a fabric sleeve lands a little differently: it turns around the forearm,
//! slides along it and twists. The paper names sleeve shift as the main reason for recalibration.
//! Shifts are drawn as Gaussian fractions of the 15 mm pitch (σ 0.35 pitch around, 0.25 pitch
//! along, 3° twist), which keeps most donnings within half a pitch as a careful clinician would.
//!
//! Contact impedance of dry-ish gold electrodes wiped with alcohol is log-normal with a median of
//! 50 kΩ (σ_ln 0.35); it sets each channel's electrode noise, mains pickup and drift.

use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::signal::{Arm, CHANNELS_PER_ARM};

/// A faulty contact, to exercise the contact-quality check.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BadKind {
    /// Broken trace or switched-off channel: a flat line.
    Dead,
    /// Electrode offset beyond the amplifier's range: stuck at the rail.
    Saturated,
    /// Lifted electrode: strong broadband noise.
    Noisy,
    /// Very high impedance on one electrode: strong mains pickup.
    Mains,
}

/// One faulty channel of one arm (channel 0–127 on that sleeve).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BadChannel {
    pub arm: Arm,
    pub channel: usize,
    pub kind: BadKind,
}

/// Placement of one sleeve on its forearm.
#[derive(Debug, Clone, PartialEq)]
pub struct Placement {
    /// Rotation around the forearm, mm along the skin (positive towards higher columns).
    pub around_mm: f64,
    /// Slide along the forearm, mm (positive distal).
    pub along_mm: f64,
    /// In-plane twist of the grid, radians.
    pub twist_rad: f64,
    /// Contact impedance of every electrode, kΩ.
    pub impedance_kohm: Vec<f64>,
}

/// Today's donning of both sleeves.
#[derive(Debug, Clone, PartialEq)]
pub struct Donning {
    pub placement: [Placement; 2],
    pub bad_channels: Vec<BadChannel>,
}

/// Median contact impedance, kΩ.
pub const MEDIAN_IMPEDANCE_KOHM: f64 = 50.0;

impl Donning {
    /// Sleeves exactly where the model's anatomy was charted, every impedance at the median.
    pub fn nominal() -> Self {
        let p = Placement {
            around_mm: 0.0,
            along_mm: 0.0,
            twist_rad: 0.0,
            impedance_kohm: vec![MEDIAN_IMPEDANCE_KOHM; CHANNELS_PER_ARM],
        };
        Donning {
            placement: [p.clone(), p],
            bad_channels: Vec::new(),
        }
    }

    /// A random donning (seeded): shift, twist and impedances as documented above, no bad contact.
    pub fn random(seed: u64) -> Self {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed ^ 0xd0_1111_6a11);
        let pitch = crate::signal::layout::ELECTRODE_PITCH_MM;
        let n = |s: f64| Normal::new(0.0, s).expect("finite sigma");
        let ln_z = n(0.35);
        let mut place = || Placement {
            around_mm: n(0.35 * pitch).sample(&mut rng),
            along_mm: n(0.25 * pitch).sample(&mut rng),
            twist_rad: n(3f64.to_radians()).sample(&mut rng),
            impedance_kohm: (0..CHANNELS_PER_ARM)
                .map(|_| MEDIAN_IMPEDANCE_KOHM * ln_z.sample(&mut rng).exp())
                .collect(),
        };
        let left = place();
        let right = place();
        Donning {
            placement: [left, right],
            bad_channels: Vec::new(),
        }
    }

    /// Both sleeves moved further by `around_mm` around and `along_mm` along the forearm: a
    /// sleeve shift on top of this donning, to test how far a model trained before it holds.
    pub fn shifted(mut self, around_mm: f64, along_mm: f64) -> Self {
        for p in &mut self.placement {
            p.around_mm += around_mm;
            p.along_mm += along_mm;
        }
        self
    }

    /// Every contact impedance of both sleeves multiplied by `factor`: sweat drying or a
    /// sleeve loosening raises them all (more electrode noise, hum and drift on every channel),
    /// to test how far a model trained before it holds.
    pub fn with_impedance_factor(mut self, factor: f64) -> Self {
        for p in &mut self.placement {
            for z in &mut p.impedance_kohm {
                *z *= factor;
            }
        }
        self
    }

    /// Adds one faulty contact of each kind at seeded positions on each arm (for demos/tests).
    pub fn with_demo_faults(mut self, seed: u64) -> Self {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed ^ 0x00ba_dc04_7ac7);
        for arm in Arm::BOTH {
            let mut used = Vec::new();
            for kind in [
                BadKind::Dead,
                BadKind::Saturated,
                BadKind::Noisy,
                BadKind::Mains,
            ] {
                // keep faults apart so that one fault is never another's neighbour
                let ch = loop {
                    let c = rng.random_range(0..CHANNELS_PER_ARM);
                    let (r, col) = crate::signal::layout::grid_position(c);
                    if used.iter().all(|&(ur, uc): &(usize, usize)| {
                        r.abs_diff(ur) > 1 || col.abs_diff(uc).min(16 - col.abs_diff(uc)) > 1
                    }) {
                        used.push((r, col));
                        break c;
                    }
                };
                self.bad_channels.push(BadChannel {
                    arm,
                    channel: ch,
                    kind,
                });
            }
        }
        self
    }

    /// The fault on a channel, if any.
    pub fn fault(&self, arm: Arm, channel: usize) -> Option<BadKind> {
        self.bad_channels
            .iter()
            .find(|b| b.arm == arm && b.channel == channel)
            .map(|b| b.kind)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn donnings_are_seeded_and_mostly_within_half_a_pitch() {
        assert_eq!(Donning::random(3), Donning::random(3));
        assert_ne!(Donning::random(3), Donning::random(4));
        let within = (0..200)
            .filter(|s| Donning::random(*s).placement[0].around_mm.abs() < 7.5)
            .count();
        assert!(within > 120 && within < 200, "{within}");
        let d = Donning::nominal().with_demo_faults(1);
        assert_eq!(d.bad_channels.len(), 8);
    }
}
