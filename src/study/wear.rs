//! The sleeves during a day of wear: the morning's donning, then what moves them.
//!
//! - **Sleeve shift**: arm movement, transfers and spasms move a fabric sleeve on the forearm.
//!   Shifts arrive as a Poisson process, 1.0 per hour of wear (the paper reports a median of two
//!   recalibrations a day, mostly after sleeve shift; the rate assumed days of about two hours of
//!   wear, but a simulated day of two collection sessions and two or three tasks is about 45 min
//!   of wear, so it sees about 0.75 shifts — one reason recalibrations are rarer here); each
//!   moves one sleeve by Gaussian fractions of the 15 mm pitch (σ 0.3 around, 0.2 along, 2°
//!   twist) — a little less than a fresh donning's spread.
//! - **Impedance change**: sweat and drying change contact impedance: 0.4 events per hour, each
//!   multiplying one sleeve's impedances by a common log-normal factor (σ_ln 0.3) and a
//!   per-electrode one (σ_ln 0.2), with one electrode in ten lifting (×4).
//!
//! What happened since the last calibration is kept, so the researcher's recalibration can name
//! the reason as the paper's researchers did by looking at the sleeves.

use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal, Poisson};
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::signal::layout::ELECTRODE_PITCH_MM;
use crate::signal::sim::Donning;

/// Sleeve shifts per hour of wear.
pub const SHIFTS_PER_HOUR: f64 = 1.0;
/// Impedance changes per hour of wear.
pub const IMPEDANCE_CHANGES_PER_HOUR: f64 = 0.4;

/// The day's sleeves and what moved them.
#[derive(Debug, Clone)]
pub struct Wear {
    pub donning: Donning,
    /// Hours worn today.
    pub hours: f64,
    /// Since the last calibration.
    pub shifts: u32,
    pub impedance_changes: u32,
    rng: Xoshiro256PlusPlus,
}

impl Wear {
    /// The morning's donning.
    pub fn don(donning: Donning, seed: u64) -> Self {
        Wear {
            donning,
            hours: 0.0,
            shifts: 0,
            impedance_changes: 0,
            rng: Xoshiro256PlusPlus::seed_from_u64(seed ^ 0x5ee_e5ee),
        }
    }

    /// `seconds` more of wear: draws and applies the shifts and impedance changes.
    pub fn wear(&mut self, seconds: f64) {
        if !(seconds.is_finite() && seconds > 0.0) {
            return;
        }
        let h = seconds / 3600.0;
        self.hours += h;
        for _ in 0..events(&mut self.rng, SHIFTS_PER_HOUR * h) {
            self.shift();
        }
        for _ in 0..events(&mut self.rng, IMPEDANCE_CHANGES_PER_HOUR * h) {
            self.change_impedance();
        }
    }

    /// The researcher recalibrated: what happened so far is accounted for.
    pub fn calibrated(&mut self) {
        self.shifts = 0;
        self.impedance_changes = 0;
    }

    fn shift(&mut self) {
        let arm = self.rng.random_range(0..2);
        let n = |s: f64| Normal::new(0.0, s).expect("finite sigma");
        let p = &mut self.donning.placement[arm];
        p.around_mm += n(0.3 * ELECTRODE_PITCH_MM).sample(&mut self.rng);
        p.along_mm += n(0.2 * ELECTRODE_PITCH_MM).sample(&mut self.rng);
        p.twist_rad += n(2f64.to_radians()).sample(&mut self.rng);
        self.shifts += 1;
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
        self.impedance_changes += 1;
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
            total += w.shifts;
            w.calibrated();
        }
        // Poisson mean 1.0 per hour: 2000 ± 3·√2000
        assert!((total as f64 - 2000.0).abs() < 135.0, "{total}");
        let moved = w.donning.placement.iter().any(|p| p.around_mm != 0.0);
        assert!(moved);
        assert!(w.hours > 1999.0);
    }
}
