//! Where a screen's stream comes from. The monitor gets its source from the launcher; every other
//! screen that needs a stream (the donning check, a session) opens a fresh one from this spec.

use std::path::PathBuf;

use crate::signal::SignalSource;
use crate::signal::open::{FileSpec, open_file};
use chrono::NaiveDate;

use crate::signal::sim::{SimControl, SimulatedSleeves, day_config};

/// A source the TUI can open as often as it needs.
#[derive(Debug, Clone, PartialEq)]
pub enum SourceSpec {
    /// The simulated sleeves on a simulated participant.
    Sim {
        seed: u64,
        /// With the demo's faulty contacts.
        faults: bool,
        mains_hz: f64,
    },
    /// A recording, replayed in real time.
    File(FileSpec),
}

impl SourceSpec {
    /// Opens a new stream for the clinic day `date`; with the simulated sleeves also their
    /// control handle. The simulated participant wears the day's donning (`sim::day_config`),
    /// the same the CLI's `collect`, `motion-test` and `live` use, so models trained from either
    /// decode the other's streams.
    pub fn open(
        &self,
        date: NaiveDate,
    ) -> anyhow::Result<(Box<dyn SignalSource>, Option<SimControl>)> {
        match self {
            SourceSpec::Sim {
                seed,
                faults,
                mains_hz,
            } => {
                let mut cfg = day_config(*seed, date, *mains_hz);
                if *faults {
                    cfg.donning = cfg.donning.clone().with_demo_faults(*seed);
                }
                let sleeves = SimulatedSleeves::new(cfg)?;
                let control = sleeves.control();
                Ok((Box::new(sleeves), Some(control)))
            }
            SourceSpec::File(spec) => Ok((open_file(spec)?, None)),
        }
    }

    /// The seed of the simulated participant, if simulated.
    pub fn sim_seed(&self) -> Option<u64> {
        match self {
            SourceSpec::Sim { seed, .. } => Some(*seed),
            SourceSpec::File(_) => None,
        }
    }

    /// A recording at `path` with its format taken from the extension.
    pub fn file(path: impl Into<PathBuf>) -> Self {
        SourceSpec::File(FileSpec {
            path: path.into(),
            format: None,
            channels: None,
            rate_hz: None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sim_spec_opens_fresh_two_sleeve_streams() {
        let spec = SourceSpec::Sim {
            seed: 3,
            faults: true,
            mains_hz: 50.0,
        };
        let day: NaiveDate = "2026-12-16".parse().unwrap();
        let (a, ctl) = spec.open(day).unwrap();
        let (b, _) = spec.open(day).unwrap();
        assert_eq!(a.info().n_channels, 256);
        assert_eq!(a.info(), b.info());
        assert!(ctl.is_some());
        assert!(SourceSpec::file("/nonexistent.rhd").open(day).is_err());
    }
}
