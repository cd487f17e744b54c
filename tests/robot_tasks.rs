//! Every task: following its plan with the subgoals' suggested commands completes it; doing
//! nothing does not.

use myoteleop::robot::Robot;
use myoteleop::robot::tasks::{Task, TaskId, follow_plan};

fn completes(id: TaskId, seed: u64, max_s: f64) {
    let task = Task::new(id, seed);
    let mut sim = task.start().unwrap();
    let plan = task.plan(&sim);
    let n = plan.len();
    let out = follow_plan(&mut sim, plan.clone(), max_s, |s| task.is_complete(s));
    let st = sim.state();
    assert!(
        out.completed,
        "{id} (seed {seed}) not completed in {max_s} s: {}/{n} subgoals, stuck at {:?}\nstate {:?}\nhome {:?}",
        out.subgoals_done,
        plan.get(out.subgoals_done),
        st,
        sim.home()
    );
    assert_eq!(out.collisions, 0, "{id}: the plan collided");
}

fn idle_does_not_complete(id: TaskId) {
    let task = Task::new(id, 1);
    let mut sim = task.start().unwrap();
    sim.advance_to(20.0).unwrap();
    assert!(!task.is_complete(&sim), "{id} completed by doing nothing");
}

macro_rules! task_tests {
    ($($name:ident: $id:expr, $max:expr;)*) => {$(
        mod $name {
            use super::*;
            #[test]
            fn plan_completes() {
                completes($id, 1, $max);
                completes($id, 2, $max);
            }
            #[test]
            fn idle_fails() {
                idle_does_not_complete($id);
            }
        }
    )*};
}

task_tests! {
    drink_from_cup: TaskId::DrinkFromCup, 120.0;
    lid_on_cup: TaskId::LidOnCup, 120.0;
    scratch_shoulder: TaskId::ScratchShoulder, 90.0;
    towel_wipe_table: TaskId::TowelWipeTable, 150.0;
    energy_drink_kitchen: TaskId::EnergyDrinkKitchen, 150.0;
    towel_wipe_face: TaskId::TowelWipeFace, 150.0;
    bring_towel: TaskId::BringTowel, 150.0;
    aquarium_photo: TaskId::AquariumPhoto, 60.0;
    turn_off_light: TaskId::TurnOffLight, 60.0;
    adjust_curtains: TaskId::AdjustCurtains, 90.0;
    open_door: TaskId::OpenDoor, 60.0;
}

#[test]
fn names_parse_and_unknown_lists_all() {
    for id in TaskId::ALL {
        assert_eq!(TaskId::parse(id.name()).unwrap(), id);
    }
    let err = TaskId::parse("make-tea").unwrap_err().to_string();
    assert!(
        err.contains("drink-from-cup") && err.contains("open-door"),
        "{err}"
    );
}

#[test]
fn suggested_velocities_follow_the_errors() {
    use myoteleop::robot::Dof;
    use myoteleop::robot::tasks::SUGGEST_GAIN;
    for id in TaskId::ALL {
        let task = Task::new(id, 3);
        let sim = task.start().unwrap();
        for g in task.plan(&sim).iter().take(3) {
            let err = g.error(&sim);
            let cmd = g.suggest(&sim, 0.1);
            for dof in Dof::ALL {
                let (Some(e), Some(v)) = (err[dof.index()], cmd.get(dof)) else {
                    continue;
                };
                // Never moving away from the target; at most gain × error.
                assert!(
                    v * e >= 0.0,
                    "{id} {} {dof:?}: v {v} against error {e}",
                    g.kind()
                );
                assert!(
                    v.abs() <= SUGGEST_GAIN[dof.index()] * e.abs() + 1e-9
                        || matches!(dof, Dof::Gripper),
                    "{id} {dof:?}: v {v}, error {e}"
                );
            }
        }
    }
}
