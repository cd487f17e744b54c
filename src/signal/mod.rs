//! HD-EMG signals: where samples come from (sources), how they are cleaned (filters),
//! cut into windows and turned into per-channel RMS heatmaps, and how each electrode's
//! contact is judged.

pub mod acquisition;
pub mod amplifier;
pub mod effort;
pub mod error;
pub mod filter;
pub mod intan;
pub mod layout;
pub mod open;
pub mod pipeline;
pub mod prefetch;
pub mod quality;
pub mod raw;
pub mod rest_check;
pub mod sim;
pub mod source;
pub mod window;

pub use error::SignalError;
pub use layout::{Arm, CHANNELS_PER_ARM, GRID_COLS, GRID_ROWS};
pub use source::{SignalSource, StreamInfo};
