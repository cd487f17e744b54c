//! The robot: a simulated Hello Robot Stretch 3 in the paper's home, behind the [`Robot`] trait
//! so a real Stretch driver can take its place. Decoder, autonomy and views only use the trait
//! (commands in, state and sensors out); the simulation adds the scene for drawing and tasks.
//!
//! - [`stretch`]: published ranges, speeds, accelerations, the base speed rule;
//! - [`kinematics`]: forward kinematics (nalgebra) and link geometry;
//! - [`home`]: the home's layout as data; [`scene`]: the same in rapier;
//! - [`sim`]: [`SimRobot`], the [`Robot`] implementation (100 Hz fixed steps);
//! - [`grasp`], [`lidar`], [`camera`]: grasping, the 2-D laser, depth cameras;
//! - [`drawing`]: footprints and link poses for the TUI's map and side view;
//! - [`tasks`]: the paper's tasks with setups, completion criteria and plans.
//!
//! See `docs/ROBOT.md`.

pub mod camera;
pub mod drawing;
pub mod grasp;
pub mod home;
pub mod kinematics;
pub mod lidar;
pub mod scene;
pub mod sim;
pub mod stretch;
pub mod tasks;

use serde::{Deserialize, Serialize};

pub use camera::{CameraId, DepthImage};
pub use home::{Kind, ObjectId};
pub use kinematics::{BasePose, JointState, LinkId, LinkPoses};
pub use lidar::LidarScan;
pub use sim::{HomeState, SimConfig, SimRobot};
pub use stretch::{Dof, base_speed_capped, base_speed_limit_mps};

/// Errors of the robot layer; each names the field and the value.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum RobotError {
    #[error("{field} must be a finite number, got {value}")]
    NotFinite { field: &'static str, value: f64 },
    #[error("{field} = {value} is outside {min}…{max}")]
    OutOfRange {
        field: &'static str,
        value: f64,
        min: f64,
        max: f64,
    },
    #[error("camera image size {width}×{height} must be between 1×1 and 1024×1024")]
    ImageSize { width: usize, height: usize },
    #[error("unknown task {0:?}; tasks: {1}")]
    UnknownTask(String, String),
    #[error("unknown object {0:?}")]
    UnknownObject(String),
}

/// Velocity targets for one rate-limited slot: one optional target per degree of freedom
/// (m/s for base translation, lift, arm and gripper aperture; rad/s for base rotation and the
/// wrist). `None` means "not commanded": that DOF decelerates to rest. Targets beyond a DOF's
/// limit are clamped to it. The command holds until robot time `until_s`; after that the
/// robot decelerates to a stop by itself, so a command is never repeated past its slot.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JointCommand {
    /// Indexed by [`Dof::index`].
    pub velocity: [Option<f64>; 8],
    pub until_s: f64,
}

impl JointCommand {
    /// A command with no targets (everything decelerates) valid until `until_s`.
    pub fn new(until_s: f64) -> Self {
        Self {
            velocity: [None; 8],
            until_s,
        }
    }

    /// Sets one DOF's velocity target.
    pub fn with(mut self, dof: Dof, velocity: f64) -> Self {
        self.velocity[dof.index()] = Some(velocity);
        self
    }

    pub fn get(&self, dof: Dof) -> Option<f64> {
        self.velocity[dof.index()]
    }

    /// Checks every target is finite; names the first that is not.
    pub fn validate(&self) -> Result<(), RobotError> {
        if !self.until_s.is_finite() {
            return Err(RobotError::NotFinite {
                field: "until_s",
                value: self.until_s,
            });
        }
        for dof in Dof::ALL {
            if let Some(v) = self.get(dof)
                && !v.is_finite()
            {
                return Err(RobotError::NotFinite {
                    field: dof.name(),
                    value: v,
                });
            }
        }
        Ok(())
    }
}

/// Everything the decoder, autonomy and views read about the robot at one instant.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotState {
    /// Robot time (s) since start.
    pub time_s: f64,
    pub base: BasePose,
    pub joints: JointState,
    /// Current velocity per DOF (indexed by [`Dof::index`]).
    pub velocity: [f64; 8],
    /// The object between the fingers, if any (a real robot may not know: `None`).
    pub held: Option<ObjectId>,
    /// Collision events so far (a contact that blocks motion counts once, however long).
    pub collisions: u32,
    /// Contact events with the user's body (intended or not; not collisions).
    pub user_contacts: u32,
    /// The base speed cap (lift high or arm out) is in force.
    pub base_capped: bool,
    /// Base / manipulator motion was blocked by contact in the last step.
    pub base_blocked: bool,
    pub arm_blocked: bool,
    /// `stop()` is in force (until the next command).
    pub stopped: bool,
}

/// A mobile manipulator: commands in, state and sensors out. Implemented by [`SimRobot`];
/// a Stretch driver would implement it over `stretch_body` or ROS 2.
pub trait Robot: Send {
    /// Velocity targets valid until `cmd.until_s` of robot time (see [`JointCommand`]).
    /// Clears a previous `stop()`. Non-finite values are rejected and change nothing.
    fn command(&mut self, cmd: &JointCommand) -> Result<(), RobotError>;
    /// Immediate stop of all motion (safety): targets zero, decelerate at the emergency limits.
    fn stop(&mut self);
    /// Advances to robot time `t_s` (fixed 100 Hz steps inside; a time in the past does
    /// nothing).
    fn advance_to(&mut self, t_s: f64) -> Result<(), RobotError>;
    fn state(&self) -> RobotState;
    /// 2-D scan at the base laser's height.
    fn lidar(&self) -> LidarScan;
    /// A depth image from the head or wrist camera.
    fn render_depth(
        &self,
        camera: CameraId,
        width: usize,
        height: usize,
    ) -> Result<DepthImage, RobotError>;
}
