//! The simulated participant: following the cues of a calibration session (reaction time,
//! effort variation, occasional lapses), attempting Motion Test cues, and piloting the robot
//! through a task as a scripted user (`pilot`). The twelve-day study comes later.

pub mod cue_follower;
pub mod motion_follower;
pub mod pilot;
pub mod task_pilot;

pub use cue_follower::{CueFollower, FollowerConfig};
pub use motion_follower::MotionFollower;
pub use pilot::{AxisGoal, Intent, PilotConfig, ScriptedPilot};
pub use task_pilot::TaskPilot;
