//! Shared autonomy (paper 001 §5; paper 000): assistance layered on the user's gesture commands.
//! The user keeps authority: autonomy adds to, gates or scales what the user commands and never
//! moves the robot on its own while the safety layer is not live.
//!
//! | module | holds |
//! |---|---|
//! | [`condition`] | which assistance a task trial ran with (teleop, align, room, align+room, auto-mode) |
//! | [`collision`] | the always-on LiDAR collision monitor (stop / slow-down zones, time to collision) |
//! | [`navigate`] | occupancy map of the home, room goals, path planning, gated path following |
//! | [`align`] | simulated open-vocabulary detector, alignment IK, confidence-weighted blending |
//! | [`modeswitch`] | demonstrations, features, RBF SVM (LIBSVM) and automatic mode switching |

pub mod align;
pub mod assist;
pub mod collision;
pub mod condition;
pub mod modeswitch;
pub mod navigate;

pub use assist::{AssistStats, AssistView, GuardHold, SharedAutonomy};
pub use condition::Condition;
