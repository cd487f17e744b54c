//! myoteleop: HD-EMG calibration and supervised gesture control of an assistive mobile manipulator.
//!
//! The library is the whole product except the terminal: signal acquisition and processing,
//! and (in later modules) protocols, learning, control, robot simulation and records.
//! Nothing here draws to or reads from a terminal; `tui` is a thin shell over this core.

pub mod autonomy;
pub mod cli;
pub mod clock;
pub mod config_file;
pub mod control;
pub mod gesture;
pub mod learn;
pub mod live;
pub mod paths;
pub mod profile;
pub mod protocol;
pub mod review;
pub mod robot;
pub mod signal;
pub mod store;
pub mod study;
pub mod tui;
pub mod worker;
