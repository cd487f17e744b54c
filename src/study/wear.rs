//! The sleeves during a day of wear: the morning's donning, then what moves them.
//!
//! - **Sleeve shift**: arm movement, transfers and spasms move a fabric sleeve on the forearm.
//!   Shifts arrive as a Poisson process, 1.0 per hour of wear (the paper reports a median of two
//!   recalibrations a day, mostly after sleeve shift; the rate assumed days of about two hours of
//!   wear, but a simulated day of two collection sessions and two or three tasks is about 45 min
//!   of wear, so it sees about 0.75 shifts — one reason recalibrations are rarer here); each
//!   moves one sleeve by Gaussian fractions of the 15 mm pitch (σ 0.3 around, 0.2 along, 2°
//!   twist) — a little less than a fresh donning's spread.
//! - **Creep**: between shifts a worn sleeve slowly slides and turns (skin stretch with small
//!   arm movements, sweat): the simulated sleeves' own Brownian walk
//!   ([`CREEP_AROUND_MM_PER_SQRT_H`], [`CREEP_ALONG_MM_PER_SQRT_H`] — RMS mm after an hour),
//!   carried from one activity to the next here. A source starts each activity where the day's
//!   wear has left the sleeve and walks on from there; the increment between two activities'
//!   starts is drawn afresh with the walk's variance for the worn time (the same distribution of
//!   start positions as one continuous walk, not the same path).
//! - **Impedance change**: sweat and drying change contact impedance: 0.4 events per hour, each
//!   multiplying one sleeve's impedances by a common log-normal factor (σ_ln 0.3) and a
//!   per-electrode one (σ_ln 0.2), with one electrode in ten lifting (×4).
//!
//! What happened to each sleeve since its arm's model was last calibrated is kept, so the
//! researcher's recalibration can name the reason as the paper's researchers did by looking at
//! the sleeves: shift events, or creep that has moved a sleeve at least [`VISIBLE_MOVE_MM`] from
//! where it was at the calibration. An impedance change cannot be seen on the sleeve: the
//! researcher names it from the contact re-check's rest RMS ([`super::contacts`]); the counts
//! here are the simulation's ground truth, for analysis. A recalibration accounts only for the
//! arms whose new model was accepted: a sleeve whose arm still decodes with the earlier model
//! keeps its record.

use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal, Poisson};
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::signal::Arm;
use crate::signal::layout::ELECTRODE_PITCH_MM;
use crate::signal::sim::Donning;
use crate::signal::sim::sleeves::{CREEP_ALONG_MM_PER_SQRT_H, CREEP_AROUND_MM_PER_SQRT_H};

/// Sleeve shifts per hour of wear.
pub const SHIFTS_PER_HOUR: f64 = 1.0;
/// Impedance changes per hour of wear.
pub const IMPEDANCE_CHANGES_PER_HOUR: f64 = 0.4;
/// A sleeve that has moved this far since the calibration is seen to have shifted, mm (a third
/// of the 15 mm pitch: the sleeve's edge against the skin mark of the morning's donning).
pub const VISIBLE_MOVE_MM: f64 = 5.0;

/// The day's sleeves and what moved them.
#[derive(Debug, Clone)]
pub struct Wear {
    pub donning: Donning,
    /// Hours worn today.
    pub hours: f64,
    /// Shift events per sleeve (indexed by [`Arm::index`]) since its arm's last calibration.
    pub shifts: [u32; 2],
    /// Impedance changes per sleeve since its arm's last calibration.
    pub impedance_changes: [u32; 2],
    /// Each sleeve's (around, along) placement at its arm's last calibration, mm.
    calibrated_at_mm: [(f64, f64); 2],
    rng: Xoshiro256PlusPlus,
    /// Creep's own stream, so that adding it left the shift and impedance draws as they were.
    rng_creep: Xoshiro256PlusPlus,
}

impl Wear {
    /// The morning's donning.
    pub fn don(donning: Donning, seed: u64) -> Self {
        let mut w = Wear {
            donning,
            hours: 0.0,
            shifts: [0; 2],
            impedance_changes: [0; 2],
            calibrated_at_mm: [(0.0, 0.0); 2],
            rng: Xoshiro256PlusPlus::seed_from_u64(seed ^ 0x5ee_e5ee),
            rng_creep: Xoshiro256PlusPlus::seed_from_u64(seed ^ 0xc4ee_9c4e),
        };
        w.calibrated(&Arm::BOTH);
        w
    }

    /// `seconds` more of wear: draws and applies the shifts and impedance changes.
    pub fn wear(&mut self, seconds: f64) {
        if !(seconds.is_finite() && seconds > 0.0) {
            return;
        }
        let h = seconds / 3600.0;
        self.hours += h;
        self.creep(h);
        for _ in 0..events(&mut self.rng, SHIFTS_PER_HOUR * h) {
            self.shift();
        }
        for _ in 0..events(&mut self.rng, IMPEDANCE_CHANGES_PER_HOUR * h) {
            self.change_impedance();
        }
    }

    /// New models of `arms` decode from now: what happened to their sleeves is accounted for.
    pub fn calibrated(&mut self, arms: &[Arm]) {
        for arm in arms {
            let i = arm.index();
            self.shifts[i] = 0;
            self.impedance_changes[i] = 0;
            let p = &self.donning.placement[i];
            self.calibrated_at_mm[i] = (p.around_mm, p.along_mm);
        }
    }

    /// Whether a sleeve has visibly moved since its arm's last calibration: a shift, or creep of
    /// at least [`VISIBLE_MOVE_MM`].
    pub fn sleeve_moved(&self) -> bool {
        self.shifts.iter().any(|&n| n > 0) || self.moved_since_calibration_mm() >= VISIBLE_MOVE_MM
    }

    /// How far the sleeve that moved most has gone since its arm's last calibration, mm.
    pub fn moved_since_calibration_mm(&self) -> f64 {
        self.calibrated_at_mm
            .iter()
            .zip(&self.donning.placement)
            .map(|(&(around, along), p)| (p.around_mm - around).hypot(p.along_mm - along))
            .fold(0.0, f64::max)
    }

    /// `hours` of creep on both sleeves: a Brownian increment, independent per sleeve.
    fn creep(&mut self, hours: f64) {
        let k = hours.sqrt();
        let around = Normal::new(0.0, CREEP_AROUND_MM_PER_SQRT_H * k).expect("finite sigma");
        let along = Normal::new(0.0, CREEP_ALONG_MM_PER_SQRT_H * k).expect("finite sigma");
        for p in &mut self.donning.placement {
            p.around_mm += around.sample(&mut self.rng_creep);
            p.along_mm += along.sample(&mut self.rng_creep);
        }
    }

    fn shift(&mut self) {
        let arm = self.rng.random_range(0..2);
        let n = |s: f64| Normal::new(0.0, s).expect("finite sigma");
        let p = &mut self.donning.placement[arm];
        p.around_mm += n(0.3 * ELECTRODE_PITCH_MM).sample(&mut self.rng);
        p.along_mm += n(0.2 * ELECTRODE_PITCH_MM).sample(&mut self.rng);
        p.twist_rad += n(2f64.to_radians()).sample(&mut self.rng);
        self.shifts[arm] += 1;
    }

    fn change_impedance(&mut self) {
        let arm = self.rng.random_range(0..2);
        let common: f64 = Normal::new(0.0, 0.3)
            .expect("finite sigma")
            .sample(&mut self.rng);
        let each = Normal::<f64>::new(0.0, 0.2).expect("finite sigma");
        for z in &mut self.donning.placement[arm].impedance_kohm {
            let lift = if self.rng.random::<f64>() < 0.1 {
                4.0
            } else {
                1.0
            };
            *z *= (common + each.sample(&mut self.rng)).exp() * lift;
        }
        self.impedance_changes[arm] += 1;
    }
}

fn events(rng: &mut Xoshiro256PlusPlus, mean: f64) -> u32 {
    if mean <= 0.0 {
        return 0;
    }
    Poisson::new(mean).map_or(0, |p| p.sample(rng) as u32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shifts_arrive_at_the_documented_rate_and_move_the_sleeve() {
        let mut w = Wear::don(Donning::nominal(), 3);
        let mut total = 0;
        for _ in 0..2000 {
            w.wear(3600.0);
            total += w.shifts.iter().sum::<u32>();
            w.calibrated(&Arm::BOTH);
        }
        // Poisson mean 1.0 per hour: 2000 ± 3·√2000
        assert!((total as f64 - 2000.0).abs() < 135.0, "{total}");
        let moved = w.donning.placement.iter().any(|p| p.around_mm != 0.0);
        assert!(moved);
        assert!(w.hours > 1999.0);
    }

    #[test]
    fn creep_walks_on_across_activities_at_the_sleeves_rate() {
        // 300 days of three hours worn in 20-minute steps: after three hours the RMS
        // displacement of a Brownian walk is rate · √3
        let (mut sq_around, mut sq_along, mut n) = (0.0, 0.0, 0.0);
        for day in 0..300 {
            let mut w = Wear::don(Donning::nominal(), day);
            for _ in 0..9 {
                w.creep(1.0 / 3.0);
            }
            for p in &w.donning.placement {
                sq_around += p.around_mm * p.around_mm;
                sq_along += p.along_mm * p.along_mm;
                n += 1.0;
            }
        }
        let rms = |sq: f64| (sq / n).sqrt();
        let want_around = CREEP_AROUND_MM_PER_SQRT_H * 3f64.sqrt();
        let want_along = CREEP_ALONG_MM_PER_SQRT_H * 3f64.sqrt();
        // 600 sleeves: the RMS's relative standard error is about 1/√(2·600) ≈ 3 %
        assert!(
            (rms(sq_around) / want_around - 1.0).abs() < 0.1,
            "{}",
            rms(sq_around)
        );
        assert!(
            (rms(sq_along) / want_along - 1.0).abs() < 0.1,
            "{}",
            rms(sq_along)
        );
        // wearing moves them too: the walk is part of wear, not only of this helper
        let mut w = Wear::don(Donning::nominal(), 1);
        w.wear(600.0);
        assert!(w.donning.placement.iter().all(|p| p.around_mm != 0.0));
    }

    #[test]
    fn creep_beyond_a_third_of_a_pitch_is_seen_as_a_shift_until_the_next_calibration() {
        let mut w = Wear::don(Donning::nominal(), 11);
        assert!(!w.sleeve_moved());
        w.donning.placement[1].around_mm += 4.0;
        assert!(!w.sleeve_moved(), "4 mm is not visible");
        w.donning.placement[1].along_mm += 3.0;
        assert!(w.sleeve_moved(), "5 mm is");
        assert!((w.moved_since_calibration_mm() - 5.0).abs() < 1e-12);
        // a recalibration whose left model alone was accepted leaves the right sleeve's record
        w.calibrated(&[Arm::Left]);
        assert!(
            w.sleeve_moved(),
            "the right arm still decodes with the earlier model"
        );
        w.calibrated(&[Arm::Right]);
        assert!(!w.sleeve_moved());
        assert_eq!(w.moved_since_calibration_mm(), 0.0);
    }

    #[test]
    fn shifts_and_impedance_changes_are_counted_on_the_sleeve_they_hit() {
        let mut w = Wear::don(Donning::nominal(), 5);
        for _ in 0..200 {
            w.wear(3600.0);
        }
        assert!(w.shifts.iter().all(|&n| n > 50), "{:?}", w.shifts);
        assert!(w.impedance_changes.iter().all(|&n| n > 20));
        w.calibrated(&[Arm::Right]);
        assert_eq!(w.shifts[Arm::Right.index()], 0);
        assert!(w.shifts[Arm::Left.index()] > 50 && w.impedance_changes[Arm::Left.index()] > 20);
    }
}
