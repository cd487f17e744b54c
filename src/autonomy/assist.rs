//! Composes the assistance of one live session into the command the robot gets each control
//! tick: the user's current command (u_h), then the condition's assistance, then the collision
//! monitor, which has the last word on the base.

use serde::{Deserialize, Serialize};

use super::Condition;
use super::collision::{CollisionMonitor, MonitorConfig, ReachConfig, ReachGuard, Verdict, Zone};
use crate::robot::{Dof, JointCommand, Robot};

/// How often the laser is read (s): Stretch's RPLidar A1 turns at about 10 Hz.
pub const SCAN_PERIOD_S: f64 = 0.1;

/// How long a command made by the assistance stays valid (s): if ticks stop coming, the robot
/// comes to rest by itself.
pub const ASSIST_SLOT_S: f64 = 0.2;

/// What the assistance did this session, for the trial's record.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct AssistStats {
    /// Episodes in which the collision monitor slowed or stopped the base.
    pub monitor_interventions: u32,
    /// Of those, episodes that reached the stop zone.
    pub monitor_stops: u32,
    /// Episodes in which the manipulator's guard slowed or stopped a joint.
    pub reach_interventions: u32,
}

/// The assistance's state for a screen.
#[derive(Debug, Clone, PartialEq)]
pub struct AssistView {
    pub condition: Condition,
    pub monitor: Option<Verdict>,
}

/// One session's shared autonomy.
pub struct SharedAutonomy {
    condition: Condition,
    monitor: CollisionMonitor,
    reach: ReachGuard,
    reach_limiting: bool,
    next_scan_s: f64,
    last_verdict: Option<Verdict>,
    limiting: bool,
    stopping: bool,
    stats: AssistStats,
}

impl SharedAutonomy {
    pub fn new(condition: Condition, monitor: MonitorConfig) -> Self {
        SharedAutonomy {
            condition,
            monitor: CollisionMonitor::new(monitor),
            reach: ReachGuard::new(ReachConfig::default()),
            reach_limiting: false,
            next_scan_s: 0.0,
            last_verdict: None,
            limiting: false,
            stopping: false,
            stats: AssistStats::default(),
        }
    }

    pub fn condition(&self) -> Condition {
        self.condition
    }

    pub fn stats(&self) -> AssistStats {
        self.stats
    }

    pub fn view(&self) -> AssistView {
        AssistView {
            condition: self.condition,
            monitor: self.last_verdict,
        }
    }

    /// The command for the robot at `t_s`, given the user's command still in its slot (`None`
    /// when the user rests or the slot has ended) and whether the safety layer is live. `None`:
    /// send nothing (the robot finishes its last slot and comes to rest).
    pub fn step(
        &mut self,
        t_s: f64,
        user: Option<&JointCommand>,
        robot: &dyn Robot,
        live: bool,
    ) -> Option<JointCommand> {
        if t_s >= self.next_scan_s {
            self.monitor.update_scan(&robot.lidar(), t_s);
            self.next_scan_s = t_s + SCAN_PERIOD_S;
        }
        if !live {
            self.last_verdict = None;
            return None;
        }
        let mut cmd = *user?;
        let state = robot.state();
        let v = cmd.get(Dof::BaseLinear).unwrap_or(0.0);
        let w = cmd.get(Dof::BaseAngular).unwrap_or(0.0);
        let verdict = self.monitor.limit(t_s, &state.base, v, w);
        self.record(&verdict);
        self.last_verdict = Some(verdict);
        if verdict.scale < 1.0 {
            cmd = cmd
                .with(Dof::BaseLinear, verdict.v_mps)
                .with(Dof::BaseAngular, verdict.w_radps);
        }
        let guarded = self.reach.limit(&state.base, &state.joints, &cmd);
        let limiting = guarded != cmd;
        if limiting && !self.reach_limiting {
            self.stats.reach_interventions += 1;
        }
        self.reach_limiting = limiting;
        Some(guarded)
    }

    fn record(&mut self, v: &Verdict) {
        let limiting = v.scale < 1.0;
        if limiting && !self.limiting {
            self.stats.monitor_interventions += 1;
        }
        let stopping = matches!(v.zone, Zone::Stop | Zone::NoScan);
        if stopping && !self.stopping {
            self.stats.monitor_stops += 1;
        }
        self.limiting = limiting;
        self.stopping = stopping;
    }
}
