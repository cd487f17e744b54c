//! The paper's deployment (§6, Fig. 5, Supplementary B–C) as a day-by-day plan: days 1–5
//! exploratory (five gestures on each arm, the practice tasks of Supplementary C), days 6–12
//! standardized (three gestures on the right), object alignment from day 9, room navigation
//! from day 11, the cup task every standardized day under teleoperation and, once alignment is
//! available, with it; the Energy Drink Kitchen once under teleoperation and twice with
//! Align + Room (Table 1). Days past 12 repeat the final day's cup trials.

use crate::autonomy::Condition;
use crate::robot::tasks::TaskId;
use crate::store::Phase;

/// The paper's length of study.
pub const PAPER_DAYS: u32 = 12;
/// The last exploratory day.
pub const EXPLORATORY_DAYS: u32 = 5;
/// Object alignment is introduced.
pub const ALIGNMENT_FROM_DAY: u32 = 9;
/// Room navigation is introduced.
pub const NAVIGATION_FROM_DAY: u32 = 11;

/// One task trial of the plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlannedTask {
    pub task: TaskId,
    pub condition: Condition,
}

/// One study day.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DayPlan {
    /// 1-based.
    pub day: u32,
    pub phase: Phase,
    pub tasks: Vec<PlannedTask>,
}

/// The phase of study day `day` (1-based).
pub fn phase_of(day: u32) -> Phase {
    if day <= EXPLORATORY_DAYS {
        Phase::Exploratory
    } else {
        Phase::Standardized
    }
}

/// The plan of day `day` (1-based).
pub fn day_plan(day: u32) -> DayPlan {
    use Condition::{Align, AlignRoom, Teleop};
    use TaskId::*;
    let t = |task, condition| PlannedTask { task, condition };
    let cup_align = if day >= ALIGNMENT_FROM_DAY {
        vec![t(DrinkFromCup, Align)]
    } else {
        vec![]
    };
    let mut tasks = match day {
        1 => vec![t(DrinkFromCup, Teleop), t(TurnOffLight, Teleop)],
        2 => vec![t(AdjustCurtains, Teleop), t(DrinkFromCup, Teleop)],
        3 => vec![t(OpenDoor, Teleop), t(TurnOffLight, Teleop)],
        4 => vec![t(DrinkFromCup, Teleop), t(AdjustCurtains, Teleop)],
        5 => vec![t(DrinkFromCup, Teleop), t(OpenDoor, Teleop)],
        6 => vec![
            t(DrinkFromCup, Teleop),
            t(LidOnCup, Teleop),
            t(ScratchShoulder, Teleop),
        ],
        7 => vec![
            t(DrinkFromCup, Teleop),
            t(TowelWipeTable, Teleop),
            t(TowelWipeFace, Teleop),
        ],
        8 => vec![
            t(DrinkFromCup, Teleop),
            t(BringTowel, Teleop),
            t(AquariumPhoto, Teleop),
        ],
        9 => vec![t(DrinkFromCup, Teleop), t(LidOnCup, Align)],
        10 => vec![t(DrinkFromCup, Teleop), t(EnergyDrinkKitchen, Teleop)],
        11 | 12 => vec![t(DrinkFromCup, Teleop), t(EnergyDrinkKitchen, AlignRoom)],
        _ => vec![t(DrinkFromCup, Teleop)],
    };
    // the aligned cup trial comes right after the teleoperated one
    for (i, c) in cup_align.into_iter().enumerate() {
        tasks.insert(1 + i, c);
    }
    DayPlan {
        day,
        phase: phase_of(day),
        tasks,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_plan_follows_the_papers_deployment() {
        let plans: Vec<DayPlan> = (1..=PAPER_DAYS).map(day_plan).collect();
        // the cup task every standardized day under teleop; aligned from day 9
        for p in &plans[5..] {
            assert_eq!(p.phase, Phase::Standardized);
            assert!(p.tasks.contains(&PlannedTask {
                task: TaskId::DrinkFromCup,
                condition: Condition::Teleop
            }));
            let aligned = p
                .tasks
                .iter()
                .any(|t| t.task == TaskId::DrinkFromCup && t.condition == Condition::Align);
            assert_eq!(aligned, p.day >= ALIGNMENT_FROM_DAY, "day {}", p.day);
        }
        let all: Vec<PlannedTask> = plans.iter().flat_map(|p| p.tasks.clone()).collect();
        let count = |task, c| {
            all.iter()
                .filter(|t| t.task == task && t.condition == c)
                .count()
        };
        assert_eq!(count(TaskId::EnergyDrinkKitchen, Condition::Teleop), 1);
        assert_eq!(count(TaskId::EnergyDrinkKitchen, Condition::AlignRoom), 2);
        // no assistance before it is introduced
        for p in &plans {
            for t in &p.tasks {
                let align = matches!(t.condition, Condition::Align | Condition::AlignRoom);
                let room = matches!(t.condition, Condition::Room | Condition::AlignRoom);
                assert!(!align || p.day >= ALIGNMENT_FROM_DAY);
                assert!(!room || p.day >= NAVIGATION_FROM_DAY);
            }
        }
        // eight distinct tasks in the standardized phase, as the paper reports
        let mut distinct: Vec<TaskId> = plans[5..]
            .iter()
            .flat_map(|p| p.tasks.iter().map(|t| t.task))
            .collect();
        distinct.sort();
        distinct.dedup();
        assert_eq!(distinct.len(), 8);
    }
}
