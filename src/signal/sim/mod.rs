//! Simulated bimanual HD-EMG sleeves: a documented physiological and electrical model, not canned
//! data. See `docs/SIMULATION.md` for the model and where each number comes from.
//!
//! - [`anatomy`]: forearm muscles, where their bellies lie under the sleeve and how deep.
//! - [`participant`]: which muscles each gesture recruits on each arm of a given person, and how
//!   much residual capacity each muscle has (the default participant follows the paper's user).
//! - [`donning`]: one day's placement of the sleeve (shift, twist, contact impedances, bad contacts).
//! - [`day`]: the participant's sleeves on a given day (the same donning for every run that day).
//! - [`sleeves`]: the generator, a [`crate::signal::SignalSource`] at 4 kHz × 256 channels.

pub mod anatomy;
pub mod day;
pub mod donning;
pub mod participant;
pub mod sleeves;

pub use day::{day_config, day_sleeves, prefetched_sleeves};
pub use donning::{BadChannel, BadKind, Donning};
pub use participant::{AttemptVariability, Participant};
pub use sleeves::{ArmCommand, SimControl, SimulatedSleeves, SleevesConfig};
