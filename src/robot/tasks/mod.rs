//! The paper's tasks (Supplementary B and C): each has a setup (robot pose, objects, the home's
//! state), a measurable completion criterion judged on the simulated physical state, and a plan
//! of subgoals. Trial timing belongs to the caller.

pub mod criteria;
pub mod library;
pub mod plan;

use serde::{Deserialize, Serialize};

use super::RobotError;
use super::home::ObjectId;
use super::sim::{SimConfig, SimRobot};

pub use plan::{
    ArmTarget, BaseTarget, FollowOutcome, PlanProgress, Purpose, SUGGEST_GAIN, Subgoal, Tool,
    follow_plan,
};

/// The tasks, named in kebab case.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TaskId {
    DrinkFromCup,
    LidOnCup,
    ScratchShoulder,
    TowelWipeTable,
    EnergyDrinkKitchen,
    TowelWipeFace,
    BringTowel,
    AquariumPhoto,
    TurnOffLight,
    AdjustCurtains,
    OpenDoor,
}

impl TaskId {
    pub const ALL: [TaskId; 11] = [
        TaskId::DrinkFromCup,
        TaskId::LidOnCup,
        TaskId::ScratchShoulder,
        TaskId::TowelWipeTable,
        TaskId::EnergyDrinkKitchen,
        TaskId::TowelWipeFace,
        TaskId::BringTowel,
        TaskId::AquariumPhoto,
        TaskId::TurnOffLight,
        TaskId::AdjustCurtains,
        TaskId::OpenDoor,
    ];

    pub fn name(self) -> &'static str {
        match self {
            TaskId::DrinkFromCup => "drink-from-cup",
            TaskId::LidOnCup => "lid-on-cup",
            TaskId::ScratchShoulder => "scratch-shoulder",
            TaskId::TowelWipeTable => "towel-wipe-table",
            TaskId::EnergyDrinkKitchen => "energy-drink-kitchen",
            TaskId::TowelWipeFace => "towel-wipe-face",
            TaskId::BringTowel => "bring-towel",
            TaskId::AquariumPhoto => "aquarium-photo",
            TaskId::TurnOffLight => "turn-off-light",
            TaskId::AdjustCurtains => "adjust-curtains",
            TaskId::OpenDoor => "open-door",
        }
    }

    /// The movable objects the task is done with (what its completion criterion looks at).
    pub fn objects(self) -> &'static [ObjectId] {
        match self {
            TaskId::DrinkFromCup => &[ObjectId::Cup],
            TaskId::LidOnCup => &[ObjectId::Lid, ObjectId::Cup],
            TaskId::EnergyDrinkKitchen => &[ObjectId::EnergyDrink],
            TaskId::BringTowel => &[ObjectId::LargeTowel],
            TaskId::AquariumPhoto => &[ObjectId::Tablet],
            TaskId::TowelWipeTable | TaskId::TowelWipeFace => &[ObjectId::SmallTowel],
            TaskId::ScratchShoulder
            | TaskId::TurnOffLight
            | TaskId::AdjustCurtains
            | TaskId::OpenDoor => &[],
        }
    }

    /// Parses a kebab-case name; the error lists every task.
    pub fn parse(name: &str) -> Result<TaskId, RobotError> {
        TaskId::ALL
            .into_iter()
            .find(|t| t.name() == name)
            .ok_or_else(|| {
                RobotError::UnknownTask(name.to_string(), TaskId::ALL.map(|t| t.name()).join(", "))
            })
    }

    /// Practice tasks (Supplementary C) as opposed to the study tasks (B).
    pub fn is_practice(self) -> bool {
        matches!(
            self,
            TaskId::TurnOffLight | TaskId::AdjustCurtains | TaskId::OpenDoor
        )
    }

    /// The completion criterion in words (as `docs/ROBOT.md` states it).
    pub fn criterion(self) -> &'static str {
        criteria::describe(self)
    }

    /// Whether the task is done by pushing with the base (the door): the collision monitor then
    /// lets the base creep into contact instead of stopping before it.
    pub fn pushes_with_base(self) -> bool {
        self == TaskId::OpenDoor
    }
}

impl std::fmt::Display for TaskId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A task instance: its id and its setup for a seed.
#[derive(Clone, Debug, PartialEq)]
pub struct Task {
    pub id: TaskId,
    pub setup: SimConfig,
}

impl Task {
    pub fn new(id: TaskId, seed: u64) -> Task {
        Task {
            id,
            setup: library::setup(id, seed),
        }
    }

    /// A fresh simulation in this task's setup.
    pub fn start(&self) -> Result<SimRobot, RobotError> {
        SimRobot::with_config(&self.setup)
    }

    /// Whether the task's completion criterion holds now.
    pub fn is_complete(&self, sim: &SimRobot) -> bool {
        criteria::is_complete(self.id, sim)
    }

    /// The plan for the scene as it is (objects where they actually lie).
    pub fn plan(&self, sim: &SimRobot) -> Vec<Subgoal> {
        library::plan(self.id, sim)
    }
}
