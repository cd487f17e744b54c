//! The simulated participant and the study: following the cues of a calibration session
//! (reaction time, effort variation, occasional lapses), attempting Motion Test cues, piloting
//! the robot through a task as a scripted user (`pilot`), and the twelve-day deployment in
//! silico (`deployment`) with its practice, fatigue, sleeve wear and questionnaire models.

pub mod contacts;
pub mod cue_follower;
pub mod deployment;
pub mod motion_follower;
pub mod outcome;
pub mod pilot;
pub mod practice;
pub mod schedule;
pub mod stream_time;
pub mod task_pilot;
pub mod usual;
pub mod wear;
pub mod workload;

pub use cue_follower::{CueFollower, FollowerConfig};
pub use deployment::{StudyConfig, StudyError, StudyEvent, StudyProtocols, run_study};
pub use motion_follower::MotionFollower;
pub use outcome::{DayOutcome, StudyOutcome, Summary, TaskOutcome};
pub use pilot::{AxisGoal, Intent, PilotConfig, ScriptedPilot};
pub use stream_time::{STREAM_LEAD_S, StreamTime};
pub use task_pilot::TaskPilot;
