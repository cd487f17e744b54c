//! The simulated participant's sleeves on a given day: the same person every day (the seed),
//! donned afresh each day (the seed mixed with the date), so every session, Motion Test and live
//! trial of one day — from the CLI or the TUI — sees the same electrode placement, and the next
//! day a different one.

use chrono::NaiveDate;

use super::donning::Donning;
use super::sleeves::{SimControl, SimulatedSleeves, SleevesConfig};
use crate::signal::SignalSource;
use crate::signal::error::SignalError;
use crate::signal::prefetch::Prefetched;

/// The donning seed of `date` for participant `seed`.
pub fn day_donning_seed(seed: u64, date: NaiveDate) -> u64 {
    seed ^ date
        .to_string()
        .bytes()
        .fold(0u64, |h, b| h.wrapping_mul(31).wrapping_add(b as u64))
}

/// The configuration of participant `seed`'s sleeves on `date`.
pub fn day_config(seed: u64, date: NaiveDate, mains_hz: f64) -> SleevesConfig {
    let mut cfg = SleevesConfig::demo(seed);
    cfg.mains_hz = mains_hz;
    cfg.donning = Donning::random(day_donning_seed(seed, date));
    cfg
}

/// The day's sleeves as a source synthesised one 40 ms chunk ahead on its own thread, and the
/// handle that steers the simulated participant.
pub fn day_sleeves(
    seed: u64,
    date: NaiveDate,
    mains_hz: f64,
) -> Result<(Box<dyn SignalSource>, SimControl), SignalError> {
    prefetched_sleeves(day_config(seed, date, mains_hz))
}

/// Sleeves of any configuration as a source synthesised one 40 ms chunk ahead on its own
/// thread (so a run's pace never waits on synthesis), and the handle that steers them.
pub fn prefetched_sleeves(
    cfg: SleevesConfig,
) -> Result<(Box<dyn SignalSource>, SimControl), SignalError> {
    let s = SimulatedSleeves::new(cfg)?;
    let control = s.control();
    let s: Box<dyn SignalSource> = Box::new(Prefetched::new(Box::new(s), 160)?);
    Ok((s, control))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_day_one_donning_and_the_next_day_another() {
        let d1: NaiveDate = "2026-12-14".parse().expect("date");
        let d2: NaiveDate = "2026-12-15".parse().expect("date");
        assert_eq!(
            day_config(7, d1, 60.0).donning,
            day_config(7, d1, 60.0).donning
        );
        assert_ne!(
            day_config(7, d1, 60.0).donning,
            day_config(7, d2, 60.0).donning
        );
        assert_eq!(day_config(7, d1, 50.0).mains_hz, 50.0);
    }
}
