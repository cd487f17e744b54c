//! What the live screen shows, sent by the control thread: plain data, cheap to clone.

use crate::autonomy::AssistView;
use crate::control::{Binding, CommandSlot, ContactReference, Mode, SafetyState};
use crate::gesture::Gesture;
use crate::robot::drawing::Footprint;
use crate::robot::{DepthImage, LinkPoses, RobotState};
use crate::signal::Arm;

/// One hand's decoder output.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmView {
    pub arm: Arm,
    pub gesture: Gesture,
    pub confidence: f32,
    pub votes: usize,
}

/// The live session at one instant.
#[derive(Debug, Clone)]
pub struct LiveSnapshot {
    /// Session time, ms.
    pub now_ms: f64,
    pub mode: Mode,
    /// The current mode's gesture → motion bindings.
    pub bindings: Vec<Binding>,
    pub safety: SafetyState,
    pub arms: Vec<ArmView>,
    /// The latest commands, newest last.
    pub recent_commands: Vec<CommandSlot>,
    /// Age of the newest decision, ms (the watchdog trips above the timeout).
    pub decision_age_ms: f64,
    pub decision_timeout_ms: f64,
    /// How long the mode chord has been held, ms.
    pub chord_held_ms: Option<f64>,
    pub mode_switches: u32,
    pub switching_time_s: f64,
    pub robot: RobotState,
    pub links: LinkPoses,
    pub footprints: Vec<Footprint>,
    /// Task id, time since its start, subgoals done / planned (scripted pilot only).
    pub task: Option<TaskView>,
    /// Head and wrist camera depth images, when asked for.
    pub cameras: Option<[DepthImage; 2]>,
    /// Decoder time per stride (both arms), µs.
    pub decode_us: f64,
    /// The base laser's hits, world (x, y) metres, for the map.
    pub lidar_points: Vec<(f64, f64)>,
    /// Predictions in the majority vote (the votes' denominator).
    pub vote_window: usize,
    /// Per arm (left, right), electrodes bad since the day's donning check; above
    /// `control::contact::MAX_NEW_BAD_PER_ARM` the arm's decisions are forced to Rest.
    pub contact_new_bad: [usize; 2],
    /// What `contact_new_bad` counts against: the day's donning check, or none that day.
    pub contact_reference: ContactReference,
    /// The shared autonomy's state (condition, the collision monitor's verdict).
    pub assist: AssistView,
    /// Commanded time since the robot last moved, s ([`crate::live::stall`]); from
    /// [`crate::live::stall::STALL_CUE_S`] on, the screen says something holds it.
    pub no_progress_s: f64,
    /// What the robot reports holding it under the user's command ([`crate::live::stall::robot_holds`]).
    pub robot_holds: Vec<String>,
}

/// The task being done.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskView {
    pub id: String,
    pub criterion: String,
    pub elapsed_s: f64,
    pub time_limit_s: f64,
    pub complete: bool,
    pub subgoals: Option<(usize, usize)>,
}
