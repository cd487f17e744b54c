//! The scripted pilot doing a task: it knows the task's plan (`robot::tasks`), looks at the
//! robot the way the user watches it, and turns the current subgoal into the quantities to bring
//! to target ([`AxisGoal`]s) that [`ScriptedPilot`] chooses gestures for.
//!
//! What the pilot perceives: each subgoal's signed error per DOF (`Subgoal::error`: for driving,
//! the turn towards the target and then the distance along the heading), so "which way, and how
//! far" comes from the plan, not from the pilot.
//! Tolerances are a gesture user's (3 cm, 0.05 rad for the base; 2 cm for lift and arm;
//! 0.08 rad for the wrist): coarser than the plan's autonomous tolerances, because a 100 ms
//! command slot already moves the arm 8 mm. A subgoal is done when the plan says it is reached
//! or when nothing is left outside the pilot's tolerances for half a second.

use crate::control::{Mode, ModeMapping};
use crate::robot::tasks::{Subgoal, Task};
use crate::robot::{Dof, Robot, SimRobot, kinematics};

use super::pilot::{AxisGoal, ScriptedPilot};

/// A gesture user's precision per DOF (m or rad).
pub fn pilot_tolerance(dof: Dof) -> f64 {
    match dof {
        Dof::BaseLinear => 0.03,
        Dof::BaseAngular => 0.05,
        Dof::Lift | Dof::Arm => 0.02,
        Dof::WristYaw | Dof::WristPitch | Dof::WristRoll => 0.08,
        Dof::Gripper => 0.005,
    }
}

/// Seconds with nothing outside tolerance before the pilot calls a subgoal done.
const SETTLE_S: f64 = 0.5;

/// The pilot's goals for one subgoal now, largest (relative to its tolerance) first.
pub fn goals_for(subgoal: &Subgoal, sim: &SimRobot) -> Vec<AxisGoal> {
    let state = sim.state();
    let mut error = subgoal.error(sim);
    if let Subgoal::DriveTo(b) = subgoal {
        let d = (b.x_m - state.base.x_m).hypot(b.y_m - state.base.y_m);
        if d <= pilot_tolerance(Dof::BaseLinear) {
            // there: only the final heading is left (the bearing to a point a few centimetres
            // away means nothing)
            error = [None; 8];
            error[Dof::BaseAngular.index()] =
                Some(kinematics::wrap_pi(b.heading_rad - state.base.heading_rad));
        }
    }
    let mut goals: Vec<AxisGoal> = Dof::ALL
        .into_iter()
        .filter_map(|dof| {
            Some(AxisGoal {
                axis: dof,
                error: error[dof.index()]?,
                tolerance: pilot_tolerance(dof),
                rate: state.velocity[dof.index()],
            })
        })
        .collect();
    goals.sort_by(|a, b| (b.error.abs() / b.tolerance).total_cmp(&(a.error.abs() / a.tolerance)));
    goals
}

/// The pilot and where it is in the task's plan.
#[derive(Debug)]
pub struct TaskPilot {
    pilot: ScriptedPilot,
    plan: Vec<Subgoal>,
    done: usize,
    settled_since_s: Option<f64>,
}

impl TaskPilot {
    pub fn new(pilot: ScriptedPilot, task: &Task, sim: &SimRobot) -> TaskPilot {
        TaskPilot {
            pilot,
            plan: task.plan(sim),
            done: 0,
            settled_since_s: None,
        }
    }

    /// Subgoals done and in the plan.
    pub fn progress(&self) -> (usize, usize) {
        (self.done, self.plan.len())
    }

    pub fn current(&self) -> Option<&Subgoal> {
        self.plan.get(self.done)
    }

    pub fn pilot(&self) -> &ScriptedPilot {
        &self.pilot
    }

    /// One look at the robot and the screen (mode, bindings, whether gestures move the robot),
    /// every stride.
    pub fn update(
        &mut self,
        now_s: f64,
        sim: &SimRobot,
        live: bool,
        mode: Mode,
        mapping: &ModeMapping,
    ) {
        let goals = match self.plan.get(self.done) {
            Some(sub) => {
                let goals = goals_for(sub, sim);
                let settled = goals.iter().all(|g| g.error.abs() <= g.tolerance)
                    && !matches!(sub, Subgoal::Grasp { .. } | Subgoal::Release);
                if sub.reached(sim)
                    || (settled && self.settled_since_s.is_some_and(|t| now_s - t >= SETTLE_S))
                {
                    self.done += 1;
                    self.settled_since_s = None;
                    Vec::new()
                } else {
                    if !settled {
                        self.settled_since_s = None;
                    } else if self.settled_since_s.is_none() {
                        self.settled_since_s = Some(now_s);
                    }
                    goals
                }
            }
            None => Vec::new(),
        };
        self.pilot.update(now_s, live, mode, mapping, &goals);
    }
}
