//! Live control sessions: the threads that run electrode → robot, and what they report.
//!
//! ```text
//!  acquisition thread ── Window ──▶ decoder thread (per arm: classifier → EMA → gate → vote)
//!                                      │ Stride {decisions, stream time, decode µs}
//!                                      ▼
//!                                   control thread: Controller (slots, chord, safety)
//!                                      → MotionSpeeds → Robot::command / stop
//!                                      → Robot::advance_to (100 Hz physics)
//!                                      → task criterion, pilot (simulated user) → sleeves
//!                                      → stall watch (commands without motion: a cue)
//!                                      │ LiveUpdate (snapshots ≤ 30 Hz, trial record)
//!                                      ▼
//!                                   TUI / headless printer
//! ```
//!
//! Two time bases: **paced** (the TUI: an injected clock, real time or scaled; the watchdog
//! runs on that clock, so a stalled stream stops the robot) and **lockstep** (headless: session
//! time is the stream's sample clock and everything runs as fast as the machine allows,
//! deterministic from the seeds).

pub mod bench;
pub mod runner;
pub mod snapshot;
pub mod stall;

pub use runner::{LiveCommand, LiveError, LiveRunner, LiveSetup, LiveUpdate, TimeBase};
pub use snapshot::{ArmView, LiveSnapshot};
