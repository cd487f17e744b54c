//! Calibration protocols: what a session asks of the user (definitions in `sessions/*.toml`) and
//! the pure state machines that run them — donning checklist, MVC calibration, cue-based
//! collection. Engines take time as an input (`now`, from the stream's sample clock or a test),
//! never read a clock themselves, so a whole session is tested in microseconds.

pub mod builtin;
pub mod cue;
pub mod definition;
pub mod donning;
pub mod motion_runner;
pub mod plan;
pub mod runner;

pub use cue::{CueEngine, CueEvent, CueInput, CuePhase, EngineConfig};
pub use definition::{GestureSelection, PlanOrder, Protocol, ProtocolKind, Timing};
pub use plan::{PlannedTrial, build_plan};
