//! Teleoperation demonstrations: the end effector's pose over time, the goal pose, and the mode
//! the user had selected (paper 000 §III-B). Recorded during live control and by simulated
//! demonstrators; stored by `store` (tree `demonstrations`).

use serde::{Deserialize, Serialize};

/// The label of paper 000: translation-type mode (0) or wrist mode (1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum ModeClass {
    /// Arm+Drive or Arm+Gripper: the end effector's position moves.
    Translation = 0,
    /// Wrist: the end effector's orientation moves.
    Wrist = 1,
}

/// One instant of a demonstration. Quaternions are unit, `[w, x, y, z]`, world frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DemoSample {
    pub t_s: f64,
    pub ee_position_m: [f64; 3],
    pub ee_orientation_wxyz: [f64; 4],
    /// The goal pose at this instant (a live task moves from goal to goal).
    pub goal_position_m: [f64; 3],
    pub goal_orientation_wxyz: [f64; 4],
    pub mode: ModeClass,
}

/// Where a demonstration came from.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub enum DemoSource {
    /// Live control on this robot (a task trial).
    Live,
    /// A simulated demonstrator; the strategy's name.
    Simulated(String),
}

/// One demonstration of one task by one user.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Demonstration {
    pub user: String,
    pub task: String,
    /// Order among this user's demonstrations of this task (0-based).
    pub index: u32,
    pub source: DemoSource,
    pub samples: Vec<DemoSample>,
}
