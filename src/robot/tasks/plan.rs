//! Plans: ordered subgoals with tolerances, expressed as targets in base and joint space so a
//! pilot (scripted or shared autonomy) can tell which motion brings it closer. Each subgoal
//! says when it is reached and suggests a velocity command towards it (a proportional
//! controller within Stretch's limits — one way to get there, not the only one).

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::robot::grasp::Held;
use crate::robot::home::{self, ObjectId};
use crate::robot::kinematics::{self, FINGER_END_M, GRASP_CENTRE_X_M};
use crate::robot::sim::SimRobot;
use crate::robot::stretch::Dof;
use crate::robot::{JointCommand, Robot, RobotState};

/// A base pose to reach.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BaseTarget {
    pub x_m: f64,
    pub y_m: f64,
    pub heading_rad: f64,
    pub tol_m: f64,
    pub tol_rad: f64,
}

impl BaseTarget {
    /// A drive to `pose` with the plans' precise tolerances (1 cm, 0.01 rad): the base pose a
    /// reach or a grasp is computed from.
    pub fn precise(pose: kinematics::BasePose) -> BaseTarget {
        BaseTarget {
            x_m: pose.x_m,
            y_m: pose.y_m,
            heading_rad: pose.heading_rad,
            tol_m: 0.01,
            tol_rad: 0.01,
        }
    }

    /// A drive a reach or a grasp is computed from ([`BaseTarget::precise`]), not a waypoint
    /// that only sets up the approach.
    pub fn is_precise(&self) -> bool {
        self.tol_m <= 0.01
    }
}

/// Joint positions to reach; `None` leaves a joint where it is.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ArmTarget {
    pub lift_m: Option<f64>,
    pub arm_m: Option<f64>,
    pub wrist_yaw_rad: Option<f64>,
    pub wrist_pitch_rad: Option<f64>,
    pub wrist_roll_rad: Option<f64>,
    pub gripper_m: Option<f64>,
    /// Tolerance of lift, arm and gripper (m) and of the wrist (rad).
    pub tol_m: f64,
    pub tol_rad: f64,
}

/// The point of the robot (or of what it holds) that a [`Subgoal::ReachPoint`] brings to a
/// place.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Tool {
    /// Between the finger pads.
    GraspCentre,
    Fingertips,
    /// A point in the gripper frame (m).
    Gripper([f64; 3]),
    /// A point of the held object, in the object's frame (m); `[0, 0, 0]` is its centre.
    Held([f64; 3]),
}

impl Tool {
    /// The held cup's straw tip.
    pub const STRAW_TIP: Tool = Tool::Held(home::CUP_STRAW_TIP);

    /// The tool point in the gripper frame now (`None` for `Held` when nothing is held).
    pub fn in_gripper(&self, sim: &SimRobot) -> Option<Vector3<f64>> {
        match *self {
            Tool::GraspCentre => Some(Vector3::new(GRASP_CENTRE_X_M, 0.0, 0.0)),
            Tool::Fingertips => Some(Vector3::new(FINGER_END_M, 0.0, 0.0)),
            Tool::Gripper(p) => Some(Vector3::from(p)),
            Tool::Held(p) => match sim.held() {
                Some(Held::Object { in_gripper, .. }) => {
                    Some((in_gripper * nalgebra::Point3::from(Vector3::from(p))).coords)
                }
                _ => None,
            },
        }
    }

    /// The tool point in the world now.
    pub fn world(&self, sim: &SimRobot) -> Option<Vector3<f64>> {
        Some(sim.link_poses().gripper_point(self.in_gripper(sim)?))
    }
}

/// Why a point is reached (for display and logs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Purpose {
    Reach,
    /// Touch a switch or push.
    Press,
    /// Pass over a spot (tape to wipe).
    Sweep,
    /// Move while touching the user.
    Rub,
}

/// One step of a plan.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Subgoal {
    DriveTo(BaseTarget),
    PoseArm(ArmTarget),
    /// Close the fingers until this object is held (`None`: the curtain's edge).
    Grasp {
        object: Option<ObjectId>,
    },
    /// Open the fingers until nothing is held.
    Release,
    /// Bring a tool point within `tol_m` of a world point with the wrist at `wrist_rad`
    /// (yaw, pitch, roll); lift and arm follow from inverse kinematics at the current base,
    /// the base corrects the remaining error along its heading.
    ReachPoint {
        point: [f64; 3],
        tool: Tool,
        tol_m: f64,
        wrist_rad: [f64; 3],
        purpose: Purpose,
    },
}

fn within(cur: f64, target: Option<f64>, tol: f64) -> bool {
    target.is_none_or(|t| (cur - t).abs() <= tol)
}

fn p_gain(err: f64, k: f64, vmax: f64) -> f64 {
    (k * err).clamp(-vmax, vmax)
}

/// The proportional gain (1/s) [`Subgoal::suggest`] applies to each DOF's error from
/// [`Subgoal::error`] before clamping (indexed by [`Dof::index`]).
pub const SUGGEST_GAIN: [f64; 8] = [1.0, 2.0, 2.0, 2.0, 3.0, 3.0, 3.0, 4.0];

/// The base errors of a drive: (along the heading m, turn rad). Far from the goal: turn to
/// face it (or its reverse when it is behind and close, or the final heading is about the
/// current one), then drive; near it: turn to the final heading.
fn drive_error(b: &BaseTarget, st: &RobotState) -> (f64, f64) {
    let (dx, dy) = (b.x_m - st.base.x_m, b.y_m - st.base.y_m);
    let d = (dx * dx + dy * dy).sqrt();
    let h = st.base.heading_rad;
    if d > b.tol_m * 0.5 {
        let bearing = dy.atan2(dx);
        let behind = kinematics::wrap_pi(bearing - h).abs() > std::f64::consts::FRAC_PI_2;
        let keep_heading =
            kinematics::wrap_pi(b.heading_rad - h).abs() < std::f64::consts::FRAC_PI_2;
        let reverse = behind && (d < 0.6 || keep_heading);
        let facing = if reverse {
            bearing + std::f64::consts::PI
        } else {
            bearing
        };
        let e = kinematics::wrap_pi(facing - h);
        let along = if e.abs() > 0.1 {
            0.0
        } else if reverse {
            -d
        } else {
            d
        };
        (along, e)
    } else {
        (0.0, kinematics::wrap_pi(b.heading_rad - h))
    }
}

/// Velocities (lift, arm) towards targets: raising lifts first, lowering extends first, so the
/// gripper clears table edges.
fn lift_arm_command(st: &RobotState, lift: f64, arm: f64, tol: f64) -> (f64, f64) {
    let dl = lift - st.joints.lift_m;
    let da = arm - st.joints.arm_m;
    let vl = p_gain(dl, 2.0, 0.12);
    let va = p_gain(da, 2.0, 0.15);
    if dl > tol && da > 0.0 {
        (vl, 0.0)
    } else if dl < -tol && da > tol {
        (0.0, va)
    } else {
        (vl, va)
    }
}

impl Subgoal {
    /// Short kind name for display.
    pub fn kind(&self) -> &'static str {
        match self {
            Subgoal::DriveTo(_) => "drive-to",
            Subgoal::PoseArm(_) => "pose-arm",
            Subgoal::Grasp { .. } => "grasp",
            Subgoal::Release => "release",
            Subgoal::ReachPoint { purpose, .. } => match purpose {
                Purpose::Reach => "reach-point",
                Purpose::Press => "press",
                Purpose::Sweep => "sweep",
                Purpose::Rub => "rub",
            },
        }
    }

    /// Whether the subgoal holds in the simulation now.
    pub fn reached(&self, sim: &SimRobot) -> bool {
        let st = sim.state();
        match self {
            Subgoal::DriveTo(b) => {
                let d = ((st.base.x_m - b.x_m).powi(2) + (st.base.y_m - b.y_m).powi(2)).sqrt();
                d <= b.tol_m
                    && kinematics::wrap_pi(st.base.heading_rad - b.heading_rad).abs() <= b.tol_rad
            }
            Subgoal::PoseArm(a) => {
                let j = &st.joints;
                within(j.lift_m, a.lift_m, a.tol_m)
                    && within(j.arm_m, a.arm_m, a.tol_m)
                    && within(j.gripper_m, a.gripper_m, a.tol_m)
                    && within(j.wrist_yaw_rad, a.wrist_yaw_rad, a.tol_rad)
                    && within(j.wrist_pitch_rad, a.wrist_pitch_rad, a.tol_rad)
                    && within(j.wrist_roll_rad, a.wrist_roll_rad, a.tol_rad)
            }
            Subgoal::Grasp { object } => match (object, sim.held()) {
                (Some(o), Some(Held::Object { id, .. })) => *o == id,
                (None, Some(Held::Curtain)) => true,
                _ => false,
            },
            Subgoal::Release => sim.held().is_none(),
            Subgoal::ReachPoint {
                point,
                tool,
                tol_m,
                wrist_rad,
                ..
            } => {
                let j = &st.joints;
                let wrist_ok = [j.wrist_yaw_rad, j.wrist_pitch_rad, j.wrist_roll_rad]
                    .iter()
                    .zip(wrist_rad)
                    .all(|(c, t)| (c - t).abs() <= 0.05);
                wrist_ok
                    && tool
                        .world(sim)
                        .is_some_and(|p| (p - Vector3::from(*point)).norm() <= *tol_m)
            }
        }
    }

    /// The signed error per DOF (m or rad, indexed by [`Dof::index`]) that [`Self::suggest`]
    /// acts on: target minus current; `None` for DOFs the subgoal leaves alone. For a drive it
    /// is the turn towards the goal (or the final heading) and the distance along the heading
    /// once facing it; for a reach, lift and arm from inverse kinematics at the current base
    /// and the remaining offset along the base's heading. `suggest` is `SUGGEST_GAIN × error`,
    /// clamped to moderate speeds and ordered (wrist first, lift before arm when rising).
    pub fn error(&self, sim: &SimRobot) -> [Option<f64>; 8] {
        let st = sim.state();
        let j = &st.joints;
        let mut e = [None; 8];
        let mut set = |dof: Dof, target: Option<f64>, cur: f64| {
            if let Some(t) = target {
                e[dof.index()] = Some(t - cur);
            }
        };
        match self {
            Subgoal::DriveTo(b) => {
                let (along, turn) = drive_error(b, &st);
                set(Dof::BaseLinear, Some(along), 0.0);
                set(Dof::BaseAngular, Some(turn), 0.0);
            }
            Subgoal::PoseArm(a) => {
                set(Dof::Lift, a.lift_m, j.lift_m);
                set(Dof::Arm, a.arm_m, j.arm_m);
                set(Dof::WristYaw, a.wrist_yaw_rad, j.wrist_yaw_rad);
                set(Dof::WristPitch, a.wrist_pitch_rad, j.wrist_pitch_rad);
                set(Dof::WristRoll, a.wrist_roll_rad, j.wrist_roll_rad);
                set(Dof::Gripper, a.gripper_m, j.gripper_m);
            }
            Subgoal::Grasp { .. } => set(Dof::Gripper, Some(0.0), j.gripper_m),
            Subgoal::Release => set(Dof::Gripper, Some(0.09), j.gripper_m),
            Subgoal::ReachPoint {
                point,
                tool,
                wrist_rad,
                ..
            } => {
                set(Dof::WristYaw, Some(wrist_rad[0]), j.wrist_yaw_rad);
                set(Dof::WristPitch, Some(wrist_rad[1]), j.wrist_pitch_rad);
                set(Dof::WristRoll, Some(wrist_rad[2]), j.wrist_roll_rad);
                if let Some([lift, arm, lateral]) = reach_errors(sim, point, tool, *wrist_rad) {
                    set(Dof::Lift, Some(lift), 0.0);
                    set(Dof::Arm, Some(arm), 0.0);
                    set(Dof::BaseLinear, Some(lateral), 0.0);
                }
            }
        }
        e
    }

    /// A velocity command towards the subgoal, valid until `until_s`.
    pub fn suggest(&self, sim: &SimRobot, until_s: f64) -> JointCommand {
        let st = sim.state();
        let mut cmd = JointCommand::new(until_s);
        match self {
            Subgoal::DriveTo(b) => {
                let (along, turn) = drive_error(b, &st);
                cmd = cmd
                    .with(Dof::BaseLinear, p_gain(along, 1.0, 0.25))
                    .with(Dof::BaseAngular, p_gain(turn, 2.0, 0.6));
            }
            Subgoal::PoseArm(a) => {
                let j = &st.joints;
                let (vl, va) = lift_arm_command(
                    &st,
                    a.lift_m.unwrap_or(j.lift_m),
                    a.arm_m.unwrap_or(j.arm_m),
                    a.tol_m,
                );
                cmd = cmd.with(Dof::Lift, vl).with(Dof::Arm, va);
                for (dof, cur, t) in [
                    (Dof::WristYaw, j.wrist_yaw_rad, a.wrist_yaw_rad),
                    (Dof::WristPitch, j.wrist_pitch_rad, a.wrist_pitch_rad),
                    (Dof::WristRoll, j.wrist_roll_rad, a.wrist_roll_rad),
                ] {
                    if let Some(t) = t {
                        cmd = cmd.with(dof, p_gain(t - cur, 3.0, 1.0));
                    }
                }
                if let Some(g) = a.gripper_m {
                    cmd = cmd.with(Dof::Gripper, p_gain(g - j.gripper_m, 4.0, 0.08));
                }
            }
            Subgoal::Grasp { .. } => cmd = cmd.with(Dof::Gripper, -0.06),
            Subgoal::Release => cmd = cmd.with(Dof::Gripper, 0.08),
            Subgoal::ReachPoint {
                point,
                tool,
                wrist_rad,
                ..
            } => {
                let j = &st.joints;
                let cur = [j.wrist_yaw_rad, j.wrist_pitch_rad, j.wrist_roll_rad];
                let dofs = [Dof::WristYaw, Dof::WristPitch, Dof::WristRoll];
                let wrist_far = cur.iter().zip(wrist_rad).any(|(c, t)| (c - t).abs() > 0.1);
                for k in 0..3 {
                    cmd = cmd.with(dofs[k], p_gain(wrist_rad[k] - cur[k], 3.0, 1.0));
                }
                if wrist_far {
                    return cmd;
                }
                let Some(p_g) = tool.in_gripper(sim) else {
                    return cmd;
                };
                let (lift, arm, lateral) = kinematics::arm_for_point(
                    &st.base,
                    wrist_rad[0],
                    wrist_rad[1],
                    wrist_rad[2],
                    p_g,
                    Vector3::from(*point),
                );
                let (vl, va) = lift_arm_command(&st, lift, arm, 0.01);
                cmd = cmd
                    .with(Dof::Lift, vl)
                    .with(Dof::Arm, va)
                    .with(Dof::BaseLinear, p_gain(lateral, 1.5, 0.05));
            }
        }
        cmd
    }
}

/// Where a pilot is in a plan.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanProgress {
    pub plan: Vec<Subgoal>,
    /// Subgoals done (the current one is `plan[done]`).
    pub done: usize,
}

impl PlanProgress {
    pub fn new(plan: Vec<Subgoal>) -> Self {
        Self { plan, done: 0 }
    }

    /// Marks the current subgoal done if it is reached (one per call); returns `done`.
    pub fn update(&mut self, sim: &SimRobot) -> usize {
        if let Some(g) = self.plan.get(self.done)
            && g.reached(sim)
        {
            self.done += 1;
        }
        self.done
    }

    pub fn current(&self) -> Option<&Subgoal> {
        self.plan.get(self.done)
    }

    /// Fraction of subgoals done (0…1).
    pub fn fraction(&self) -> f64 {
        if self.plan.is_empty() {
            1.0
        } else {
            self.done as f64 / self.plan.len() as f64
        }
    }
}

/// The outcome of following a plan with [`follow_plan`].
#[derive(Clone, Debug, PartialEq)]
pub struct FollowOutcome {
    pub completed: bool,
    pub time_s: f64,
    pub subgoals_done: usize,
    pub collisions: u32,
}

/// Follows a plan with the subgoals' own suggestions at 10 Hz (each command valid for its
/// 0.1 s slot) until `done(sim)` or `max_s` of robot time. A reference for pilots and the
/// basis of the task tests; a person-like pilot lives in `study`.
pub fn follow_plan(
    sim: &mut SimRobot,
    plan: Vec<Subgoal>,
    max_s: f64,
    done: impl Fn(&SimRobot) -> bool,
) -> FollowOutcome {
    let mut progress = PlanProgress::new(plan);
    let mut t = sim.time_s();
    let end = t + max_s;
    while t < end && !done(sim) {
        progress.update(sim);
        let cmd = match progress.current() {
            Some(g) => g.suggest(sim, t + 0.1),
            None => JointCommand::new(t + 0.1),
        };
        // A suggestion is always finite; if not, stop rather than panic.
        if sim.command(&cmd).is_err() {
            sim.stop();
        }
        t += 0.1;
        if sim.advance_to(t).is_err() {
            break;
        }
    }
    FollowOutcome {
        completed: done(sim),
        time_s: sim.time_s(),
        subgoals_done: progress.done,
        collisions: sim.state().collisions,
    }
}

/// A reach's lift, arm and along-heading errors (m, target minus current) with the wrist at
/// `wrist_rad` (yaw, pitch, roll): inverse kinematics at the current base. `None` when the
/// tool is not on the gripper (a held tool with nothing held).
pub fn reach_errors(
    sim: &SimRobot,
    point: &[f64; 3],
    tool: &Tool,
    wrist_rad: [f64; 3],
) -> Option<[f64; 3]> {
    let st = sim.state();
    let [yaw, pitch, roll] = wrist_rad;
    let p_g = tool.in_gripper(sim)?;
    let (lift, arm, lateral) =
        kinematics::arm_for_point(&st.base, yaw, pitch, roll, p_g, Vector3::from(*point));
    Some([lift - st.joints.lift_m, arm - st.joints.arm_m, lateral])
}
