//! Where a screen's stream comes from. The monitor gets its source from the launcher; every other
//! screen that needs a stream (the donning check, a session) opens a fresh one from this spec.

use std::path::PathBuf;

use crate::signal::SignalSource;
use crate::signal::open::{FileSpec, open_file};
use crate::signal::sim::{Donning, SimControl, SimulatedSleeves, SleevesConfig};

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
    /// Opens a new stream; with the simulated sleeves also their control handle.
    pub fn open(&self) -> anyhow::Result<(Box<dyn SignalSource>, Option<SimControl>)> {
        match self {
            SourceSpec::Sim {
                seed,
                faults,
                mains_hz,
            } => {
                let mut cfg = SleevesConfig::demo(*seed);
                cfg.mains_hz = *mains_hz;
                if *faults {
                    cfg.donning = Donning::random(*seed).with_demo_faults(*seed);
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
        let (a, ctl) = spec.open().unwrap();
        let (b, _) = spec.open().unwrap();
        assert_eq!(a.info().n_channels, 256);
        assert_eq!(a.info(), b.info());
        assert!(ctl.is_some());
        assert!(SourceSpec::file("/nonexistent.rhd").open().is_err());
    }
}
