//! Composes the assistance of one live session into the command the robot gets each control
//! tick: the user's current command (u_h), then the condition's assistance, then the collision
//! monitor, which has the last word on the base.

use serde::{Deserialize, Serialize};

use super::Condition;
use std::sync::Arc;

use super::align::{AlignParams, Aligner, DetectorParams, detect_in_head_view};
use super::collision::{CollisionMonitor, MonitorConfig, ReachConfig, ReachGuard, Verdict};
use super::navigate::{
    BaseTwist, GateInput, GateParams, GatedNavigator, NavStatus, Planner, RegulatedPurePursuit,
    RoomGoals,
};
use crate::control::MotionSpeeds;
use crate::robot::{Dof, JointCommand, ObjectId, Robot};

/// Head-camera image size the detector runs on (the size its centroid accuracy was measured at).
pub const DETECT_WIDTH: usize = 160;
pub const DETECT_HEIGHT: usize = 96;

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

/// Object alignment's state.
#[derive(Debug, Clone, PartialEq)]
pub enum AlignState {
    /// No target named (or alignment is not on in this condition).
    Idle,
    /// Turning the base and setting the lift towards the detection.
    Aligning {
        query: String,
        label: String,
        alpha: f64,
        /// What the detection really was (simulation truth: for the pilot and the log).
        object: ObjectId,
    },
    /// Aligned; control is the user's again.
    Aligned { query: String, label: String },
    /// The detector found nothing for the query.
    NotFound { query: String },
    /// Found but cannot align (too close, lift out of range) or not on in this condition.
    Refused { query: String, reason: String },
}

impl AlignState {
    /// One line for the screen.
    pub fn describe(&self) -> String {
        match self {
            AlignState::Idle => "no target".into(),
            AlignState::Aligning {
                query,
                label,
                alpha,
                ..
            } => {
                format!("aligning to '{label}' (asked '{query}'), α {alpha:.2}")
            }
            AlignState::Aligned { label, .. } => format!("aligned to '{label}'"),
            AlignState::NotFound { query } => format!("'{query}' not found in the head camera"),
            AlignState::Refused { query, reason } => format!("'{query}': {reason}"),
        }
    }
}

/// Room navigation's state.
#[derive(Debug, Clone, PartialEq)]
pub enum NavState {
    Idle,
    /// Following the planned path while the user commands forward.
    Following {
        room: String,
        remaining_m: f64,
        /// The path ahead, world (x, y) m, for the map.
        path: Vec<(f64, f64)>,
    },
    /// There; the base is the user's again.
    Arrived {
        room: String,
    },
    /// No path (planner error) or not available; the user's commands pass unchanged.
    NoPath {
        room: String,
        reason: String,
    },
}

impl NavState {
    pub fn describe(&self) -> String {
        match self {
            NavState::Idle => "no room goal".into(),
            NavState::Following {
                room, remaining_m, ..
            } => format!("to {room}: {remaining_m:.1} m (forward advances)"),
            NavState::Arrived { room } => format!("arrived: {room}"),
            NavState::NoPath { room, reason } => format!("{room}: {reason}"),
        }
    }
}

/// The home's map for room navigation: the planner over its inflated grid, and the room goals.
#[derive(Clone)]
pub struct NavMap {
    pub planner: Arc<Planner>,
    pub rooms: RoomGoals,
}

/// Automatic mode switching's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AutoModeView {
    /// The SVM's class now (`None`: no goal known, nothing predicted).
    pub predicted: Option<super::modeswitch::ModeClass>,
    /// Announced: a switch to this class at this session time (ms).
    pub pending: Option<(super::modeswitch::ModeClass, f64)>,
}

/// The assistance's state for a screen.
#[derive(Debug, Clone, PartialEq)]
pub struct AssistView {
    pub condition: Condition,
    pub monitor: Option<Verdict>,
    pub align: AlignState,
    pub nav: NavState,
    /// With automatic mode switching on.
    pub auto_mode: Option<AutoModeView>,
    /// The joints the manipulator's guard slowed or stopped in the last command (empty: none),
    /// so the clinician sees why a joint does not move.
    pub arm_guard: Vec<GuardHold>,
}

/// One joint the manipulator's guard limits: its commanded speed was scaled by `scale`
/// (0: stopped, the link is at the home's furniture or walls).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuardHold {
    pub dof: Dof,
    pub scale: f64,
}

impl GuardHold {
    /// What the guard did to each limited joint of `cmd` (`guarded` is its output), in DOF
    /// order; the base's two DOFs are scaled together and named once, as `base`.
    pub fn between(cmd: &JointCommand, guarded: &JointCommand) -> Vec<GuardHold> {
        Dof::ALL
            .into_iter()
            .filter(|&d| d != Dof::BaseAngular || cmd.get(Dof::BaseLinear).unwrap_or(0.0) == 0.0)
            .filter_map(|dof| {
                let v = cmd.get(dof)?;
                let g = guarded.get(dof)?;
                (v != 0.0 && g != v).then(|| GuardHold {
                    dof,
                    scale: (g / v).clamp(0.0, 1.0),
                })
            })
            .collect()
    }

    /// `lift stopped, arm ×0.40`: every hold, in order.
    pub fn describe_all(holds: &[GuardHold]) -> String {
        holds
            .iter()
            .map(GuardHold::describe)
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// `lift stopped`, `arm ×0.40`; the base as `base`.
    pub fn describe(&self) -> String {
        let name = match self.dof {
            Dof::BaseLinear | Dof::BaseAngular => "base",
            d => d.name(),
        };
        if self.scale <= 0.0 {
            format!("{name} stopped")
        } else {
            format!("{name} ×{:.2}", self.scale)
        }
    }
}

/// One session's shared autonomy.
pub struct SharedAutonomy {
    condition: Condition,
    speeds: MotionSpeeds,
    aligner: Option<Aligner>,
    align_state: AlignState,
    align_queries: u64,
    seed: u64,
    nav_map: Option<NavMap>,
    navigator: Option<(String, GatedNavigator)>,
    nav_state: NavState,
    auto_mode: Option<AutoModeView>,
    monitor: CollisionMonitor,
    reach: ReachGuard,
    reach_limiting: bool,
    reach_holds: Vec<GuardHold>,
    next_scan_s: f64,
    last_verdict: Option<Verdict>,
    limiting: bool,
    stopping: bool,
    stats: AssistStats,
    /// An arm's decisions are held at Rest for bad contacts: the user could not object, so
    /// alignment does not move the robot on its own meanwhile.
    contacts_doubtful: bool,
}

impl SharedAutonomy {
    /// `seed` varies the detector's answers between trials (each query gets its own).
    pub fn new(
        condition: Condition,
        monitor: MonitorConfig,
        speeds: MotionSpeeds,
        seed: u64,
    ) -> Self {
        SharedAutonomy {
            condition,
            speeds,
            aligner: None,
            align_state: AlignState::Idle,
            align_queries: 0,
            seed,
            nav_map: None,
            navigator: None,
            nav_state: NavState::Idle,
            auto_mode: None,
            monitor: CollisionMonitor::new(monitor),
            reach: ReachGuard::new(ReachConfig::default()),
            reach_limiting: false,
            reach_holds: Vec::new(),
            next_scan_s: 0.0,
            last_verdict: None,
            limiting: false,
            stopping: false,
            stats: AssistStats::default(),
            contacts_doubtful: false,
        }
    }

    /// Whether the contact gate holds an arm at Rest now. While it does an alignment in
    /// progress is paused (the user's own commands still pass, through the monitors); it goes
    /// on when the contacts are good again and the user can counter-command.
    pub fn set_contacts_doubtful(&mut self, doubtful: bool) {
        self.contacts_doubtful = doubtful;
    }

    /// An explicit stop (the clinician's, the watchdog's, gesture control off): whatever the
    /// autonomy was doing for the user is dropped; the user asks again if they still want it.
    pub fn cancel_all(&mut self) {
        if self.aligner.is_some() {
            self.cancel_align();
        }
        if self.navigator.is_some() {
            self.cancel_room();
        }
    }

    pub fn condition(&self) -> Condition {
        self.condition
    }

    pub fn stats(&self) -> AssistStats {
        self.stats
    }

    pub fn view(&self) -> AssistView {
        let mut nav = self.nav_state.clone();
        // the path for the map, only when a screen asks
        if let (NavState::Following { path, .. }, Some((_, n))) = (&mut nav, &self.navigator) {
            *path = n
                .path()
                .map(|p| p.points.iter().map(|q| (q[0], q[1])).collect())
                .unwrap_or_default();
        }
        AssistView {
            condition: self.condition,
            monitor: self.last_verdict,
            align: self.align_state.clone(),
            nav,
            auto_mode: self.auto_mode,
            arm_guard: self.reach_holds.clone(),
        }
    }

    /// The joints the manipulator's guard limited in the last command.
    pub fn arm_guard(&self) -> &[GuardHold] {
        &self.reach_holds
    }

    /// The collision monitor's latest verdict (none while the base is not commanded).
    pub fn monitor_verdict(&self) -> Option<Verdict> {
        self.last_verdict
    }

    pub fn auto_mode(&self) -> Option<AutoModeView> {
        self.auto_mode
    }

    /// Automatic mode switching's latest state (the runner owns the switcher: switching is
    /// the controller's business).
    pub fn set_auto_mode(&mut self, v: AutoModeView) {
        self.auto_mode = Some(v);
    }

    /// Gives room navigation its map (conditions with `room`).
    pub fn with_navigation(mut self, map: NavMap) -> Self {
        self.nav_map = Some(map);
        self
    }

    pub fn nav_state(&self) -> &NavState {
        &self.nav_state
    }

    /// The user names a room: a path is planned there, and the base follows it while the user
    /// commands forward.
    pub fn request_room(&mut self, room: &str, robot: &dyn Robot) -> &NavState {
        self.navigator = None;
        let room = room.trim().to_string();
        let refuse = |reason: String| NavState::NoPath {
            room: room.clone(),
            reason,
        };
        self.nav_state = match (&self.nav_map, self.condition.navigates()) {
            (_, false) => refuse(format!(
                "room navigation is off in this trial ({})",
                self.condition
            )),
            (None, true) => refuse("no map of the home".into()),
            (Some(m), true) => match m.rooms.get(&room) {
                None => refuse(format!("unknown room; rooms: {}", m.rooms.names())),
                Some(goal) => {
                    let nav = GatedNavigator::new(
                        m.planner.clone(),
                        RegulatedPurePursuit::default(),
                        GateParams::default(),
                        goal.pose(),
                    );
                    let st = robot.state();
                    self.navigator = Some((room.clone(), nav));
                    NavState::Following {
                        room: room.clone(),
                        remaining_m: (goal.x_m - st.base.x_m).hypot(goal.y_m - st.base.y_m),
                        path: Vec::new(),
                    }
                }
            },
        };
        tracing::info!(state = %self.nav_state.describe(), "room request");
        &self.nav_state
    }

    pub fn cancel_room(&mut self) {
        self.navigator = None;
        self.nav_state = NavState::Idle;
    }

    /// The user's base command through the navigation gate (when a room goal is active).
    fn navigate(
        &mut self,
        t_s: f64,
        state: &crate::robot::RobotState,
        cmd: JointCommand,
    ) -> JointCommand {
        let Some((room, nav)) = self.navigator.as_mut() else {
            return cmd;
        };
        let out = nav.step(&GateInput {
            t_s,
            pose: state.base,
            user: BaseTwist::new(
                cmd.get(Dof::BaseLinear).unwrap_or(0.0),
                cmd.get(Dof::BaseAngular).unwrap_or(0.0),
            ),
            wheel_limit_mps: crate::robot::base_speed_limit_mps(
                state.joints.lift_m,
                state.joints.arm_m,
            ),
        });
        self.nav_state = match out.status {
            NavStatus::Following => NavState::Following {
                room: room.clone(),
                remaining_m: out.remaining_m,
                // filled in by `view`
                path: Vec::new(),
            },
            NavStatus::Arrived => NavState::Arrived { room: room.clone() },
            NavStatus::NoPath => NavState::NoPath {
                room: room.clone(),
                reason: out
                    .error
                    .as_ref()
                    .map_or("no path".to_string(), |e| e.to_string()),
            },
        };
        if out.status == NavStatus::Arrived {
            self.navigator = None;
            return cmd;
        }
        cmd.with(Dof::BaseLinear, out.twist.v_mps)
            .with(Dof::BaseAngular, out.twist.w_radps)
    }

    pub fn align_state(&self) -> &AlignState {
        &self.align_state
    }

    /// The user names a target object: the detector looks at the head camera's view and the
    /// best detection becomes the alignment target (replacing any earlier one).
    pub fn request_align(&mut self, query: &str, robot: &dyn Robot) -> &AlignState {
        let query = query.trim().to_string();
        self.aligner = None;
        if !self.condition.aligns() {
            self.align_state = AlignState::Refused {
                query,
                reason: format!("object alignment is off in this trial ({})", self.condition),
            };
            return &self.align_state;
        }
        self.align_queries += 1;
        let seed = self
            .seed
            .wrapping_mul(1_000_003)
            .wrapping_add(self.align_queries);
        let found = detect_in_head_view(
            robot,
            &query,
            seed,
            DETECT_WIDTH,
            DETECT_HEIGHT,
            &DetectorParams::default(),
        );
        self.align_state = match found {
            Err(e) => AlignState::Refused {
                query,
                reason: e.to_string(),
            },
            Ok(dets) => match dets.first() {
                None => AlignState::NotFound { query },
                Some(d) => {
                    match Aligner::from_detection(d, &robot.state(), AlignParams::default()) {
                        Ok(a) => {
                            let st = AlignState::Aligning {
                                query,
                                label: d.label.clone(),
                                alpha: a.alpha(),
                                object: d.object,
                            };
                            self.aligner = Some(a);
                            st
                        }
                        Err(e) => AlignState::Refused {
                            query,
                            reason: e.to_string(),
                        },
                    }
                }
            },
        };
        tracing::info!(state = ?self.align_state, "alignment request");
        &self.align_state
    }

    /// The user (or the clinician) cancels alignment.
    pub fn cancel_align(&mut self) {
        self.aligner = None;
        self.align_state = AlignState::Idle;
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
        // nothing is held until a command reaches the guard
        self.reach_holds.clear();
        if !live {
            self.last_verdict = None;
            return None;
        }
        let state = robot.state();
        let aligner = self.aligner.as_ref().filter(|_| !self.contacts_doubtful);
        let mut cmd = match (aligner, user) {
            (Some(a), u) => {
                let u_h = u.copied().unwrap_or(JointCommand::new(t_s + ASSIST_SLOT_S));
                match a.command(&u_h, &state, &self.speeds) {
                    Ok((cmd, step)) => {
                        if step.done {
                            // coarse alignment only: once there, control is the user's again
                            if let AlignState::Aligning { query, label, .. } = &self.align_state {
                                self.align_state = AlignState::Aligned {
                                    query: query.clone(),
                                    label: label.clone(),
                                };
                            }
                            self.aligner = None;
                        }
                        cmd
                    }
                    Err(e) => {
                        self.align_state = AlignState::Refused {
                            query: a.label().to_string(),
                            reason: e.to_string(),
                        };
                        self.aligner = None;
                        *user?
                    }
                }
            }
            (None, u) => *u?,
        };
        cmd = self.navigate(t_s, &state, cmd);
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
        if limiting {
            self.reach_holds = GuardHold::between(&cmd, &guarded);
        }
        Some(guarded)
    }

    fn record(&mut self, v: &Verdict) {
        let limiting = v.scale < 1.0;
        if limiting && !self.limiting {
            self.stats.monitor_interventions += 1;
        }
        let stopping = v.zone.stops();
        if stopping && !self.stopping {
            self.stats.monitor_stops += 1;
        }
        self.limiting = limiting;
        self.stopping = stopping;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_guard_hold_names_each_limited_joint_once_and_the_base_as_one() {
        let cmd = JointCommand::new(1.0)
            .with(Dof::BaseLinear, 0.1)
            .with(Dof::BaseAngular, 0.2)
            .with(Dof::Lift, -0.05)
            .with(Dof::Arm, 0.04)
            .with(Dof::WristYaw, 0.0);
        // the guard halves the base (both of its DOFs), stops the lift, leaves the arm
        let guarded = cmd
            .with(Dof::BaseLinear, 0.05)
            .with(Dof::BaseAngular, 0.1)
            .with(Dof::Lift, 0.0);
        let holds = GuardHold::between(&cmd, &guarded);
        let said: Vec<String> = holds.iter().map(GuardHold::describe).collect();
        assert_eq!(said, ["base ×0.50", "lift stopped"]);
        // a turn in place held is the base too; nothing limited, nothing said
        let turn = JointCommand::new(1.0).with(Dof::BaseAngular, 0.3);
        let held = turn.with(Dof::BaseAngular, 0.0);
        let said: Vec<String> = GuardHold::between(&turn, &held)
            .iter()
            .map(GuardHold::describe)
            .collect();
        assert_eq!(said, ["base stopped"]);
        assert!(GuardHold::between(&cmd, &cmd).is_empty());
    }
}
