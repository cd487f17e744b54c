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
//! or when nothing is left outside the pilot's tolerances for half a second. When the gripper
//! loses what the plan has it holding, the user starts the task over from where things lie.

use crate::autonomy::assist::{AlignState, NavState};
use crate::autonomy::navigate::RoomGoals;
use crate::control::{Mode, ModeMapping};
use crate::robot::grasp::Held;
use crate::robot::tasks::plan::reach_errors;
use crate::robot::tasks::{ArmTarget, BaseTarget, Subgoal, Task, TaskId, Tool, library};
use crate::robot::{Dof, ObjectId, Robot, SimRobot, home, kinematics};

use super::pilot::{AxisGoal, ScriptedPilot};

/// A gesture user's precision per DOF (m or rad) when posing and driving.
pub fn pilot_tolerance(dof: Dof) -> f64 {
    match dof {
        Dof::BaseLinear => 0.03,
        Dof::BaseAngular => 0.05,
        Dof::Lift | Dof::Arm => 0.02,
        Dof::WristYaw | Dof::WristPitch | Dof::WristRoll => 0.08,
        Dof::Gripper => 0.005,
    }
}

/// What a user does when the collision monitor holds the base: drop the blocked drive and
/// correct the other errors (the heading first); with nothing else to correct, back off 10 cm.
fn monitor_detour(goals: &[AxisGoal]) -> Vec<AxisGoal> {
    let blocked = |g: &AxisGoal| g.axis == Dof::BaseLinear;
    let mut out: Vec<AxisGoal> = goals
        .iter()
        .filter(|g| !blocked(g) && g.error.abs() > g.tolerance)
        .copied()
        .collect();
    if out.is_empty() && goals.iter().any(blocked) {
        let sign = goals
            .iter()
            .find(|g| blocked(g))
            .map_or(1.0, |g| g.error.signum());
        out.push(AxisGoal {
            axis: Dof::BaseLinear,
            error: -0.1 * sign,
            tolerance: pilot_tolerance(Dof::BaseLinear),
            rate: 0.0,
        });
    }
    out
}

/// When bringing a point of the gripper (or of what it holds) to a target, the user watches
/// the point itself, not each joint: lift, arm and base along its heading are each brought
/// within 1.2 cm, so the point lands within about 2 cm (3-D) — inside every task's criterion
/// (a straw within 3 cm of the mouth) — where 2–3 cm per joint could leave it 4 cm off. A 100 ms
/// command slot moves the arm 8 mm, so this is still reachable in pulses.
const REACH_AXIS_TOL_M: f64 = 0.012;

/// A precise drive (the base pose a reach is planned from, 1 cm in the plan) is driven more
/// carefully than a transit: within 1.5 cm, because what is left sideways only the arm can take
/// up, and at the user's face the plan leaves the arm 2 cm of travel (the LiDAR monitor keeps
/// the base from coming closer). One 100 ms slot moves the base 1 cm in the slowest mode.
const PRECISE_DRIVE_TOL_M: f64 = 0.015;

/// At a release the user opens the gripper all the way (it stops at its 9 cm limit) rather than
/// to within the 5 mm of a pose: the lid is let go only above 8.9 cm (its 8.4 cm width and the
/// release margin), so a gripper left at 8.6 cm held it — three of six replayed lid-on-cup
/// trials waited there, fingers "open", until the time limit.
const RELEASE_OPEN_TOL_M: f64 = 0.0005;

fn tolerance_for(subgoal: &Subgoal, dof: Dof) -> f64 {
    match (subgoal, dof) {
        (Subgoal::ReachPoint { .. }, Dof::Lift | Dof::Arm | Dof::BaseLinear) => REACH_AXIS_TOL_M,
        (Subgoal::DriveTo(b), Dof::BaseLinear) if b.is_precise() => PRECISE_DRIVE_TOL_M,
        (Subgoal::Release, Dof::Gripper) => RELEASE_OPEN_TOL_M,
        _ => pilot_tolerance(dof),
    }
}

/// Within this distance (m) of a precise drive's pose, and at most [`SIDEWAYS_OK_M`] to its
/// side, the user squares the base up to the pose's heading and creeps along it instead of
/// turning towards the point: the bearing to a point 10 cm away swings with every centimetre,
/// and beside the table each turn towards it swept the base's back into the LiDAR monitor's
/// stop zone — a replayed day-1 cup trial (`study --days 1 --seed 7 --start 2026-12-10`)
/// turned, backed, was stopped and turned again east of the table for 525 s until its limit.
const SQUARE_UP_WITHIN_M: f64 = 0.25;
/// What the arm's extension (perpendicular to the heading) takes up of a precise pose's
/// sideways offset (m); a reach that then needs more than the arm's travel is re-driven.
const SIDEWAYS_OK_M: f64 = 0.06;
/// Heading error (rad) below which the user, squared up, drives along the heading.
const SQUARED_UP_RAD: f64 = 0.05;

/// Seconds with nothing outside tolerance before the pilot calls a subgoal done.
const SETTLE_S: f64 = 0.5;

/// The pilot's goals for one subgoal now, largest (relative to its tolerance) first: the
/// plan's errors as the user reads them off the scene (near a precise pose they square up; at
/// a reach with the wrist set they close the gap between the point and its target as it is).
pub fn goals_for(subgoal: &Subgoal, sim: &SimRobot) -> Vec<AxisGoal> {
    let state = sim.state();
    let mut error = subgoal.error(sim);
    if let Subgoal::DriveTo(b) = subgoal {
        let d = (b.x_m - state.base.x_m).hypot(b.y_m - state.base.y_m);
        // the base in the pose's frame: behind it by `along`, to its right by `sideways`
        let here = kinematics::BasePose::new(b.x_m, b.y_m, b.heading_rad)
            .to_base(nalgebra::Vector3::new(state.base.x_m, state.base.y_m, 0.0));
        let (along, sideways) = (-here.x, -here.y);
        if b.is_precise() && d <= SQUARE_UP_WITHIN_M && sideways.abs() <= SIDEWAYS_OK_M {
            // nearly there, and only a few centimetres to the side: square up to the pose's
            // heading, then creep along it; the arm takes up what is left sideways
            let turn = kinematics::wrap_pi(b.heading_rad - state.base.heading_rad);
            error = [None; 8];
            error[Dof::BaseAngular.index()] = Some(turn);
            if turn.abs() <= SQUARED_UP_RAD {
                error[Dof::BaseLinear.index()] = Some(along);
            }
        } else if d <= tolerance_for(subgoal, Dof::BaseLinear) {
            // there: only the final heading is left (the bearing to a point a few centimetres
            // away means nothing)
            error = [None; 8];
            error[Dof::BaseAngular.index()] =
                Some(kinematics::wrap_pi(b.heading_rad - state.base.heading_rad));
        }
    }
    if let Subgoal::ReachPoint { point, tool, .. } = subgoal {
        // the wrist is where the user wants it: they close the gap they see between the point
        // and its target, with the wrist as it is (the plan's inverse kinematics takes the
        // wrist at its target, and a wrist left 0.066 rad off put a lid 1.5 cm beside where
        // the errors said it was)
        if let Some([lift, arm, lateral]) =
            wrist_set(subgoal, sim).and_then(|wrist| reach_errors(sim, point, tool, wrist))
        {
            error[Dof::Lift.index()] = Some(lift);
            error[Dof::Arm.index()] = Some(arm);
            error[Dof::BaseLinear.index()] = Some(lateral);
        }
    }
    let mut goals: Vec<AxisGoal> = Dof::ALL
        .into_iter()
        .filter_map(|dof| {
            Some(AxisGoal {
                axis: dof,
                error: error[dof.index()]?,
                tolerance: tolerance_for(subgoal, dof),
                rate: state.velocity[dof.index()],
            })
        })
        .collect();
    goals.sort_by(|a, b| (b.error.abs() / b.tolerance).total_cmp(&(a.error.abs() / a.tolerance)));
    goals
}

/// The wrist (yaw, pitch, roll) as it is, when a reach has it within the user's tolerance of
/// the reach's: from then on the user aims the point with the wrist as it is.
fn wrist_set(subgoal: &Subgoal, sim: &SimRobot) -> Option<[f64; 3]> {
    let Subgoal::ReachPoint { wrist_rad, .. } = subgoal else {
        return None;
    };
    let j = &sim.state().joints;
    let wrist = [j.wrist_yaw_rad, j.wrist_pitch_rad, j.wrist_roll_rad];
    let dofs = [Dof::WristYaw, Dof::WristPitch, Dof::WristRoll];
    (0..3)
        .all(|k| (wrist_rad[k] - wrist[k]).abs() <= tolerance_for(subgoal, dofs[k]))
        .then_some(wrist)
}

/// How far inside the arm's travel (m) the user re-drives the base for when a reach is out of
/// it: just enough to reach with some room (the base moves at least 5 cm, more than the
/// pilot's precision), not to mid-travel — at the user's face that would take the base into the
/// LiDAR monitor's stop zone.
const REDRIVE_MARGIN_M: f64 = 0.04;
/// Re-drives in one trial before the user keeps trying as things are.
const MAX_REDRIVES: u32 = 3;
/// Fresh starts in one trial after the gripper lost the object it held or missed it, or after
/// the whole plan was done without doing the task.
const MAX_REGRASPS: u32 = 2;
/// Seconds after the plan's last subgoal with the task still not complete before the user
/// starts over (the trial ends the moment the task's criterion holds, so any wait would do;
/// two seconds is a look at the scene).
const UNFINISHED_AFTER_S: f64 = 2.0;
/// Stops of the collision monitor short of a waypoint after which the user goes on without it.
const WAYPOINT_STOPS: u32 = 3;
/// A lost object lying this close (horizontally) to the user's mouth fell on the participant.
const ON_THE_USER_M: f64 = 0.4;
/// Whether an object lying at `p` (world, m) lies on the participant: within
/// [`ON_THE_USER_M`] of their mouth, horizontally.
fn on_the_user(p: &nalgebra::Vector3<f64>) -> bool {
    let mouth = crate::robot::home::USER_MOUTH;
    (p.x - mouth[0]).hypot(p.y - mouth[1]) < ON_THE_USER_M
}

/// No surface an object of the tasks stands on is lower than the bed (0.55 m): a task's object
/// whose centre lies below this fell to the floor or onto the robot's base, where no plan
/// reaches it (a replayed lid-on-cup trial knocked the cup onto the base, planned afresh to
/// it, and was held there by the LiDAR monitor for 430 s: the cup was inside the footprint).
const FALLEN_BELOW_M: f64 = crate::robot::home::BED_TOP_M - 0.1;
/// Trying to close the fingers at a grasp for this long (s) without them closing
/// [`GRASP_PROGRESS_M`] — something is between or against them — the user calls the grasp
/// missed. Generous: a mode switch to the gripper and a misdecoded pulse or two fit in it.
const GRASP_STUCK_S: f64 = 15.0;
/// Closing by less than this (m) is not closing.
const GRASP_PROGRESS_M: f64 = 0.005;
/// An aperture (m) the user reads as "open" at a grasp: wider than any graspable object's
/// width is not needed, only clearly not closed.
const GRASP_OPEN_M: f64 = 0.03;

/// How far behind the re-driven base pose (m, along its heading) the user backs off to come at
/// it straight. A differential base cannot step sideways: driving to a pose a few centimetres
/// to the side means turning towards it, which at the user's face points the base at the
/// wheelchair, where the LiDAR monitor holds it (a replayed cup trial was held there for 430 s,
/// stopped 95 times). From 30 cm behind, the last leg is within about 10° of the heading.
const REDRIVE_BACK_M: f64 = 0.3;

/// The arm pulled in, before the base moves under a reach.
fn retract() -> Subgoal {
    Subgoal::PoseArm(ArmTarget {
        arm_m: Some(0.0),
        tol_m: pilot_tolerance(Dof::Arm),
        tol_rad: pilot_tolerance(Dof::WristYaw),
        ..ArmTarget::default()
    })
}

/// How far a fresh plan first raises the gripper when it is over furniture (m), before it folds
/// the arm and wrist back and only then lowers the lift. Every plan opens with the trial's
/// stow pose (lift down, arm in, wrist turned back), made for the start of a trial, and the
/// pilot works the lift first: a fresh plan after a grasp that closed on nothing at the kitchen
/// table lowered the gripper, still out, into the table, where the manipulator guard held the
/// lift for 450 s of a replayed trial. A user lifts the hand clear and folds it first.
const CLEAR_OF_FURNITURE_M: f64 = 0.10;

/// A gripper this close above a furniture top (or below it, beside its edge), within this of
/// its footprint, is "at the furniture" (m).
const AT_FURNITURE_M: f64 = 0.15;

/// The lift that takes the gripper clear of the furniture it is at, if it is at any.
fn lift_clear_of_furniture(sim: &SimRobot) -> Option<f64> {
    let st = sim.state();
    let g = kinematics::forward(&st.base, &st.joints).grasp_centre();
    let near = |lo: f64, hi: f64, v: f64| (lo - AT_FURNITURE_M..=hi + AT_FURNITURE_M).contains(&v);
    let at = home::STATIC_BOXES.iter().any(|b| {
        let (lo, hi) = (b.aabb.min, b.aabb.max);
        b.kind == home::Kind::Furniture
            && near(lo[0], hi[0], g.x)
            && near(lo[1], hi[1], g.y)
            && near(hi[2], hi[2], g.z)
    });
    let top = Dof::Lift.limits().range.map_or(f64::INFINITY, |r| r.1);
    at.then(|| (st.joints.lift_m + CLEAR_OF_FURNITURE_M).min(top))
}

/// A turn of the base off the plan's heading (rad) that the user squares up when the LiDAR
/// monitor holds the base during a reach: ≈6°, which moves a point 0.4 m out on the arm 4 cm
/// along the heading. A reach takes up along-heading offsets by driving, but a base turned off
/// the heading (a misdecoded turn in arm-drive mode) makes that offset grow as the arm extends,
/// and at a table or at the user's face the drive to it is what the monitor stops: in a
/// twelve-day run two cup trials drove back and forth there until the 600 s limit after a
/// misdecoded supination had turned the base 0.2 and 0.43 rad. Squared up only when held: a
/// turn of a few degrees that still lets the reach through is left to it (squaring up costs
/// the arm's retraction and a turn).
const TURNED_OFF_RAD: f64 = 0.1;

/// What a user does when a reach needs more (or less) arm than it has from where the base
/// stands, or the base is turned more than `turned_off_rad` off the heading the plan's reach
/// was planned at (`heading_rad`; [`TURNED_OFF_RAD`] while the collision monitor holds the base).
/// If the base is turned off that heading and squaring it up is enough: pull the arm in and
/// turn back in place. Otherwise the drive before ended a few centimetres off sideways, and the
/// base only corrects along its heading: pull the arm in, back off to [`REDRIVE_BACK_M`] behind
/// the pose where the point is 4 cm inside the arm's travel, and drive to that pose straight.
/// The arm's travel is judged with the wrist as the user aims with it ([`wrist_set`]): a wrist
/// set a little off asks a few millimetres more or less of the arm than the plan's (a replayed
/// cup trial pressed the arm against its 0.52 m end at the user's mouth for 470 s, the reach
/// "in travel" at the plan's wrist and 7 mm beyond it at the wrist as it was).
/// `None` when the reach is within the arm's travel from a base at (about) the plan's heading.
fn redrive(
    subgoal: &Subgoal,
    heading_rad: f64,
    turned_off_rad: f64,
    sim: &SimRobot,
) -> Option<Vec<Subgoal>> {
    let Subgoal::ReachPoint {
        point,
        tool,
        wrist_rad,
        ..
    } = subgoal
    else {
        return None;
    };
    let (lo, hi) = Dof::Arm.limits().range?;
    let p_g = tool.in_gripper(sim)?;
    let base = sim.state().base;
    let target = nalgebra::Vector3::from(*point);
    let [yaw, pitch, roll] = wrist_set(subgoal, sim).unwrap_or(*wrist_rad);
    let arm_at =
        |b: &kinematics::BasePose| kinematics::arm_for_point(b, yaw, pitch, roll, p_g, target).1;
    let in_travel = |arm: f64| (lo - REACH_AXIS_TOL_M..=hi + REACH_AXIS_TOL_M).contains(&arm);
    let arm_m = arm_at(&base);
    let off_rad = kinematics::wrap_pi(base.heading_rad - heading_rad).abs();
    if in_travel(arm_m) && off_rad <= turned_off_rad {
        return None;
    }
    tracing::debug!(
        arm_m,
        off_rad,
        base = ?(base.x_m, base.y_m, base.heading_rad),
        heading_rad,
        p_g = ?(p_g.x, p_g.y, p_g.z),
        "reach out of the arm's travel or from a turned base: re-driving"
    );
    let squared = kinematics::BasePose::new(base.x_m, base.y_m, heading_rad);
    let turned = off_rad > pilot_tolerance(Dof::BaseAngular);
    let arm_squared_m = arm_at(&squared);
    if turned && in_travel(arm_squared_m) {
        return Some(vec![
            retract(),
            Subgoal::DriveTo(BaseTarget::precise(squared)),
        ]);
    }
    let arm_to = arm_squared_m.clamp(lo + REDRIVE_MARGIN_M, hi - REDRIVE_MARGIN_M);
    let b = kinematics::base_for_point(heading_rad, arm_to, yaw, pitch, roll, p_g, target);
    Some(vec![
        retract(),
        Subgoal::DriveTo(backed_off(b.x_m, b.y_m, heading_rad)),
        Subgoal::DriveTo(BaseTarget::precise(b)),
    ])
}

/// The waypoint [`REDRIVE_BACK_M`] behind a pose along its heading, from which the base comes
/// at the pose straight.
fn backed_off(x_m: f64, y_m: f64, heading_rad: f64) -> BaseTarget {
    let (s, c) = heading_rad.sin_cos();
    BaseTarget {
        x_m: x_m - REDRIVE_BACK_M * c,
        y_m: y_m - REDRIVE_BACK_M * s,
        heading_rad,
        tol_m: pilot_tolerance(Dof::BaseLinear),
        tol_rad: pilot_tolerance(Dof::BaseAngular),
    }
}

/// Spare arm travel (m) a held object's reach is re-aimed for: within this of either end of the
/// arm's travel from the pose the plan drives to, the user drives elsewhere (see
/// [`retarget_for_held`]).
const RETARGET_SPARE_M: f64 = 0.015;
/// The arm travel (m) a re-aimed drive leaves at the near end: the plan's own margin at the user's
/// face (it reaches the mouth with the arm out 0.50 of 0.52 m). More would take the base into
/// the LiDAR monitor's stop zone there.
const RETARGET_MARGIN_M: f64 = 0.02;
/// Legs within this angle (rad) of the heading count as driven straight along it.
const STRAIGHT_LEG_RAD: f64 = 0.1;

/// What a user does once the object is in the gripper and sits in it differently from how the
/// plan assumed (the cup a few centimetres deeper or further out): the next reach with it, from
/// the pose the plan drives to first, would need the arm out beyond its travel (or less than
/// none), and a re-drive there costs the arm's retraction, a back-off and a second approach
/// (15–25 s in replayed cup trials). Looking at the gripper, the user drives to where the reach
/// fits instead: the precise drive before the next held-object reach (at or after `from`) is
/// moved across its heading (the arm's direction; the reach drives what is off along it) to
/// where the reach needs the arm [`RETARGET_MARGIN_M`] inside its travel, and so is the leg
/// before it when that one runs straight into it along the heading, so the approach stays
/// straight. Each moves only as far (whole, ¾, ½, ¼ or not at all) as keeps the base as clear of
/// the furniture as the plans do (`library::keeps_clear`: the footprint at the pose, the disc
/// swept turning in place at the leg's start); a replayed trial whose leg moved 6 cm towards
/// the wheelchair turned into it there and stuck for 450 s. Nothing changes when the reach
/// keeps [`RETARGET_SPARE_M`] of travel at both ends, when a grasp or release comes first, or
/// when nothing is held. Returns the base shift (m, world x and y) when there was one.
fn retarget_for_held(plan: &mut [Subgoal], from: usize, sim: &SimRobot) -> Option<[f64; 2]> {
    let r = from
        + plan[from..].iter().position(|g| {
            matches!(
                g,
                Subgoal::ReachPoint {
                    tool: Tool::Held(_),
                    ..
                } | Subgoal::Grasp { .. }
                    | Subgoal::Release
            )
        })?;
    let Subgoal::ReachPoint {
        point,
        tool,
        wrist_rad: [yaw, pitch, roll],
        ..
    } = plan[r]
    else {
        return None;
    };
    let d = r.checked_sub(1).filter(|&d| d >= from)?;
    let Subgoal::DriveTo(b) = plan[d] else {
        return None;
    };
    if !b.is_precise() {
        return None;
    }
    let (lo, hi) = Dof::Arm.limits().range?;
    let p_g = tool.in_gripper(sim)?;
    let target = nalgebra::Vector3::from(point);
    let at = kinematics::BasePose::new(b.x_m, b.y_m, b.heading_rad);
    let arm_m = kinematics::arm_for_point(&at, yaw, pitch, roll, p_g, target).1;
    if (lo + RETARGET_SPARE_M..=hi - RETARGET_SPARE_M).contains(&arm_m) {
        return None;
    }
    let arm_to = arm_m.clamp(lo + RETARGET_MARGIN_M, hi - RETARGET_MARGIN_M);
    let to = kinematics::base_for_point(b.heading_rad, arm_to, yaw, pitch, roll, p_g, target);
    // only across the heading, the arm's direction: what is off along it the reach drives
    // (and a waypoint moved along the heading would bend the leg before it; a cup tilted in
    // the fingers put its straw 7 cm off along the heading)
    let (s, c) = b.heading_rad.sin_cos();
    let across = (to.x_m - b.x_m) * -s + (to.y_m - b.y_m) * c;
    // the leg into the pose moves with it when it runs straight into it along the heading
    let leg = d
        .checked_sub(1)
        .filter(|&p| p >= from)
        .and_then(|p| match plan[p] {
            Subgoal::DriveTo(w) => {
                let leg_rad = (b.y_m - w.y_m).atan2(b.x_m - w.x_m);
                (kinematics::wrap_pi(leg_rad - b.heading_rad).abs() <= STRAIGHT_LEG_RAD)
                    .then_some((p, kinematics::BasePose::new(w.x_m, w.y_m, w.heading_rad)))
            }
            _ => None,
        });
    // as much of it as keeps the base clear of the furniture: at the pose, and where the user
    // turns at the leg's start (that one may then stay, and the last leg runs slightly askew)
    let offset = |f: f64| [-f * s * across, f * c * across];
    let moved = |q: &kinematics::BasePose, f: f64| {
        let [dx, dy] = offset(f);
        kinematics::BasePose::new(q.x_m + dx, q.y_m + dy, q.heading_rad)
    };
    let fractions = [1.0, 0.75, 0.5, 0.25];
    let Some(f) = fractions
        .into_iter()
        .find(|&f| library::keeps_clear(&at, &moved(&at, f), false))
    else {
        tracing::debug!(arm_m, across, "a held object's reach not re-aimed: no room");
        return None;
    };
    let f_leg = leg.map(|(p, w)| {
        let f_leg = fractions
            .into_iter()
            .filter(|&g| g <= f)
            .find(|&g| library::keeps_clear(&w, &moved(&w, g), true));
        (p, f_leg.unwrap_or(0.0))
    });
    let shift = offset(f);
    tracing::debug!(
        arm_m,
        arm_to,
        ?shift,
        "a held object's reach re-aimed: the drive moved"
    );
    for (k, g) in f_leg.into_iter().chain([(d, f)]) {
        if let Subgoal::DriveTo(b) = &mut plan[k] {
            let [dx, dy] = offset(g);
            b.x_m += dx;
            b.y_m += dy;
        }
    }
    Some(shift)
}

/// What the user says to name an object: the everyday word first, then a more specific phrase
/// when the robot turned to the wrong thing or found nothing.
pub fn object_queries(id: ObjectId) -> [&'static str; 2] {
    match id {
        ObjectId::Cup => ["cup", "cup with straw"],
        ObjectId::Lid => ["lid", "cup lid"],
        ObjectId::SmallTowel => ["towel", "small towel"],
        ObjectId::LargeTowel => ["towel", "large towel"],
        ObjectId::EnergyDrink => ["can", "energy drink can"],
        ObjectId::Tablet => ["tablet", "ipad tablet"],
    }
}

/// With object alignment on, a precise drive before an object's reach only needs to bring the
/// object within the arm's reach roughly (m, rad): the alignment turns the base onto it.
const ALIGN_DRIVE_TOL_M: f64 = 0.06;
const ALIGN_DRIVE_TOL_RAD: f64 = 0.12;
/// How long the user watches an alignment that does not finish before reaching by hand (s).
const ALIGN_PATIENCE_S: f64 = 10.0;

/// What the user sees on the screen besides the robot.
#[derive(Debug, Clone, Copy)]
pub struct PilotView<'a> {
    /// Gestures move the robot (not stopped, waiting for rest, or gesture control off).
    pub live: bool,
    pub mode: Mode,
    pub mapping: &'a ModeMapping,
    pub align: &'a AlignState,
    pub nav: &'a NavState,
    /// An automatic mode switch is announced.
    pub auto_switch_pending: bool,
    /// The collision monitor holds the base in its stop zone (the screen shows it red).
    pub monitor_stop: bool,
}

/// What the pilot says to the shared autonomy (voice commands in the paper).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum AssistRequest {
    /// "Align to …".
    Align(String),
    /// "Stop aligning."
    CancelAlign,
    /// "Go to the …" (a room goal).
    Room(String),
}

/// A run of drives the pilot hands to room navigation: subgoals `first..=last`, to `room`.
#[derive(Debug, Clone, PartialEq)]
struct RoomRun {
    first: usize,
    last: usize,
    room: String,
}

/// Drives longer than this (m, summed over the run's legs) go to room navigation.
const ROOM_RUN_MIN_M: f64 = 2.0;
/// The room goal must be this close (m) to the run's last target.
const ROOM_GOAL_NEAR_M: f64 = 1.0;

/// Where the pilot is with room navigation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum RoomUse {
    Idle,
    Waiting,
    Following,
}

/// Where the pilot is with alignment for the current subgoal.
#[derive(Debug, Clone, Copy, PartialEq)]
enum AlignUse {
    /// Alignment off, or this subgoal has no object to align to.
    None,
    /// Will name the object (query index) at the next look.
    Ask(usize),
    /// Asked with this query index at this time (s); waiting for the robot.
    Waiting(usize, f64),
    /// Aligned, or given up: reach by hand.
    Finished,
}

/// The pilot and where it is in the task's plan.
#[derive(Debug)]
pub struct TaskPilot {
    pilot: ScriptedPilot,
    /// The task, to plan it again from the scene as it is.
    task: TaskId,
    plan: Vec<Subgoal>,
    done: usize,
    settled_since_s: Option<f64>,
    /// Object alignment is on in this trial.
    aligns: bool,
    align: AlignUse,
    /// A query for the runner to pass to the alignment, taken by [`TaskPilot::take_request`].
    request: Option<AssistRequest>,
    room_runs: Vec<RoomRun>,
    room: RoomUse,
    /// Re-drives for reaches out of the arm's travel so far.
    redrives: u32,
    /// The drive to the next reach with the held object is still to be looked at (since the
    /// plan was made or the last grasp; [`retarget_for_held`]).
    retarget_due: bool,
    /// Fresh starts so far, after a lost or missed object or a plan that did not do the task.
    regrasps: u32,
    /// What the gripper held when the plan was made (a towel the wipe starts with): the plan
    /// carries it until a release as if it had grasped it.
    held_at_plan: Option<ObjectId>,
    /// When the last subgoal of the plan was done (s), while the task is not complete.
    plan_done_since_s: Option<f64>,
    /// Times the collision monitor stopped the base at the current subgoal.
    monitor_stops: u32,
    /// The monitor held the base at the last look.
    was_stopped: bool,
    /// Why the participant ended the trial, when it cannot be finished.
    gave_up: Option<String>,
    /// The fingers were seen open at the current grasp subgoal.
    grasp_seen_open: bool,
    /// Since when (s) and from what aperture (m) the fingers have not closed at this grasp.
    grasp_stuck_since: Option<(f64, f64)>,
}

impl TaskPilot {
    pub fn new(pilot: ScriptedPilot, task: &Task, sim: &SimRobot) -> TaskPilot {
        TaskPilot {
            pilot,
            task: task.id,
            plan: task.plan(sim),
            done: 0,
            settled_since_s: None,
            aligns: false,
            align: AlignUse::None,
            request: None,
            room_runs: Vec::new(),
            room: RoomUse::Idle,
            redrives: 0,
            retarget_due: true,
            regrasps: 0,
            held_at_plan: sim.held_object(),
            plan_done_since_s: None,
            grasp_seen_open: false,
            grasp_stuck_since: None,
            monitor_stops: 0,
            was_stopped: false,
            gave_up: None,
        }
    }

    /// The user will name a room where the plan drives far, hold forward while the robot
    /// follows the path, and take over at the room goal.
    pub fn with_room_navigation(mut self, rooms: &RoomGoals) -> TaskPilot {
        let mut i = 0;
        while i < self.plan.len() {
            let Subgoal::DriveTo(_) = self.plan[i] else {
                i += 1;
                continue;
            };
            let mut j = i;
            while matches!(self.plan.get(j + 1), Some(Subgoal::DriveTo(_))) {
                j += 1;
            }
            let targets: Vec<(f64, f64)> = self.plan[i..=j]
                .iter()
                .filter_map(|g| match g {
                    Subgoal::DriveTo(b) => Some((b.x_m, b.y_m)),
                    _ => None,
                })
                .collect();
            let length: f64 = targets
                .windows(2)
                .map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1))
                .sum();
            let (lx, ly) = targets[targets.len() - 1];
            let nearest = rooms
                .rooms
                .iter()
                .map(|r| ((r.x_m - lx).hypot(r.y_m - ly), r))
                .min_by(|a, b| a.0.total_cmp(&b.0));
            if let Some((d, r)) = nearest
                && length >= ROOM_RUN_MIN_M
                && d <= ROOM_GOAL_NEAR_M
            {
                self.room_runs.push(RoomRun {
                    first: i,
                    last: j,
                    room: r.name.clone(),
                });
            }
            i = j + 1;
        }
        self
    }

    /// Hands a long drive to room navigation: names the room at its first drive, holds
    /// forward while the robot follows the path, and continues the plan from the run's last
    /// drive once there (or by hand when there is no path). The goals to pursue, if any.
    fn follow_room(&mut self, nav: &NavState, sim: &SimRobot) -> Option<Vec<AxisGoal>> {
        let run = self
            .room_runs
            .iter()
            .find(|r| (r.first..=r.last).contains(&self.done))?
            .clone();
        match (self.room, nav) {
            (RoomUse::Idle, _) if self.done == run.first => {
                self.request = Some(AssistRequest::Room(run.room.clone()));
                self.room = RoomUse::Waiting;
                Some(Vec::new())
            }
            (RoomUse::Waiting | RoomUse::Following, NavState::Following { remaining_m, .. }) => {
                self.room = RoomUse::Following;
                Some(vec![AxisGoal {
                    axis: Dof::BaseLinear,
                    error: remaining_m.max(1.0),
                    tolerance: pilot_tolerance(Dof::BaseLinear),
                    rate: 0.0,
                }])
            }
            (RoomUse::Waiting, NavState::Idle) => Some(Vec::new()),
            (RoomUse::Waiting | RoomUse::Following, NavState::Arrived { .. }) => {
                // on by hand from the run's drive target nearest to where the robot is (the
                // later one on a tie): the room goal is near the run's end, not on it
                let b = sim.state().base;
                self.done = (run.first..=run.last)
                    .filter_map(|i| match &self.plan[i] {
                        Subgoal::DriveTo(t) => Some((i, (t.x_m - b.x_m).hypot(t.y_m - b.y_m))),
                        _ => None,
                    })
                    .min_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)))
                    .map_or(run.last, |(i, _)| i);
                self.room = RoomUse::Idle;
                self.room_runs.retain(|r| r != &run);
                None
            }
            _ => {
                // no path, or refused: drive by hand
                self.room = RoomUse::Idle;
                self.room_runs.retain(|r| r != &run);
                None
            }
        }
    }

    /// The user will use object alignment where a subgoal reaches for an object to grasp.
    pub fn with_alignment(mut self) -> TaskPilot {
        self.aligns = true;
        self.align = self.align_use(0);
        self
    }

    /// The object subgoal `i` reaches for, when the next subgoal grasps it from the side
    /// (alignment brings the grasp centre to the object's centroid height: for a grasp from
    /// above that would put the fingertips into the table, so the user reaches by hand).
    fn reach_target(&self, i: usize) -> Option<ObjectId> {
        match (self.plan.get(i), self.plan.get(i + 1)) {
            (
                Some(Subgoal::ReachPoint {
                    tool: Tool::GraspCentre,
                    ..
                }),
                Some(Subgoal::Grasp { object: Some(id) }),
            ) => Some(*id),
            _ => None,
        }
    }

    fn align_use(&self, i: usize) -> AlignUse {
        if self.aligns && self.reach_target(i).is_some() {
            AlignUse::Ask(0)
        } else {
            AlignUse::None
        }
    }

    /// Whether subgoal `i` is a precise drive the alignment makes coarse.
    fn coarse_drive(&self, i: usize, sim: &SimRobot) -> bool {
        let Some(Subgoal::DriveTo(b)) = self.plan.get(i) else {
            return false;
        };
        if !(self.aligns && self.reach_target(i + 1).is_some()) {
            return false;
        }
        let st = sim.state();
        (st.base.x_m - b.x_m).hypot(st.base.y_m - b.y_m) <= ALIGN_DRIVE_TOL_M
            && kinematics::wrap_pi(st.base.heading_rad - b.heading_rad).abs() <= ALIGN_DRIVE_TOL_RAD
    }

    /// The pose the user is working towards (paper 000's goal): the next reach in the plan, its
    /// point with the gripper turned as the plan's wrist angles hold it at the current heading.
    pub fn goal_pose(&self, sim: &SimRobot) -> Option<nalgebra::Isometry3<f64>> {
        let heading = sim.state().base.heading_rad;
        self.plan[self.done.min(self.plan.len())..]
            .iter()
            .find_map(|g| match g {
                Subgoal::ReachPoint {
                    point, wrist_rad, ..
                } => Some(nalgebra::Isometry3::from_parts(
                    nalgebra::Translation3::new(point[0], point[1], point[2]),
                    nalgebra::UnitQuaternion::from_axis_angle(
                        &nalgebra::Vector3::z_axis(),
                        heading,
                    ) * kinematics::wrist_rotation(wrist_rad[0], wrist_rad[1], wrist_rad[2]),
                )),
                _ => None,
            })
    }

    /// The object query the user says now, if any (once).
    pub fn take_request(&mut self) -> Option<AssistRequest> {
        self.request.take()
    }

    /// Reads the alignment's state the way the user watches the robot: waits while it aligns,
    /// names the object more specifically when it turned to the wrong one or found nothing,
    /// and reaches by hand after a second failure. Returns whether the pilot waits (rests).
    fn follow_alignment(&mut self, now_s: f64, align: &AlignState) -> bool {
        let Some(id) = self.reach_target(self.done) else {
            return false;
        };
        match self.align {
            AlignUse::None | AlignUse::Finished => false,
            AlignUse::Ask(q) => {
                self.request = Some(AssistRequest::Align(object_queries(id)[q].to_string()));
                self.align = AlignUse::Waiting(q, now_s);
                true
            }
            AlignUse::Waiting(_, since) if now_s - since > ALIGN_PATIENCE_S => {
                self.align = AlignUse::Finished;
                self.request = Some(AssistRequest::CancelAlign);
                false
            }
            AlignUse::Waiting(q, _) => match align {
                AlignState::Aligning { object, .. } if *object == id => true,
                AlignState::Aligned { .. } => {
                    self.align = AlignUse::Finished;
                    false
                }
                AlignState::Idle => true,
                // the robot turns to the wrong thing, or found nothing: say it better, once
                _ => {
                    if q == 0 {
                        self.align = AlignUse::Ask(1);
                        true
                    } else {
                        self.align = AlignUse::Finished;
                        self.request = Some(AssistRequest::CancelAlign);
                        false
                    }
                }
            },
        }
    }

    /// At the first drive with the object in the gripper (it has settled there after the lift),
    /// aims the drive to the next reach with it at where that reach fits.
    fn retarget_held_reach(&mut self, sim: &SimRobot) {
        if !self.retarget_due
            || sim.held_object().is_none()
            || !matches!(self.plan.get(self.done), Some(Subgoal::DriveTo(_)))
        {
            return;
        }
        self.retarget_due = false;
        retarget_for_held(&mut self.plan, self.done, sim);
    }

    /// Puts a re-drive before the current reach when it is out of the arm's travel, or when the
    /// base is turned off the plan's heading and the collision monitor holds it (`held`).
    fn redrive_if_out_of_reach(&mut self, sim: &SimRobot, held: bool) {
        if self.redrives >= MAX_REDRIVES {
            return;
        }
        // the heading the plan drove to for this reach
        let heading_rad = self.plan[..self.done]
            .iter()
            .rev()
            .find_map(|g| match g {
                Subgoal::DriveTo(b) => Some(b.heading_rad),
                _ => None,
            })
            .unwrap_or(sim.state().base.heading_rad);
        // a reach the object alignment serves is where the alignment turned the base
        let aligned = self.aligns && self.reach_target(self.done).is_some();
        let turned_off_rad = if held && !aligned {
            TURNED_OFF_RAD
        } else {
            f64::INFINITY
        };
        let Some(steps) = self
            .plan
            .get(self.done)
            .and_then(|g| redrive(g, heading_rad, turned_off_rad, sim))
        else {
            return;
        };
        self.insert_before_current(steps);
        self.redrives += 1;
        self.align = AlignUse::None;
    }

    /// Puts `steps` into the plan before the current subgoal (room runs after it move on).
    fn insert_before_current(&mut self, steps: Vec<Subgoal>) {
        let (at, n) = (self.done, steps.len());
        self.plan.splice(at..at, steps);
        for r in &mut self.room_runs {
            if r.first >= at {
                r.first += n;
                r.last += n;
            }
        }
        self.settled_since_s = None;
    }

    /// The object the done part of the plan has the robot holding now: grasped, not yet
    /// released.
    fn should_hold(&self) -> Option<ObjectId> {
        let mut held = self.held_at_plan;
        for g in &self.plan[..self.done.min(self.plan.len())] {
            match g {
                Subgoal::Grasp { object } => held = *object,
                Subgoal::Release => held = None,
                _ => {}
            }
        }
        held
    }

    /// Whether the grasp failed: the fingers, seen open at the current grasp of an object or of
    /// the curtain's edge, closed on nothing (when they take hold they stop at the object's
    /// width), closed on another object than the plan's (a replayed lid-on-cup trial took the
    /// cup beside the lid and tried to close on it for 460 s), or have not closed for
    /// [`GRASP_STUCK_S`] of trying.
    fn missed_grasp(&mut self, now_s: f64, sim: &SimRobot) -> bool {
        // an object's grasp or the curtain's edge (`object: None`)
        let Some(&Subgoal::Grasp { object }) = self.plan.get(self.done) else {
            self.grasp_seen_open = false;
            self.grasp_stuck_since = None;
            return false;
        };
        let aperture_m = sim.state().joints.gripper_m;
        match (sim.held(), object) {
            // the fingers took the cup beside the lid: the user sees the wrong thing held
            (Some(Held::Object { id, .. }), Some(want)) if id != want => return true,
            (Some(_), _) => {
                self.grasp_stuck_since = None;
                return false;
            }
            (None, _) => {}
        }
        if aperture_m > GRASP_OPEN_M {
            self.grasp_seen_open = true;
        }
        if self.grasp_seen_open && aperture_m <= pilot_tolerance(Dof::Gripper) {
            return true;
        }
        match self.grasp_stuck_since {
            Some((since_s, from_m)) if from_m - aperture_m < GRASP_PROGRESS_M => {
                now_s - since_s >= GRASP_STUCK_S
            }
            _ => {
                self.grasp_stuck_since = Some((now_s, aperture_m));
                false
            }
        }
    }

    /// What a user does on seeing the gripper lose the object it carried (a misdecoded
    /// gripper command opens it, and the object falls), or close on nothing: plans the task
    /// again from where the object now lies and starts over — unless it fell on the
    /// participant (a spilled drink: the researcher ends the trial) or the fresh starts are used
    /// up (they give up). Not while the robot follows a room path: that plan's room runs would
    /// no longer match.
    fn regrasp_if_lost(&mut self, now_s: f64, sim: &SimRobot) {
        if !self.room_runs.is_empty() {
            return;
        }
        // the object the current release lets go of is not lost: it is put down (whether it
        // lands where it should is the plan's end to judge, see `start_over_if_unfinished`)
        let releasing = matches!(self.plan.get(self.done), Some(Subgoal::Release));
        let lost = self.should_hold().filter(|&id| {
            !releasing && !matches!(sim.held(), Some(Held::Object { id: h, .. }) if h == id)
        });
        if lost.is_none() && !self.missed_grasp(now_s, sim) {
            return;
        }
        let lies_at = lost
            .and_then(|id| sim.object_pose(id))
            .map(|p| p.translation.vector);
        tracing::debug!(lost = ?lost, at = self.done, lies_at = ?lies_at, base = ?sim.state().base,
            "object lost or grasp missed");
        let fresh = library::plan(self.task, sim);
        if let (Some(id), Some(p)) = (lost, lies_at)
            && on_the_user(&p)
        {
            // a drink spilled on the participant: the researcher ends the trial
            self.give_up(format!("the {} fell on the participant", id.name()));
        } else if let Some(id) = lost
            && !fresh
                .iter()
                .any(|g| matches!(g, Subgoal::Grasp { object: Some(o) } if *o == id))
        {
            // the task's plan only carries it (the tablet is handed to the robot before the
            // photo): nobody picks it up here
            self.give_up(format!("the {} was dropped", id.name()));
        } else if self.may_start_over() {
            self.start_over(fresh, sim);
        } else if lost.is_some() {
            self.give_up(format!(
                "the object was lost again after {MAX_REGRASPS} fresh starts"
            ));
        } else {
            self.give_up(format!(
                "a grasp failed again after {MAX_REGRASPS} fresh starts"
            ));
        }
    }

    /// A task's object fell down (not on the participant: that is [`Self::regrasp_if_lost`]'s
    /// case): the participant gives up, as nobody here picks a cup up from the floor.
    fn give_up_if_fallen(&mut self, sim: &SimRobot) {
        let fallen = self.task.objects().iter().copied().find(|&id| {
            sim.held_object() != Some(id)
                && sim.object_pose(id).is_some_and(|p| {
                    let p = p.translation.vector;
                    p.z < FALLEN_BELOW_M && !on_the_user(&p)
                })
        });
        if let Some(id) = fallen {
            self.give_up(format!("the {} fell down", id.name()));
        }
    }

    /// The participant (and the researcher watching) end a trial that cannot be finished.
    fn give_up(&mut self, why: String) {
        if self.gave_up.is_none() {
            tracing::debug!(why = %why, "the participant gives up");
            self.gave_up = Some(why);
        }
    }

    /// Why the participant ended the trial, if they did: the live runner ends it there.
    pub fn gave_up(&self) -> Option<&str> {
        self.gave_up.as_deref()
    }

    /// The whole plan done and the task still not complete ([`UNFINISHED_AFTER_S`] later: the
    /// trial would have ended): what the user saw go wrong — the curtain slipped from the
    /// fingers on the pull, a press missed the switch — they start over from where things lie.
    fn start_over_if_unfinished(&mut self, now_s: f64, sim: &SimRobot) {
        if self.done < self.plan.len() {
            self.plan_done_since_s = None;
            return;
        }
        if !self.room_runs.is_empty() {
            return;
        }
        match self.plan_done_since_s {
            None => self.plan_done_since_s = Some(now_s),
            Some(t) if now_s - t >= UNFINISHED_AFTER_S => {
                tracing::debug!(task = ?self.task, objects = ?self.objects_at(sim),
                    "plan done, task not complete");
                if self.may_start_over() {
                    self.start_over(library::plan(self.task, sim), sim);
                } else {
                    self.give_up(format!(
                        "the task was not done after {MAX_REGRASPS} fresh starts"
                    ));
                }
            }
            Some(_) => {}
        }
    }

    /// A drive the collision monitor has stopped the base short of [`WAYPOINT_STOPS`] times.
    /// A waypoint (a drive that only sets up an approach): the user goes on to the next
    /// subgoal without it, as a person does who sees the robot will not get there — a fresh
    /// plan after a lost object can put one inside the monitor's stop zone of the table, where
    /// a replayed cup trial backed into it and was stopped for 400 s. A precise drive (a reach
    /// is planned from it) cannot be left out; the pose is clear, the approach was not: the
    /// user backs off to [`REDRIVE_BACK_M`] behind the pose and comes at it straight along its
    /// heading, as the reach's re-drive does (at most [`MAX_REDRIVES`] a trial, with those).
    /// A twelve-day run's Align + Room kitchen trial (seed 7, day 11) reversed at the counter
    /// diagonally towards a pose 10 cm to its side, was stopped 9 cm short, drove forward
    /// again and back for 266 s.
    fn on_blocked_drive(&mut self, monitor_stop: bool) {
        let onset = monitor_stop && !self.was_stopped;
        self.was_stopped = monitor_stop;
        let Some(&Subgoal::DriveTo(b)) = self.plan.get(self.done) else {
            return;
        };
        if !onset {
            return;
        }
        self.monitor_stops += 1;
        if self.monitor_stops < WAYPOINT_STOPS {
            return;
        }
        if !b.is_precise() {
            tracing::debug!(
                at = self.done,
                "the monitor keeps the base from a waypoint: going on without it"
            );
            self.next_subgoal();
        } else if self.redrives < MAX_REDRIVES {
            tracing::debug!(
                at = self.done,
                "the monitor keeps the base from a precise pose: backing off to come at it straight"
            );
            let back = backed_off(b.x_m, b.y_m, b.heading_rad);
            self.insert_before_current(vec![Subgoal::DriveTo(back)]);
            self.redrives += 1;
            self.monitor_stops = 0;
        }
    }

    /// Where the task's objects lie (world, m), for the debug log.
    fn objects_at(&self, sim: &SimRobot) -> Vec<(ObjectId, [f64; 3])> {
        self.task
            .objects()
            .iter()
            .filter_map(|&id| {
                let t = sim.object_pose(id)?.translation.vector;
                Some((id, [t.x, t.y, t.z]))
            })
            .collect()
    }

    /// Fresh starts left in this trial (its callers already keep out of room-path plans, whose
    /// room runs a fresh plan would no longer match).
    fn may_start_over(&self) -> bool {
        self.regrasps < MAX_REGRASPS
    }

    /// Starts over with `plan`, the task planned afresh from the scene as it is now (at most
    /// [`MAX_REGRASPS`] a trial).
    fn start_over(&mut self, mut plan: Vec<Subgoal>, sim: &SimRobot) {
        if let Some(lift_m) = lift_clear_of_furniture(sim) {
            // lift clear, fold the arm and wrist up there, then the plan's pose lowers them
            let clear = Subgoal::PoseArm(ArmTarget {
                lift_m: Some(lift_m),
                tol_m: pilot_tolerance(Dof::Lift),
                tol_rad: pilot_tolerance(Dof::WristYaw),
                ..ArmTarget::default()
            });
            let fold = match plan.first() {
                Some(Subgoal::PoseArm(stow)) => Some(Subgoal::PoseArm(ArmTarget {
                    lift_m: None,
                    ..*stow
                })),
                _ => None,
            };
            plan.splice(0..0, std::iter::once(clear).chain(fold));
        }
        self.plan = plan;
        self.held_at_plan = sim.held_object();
        self.done = 0;
        self.settled_since_s = None;
        self.plan_done_since_s = None;
        self.redrives = 0;
        self.retarget_due = true;
        self.grasp_seen_open = false;
        self.grasp_stuck_since = None;
        self.monitor_stops = 0;
        self.align = self.align_use(0);
        self.regrasps += 1;
    }

    /// The current subgoal is done (or given up): on to the next.
    fn next_subgoal(&mut self) {
        if matches!(self.plan.get(self.done), Some(Subgoal::Grasp { .. })) {
            self.retarget_due = true;
        }
        self.done += 1;
        self.settled_since_s = None;
        self.monitor_stops = 0;
        self.align = self.align_use(self.done);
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

    /// One look at the robot and the screen, every stride.
    pub fn update(&mut self, now_s: f64, sim: &SimRobot, screen: &PilotView) {
        let PilotView {
            live,
            mode,
            mapping,
            align,
            nav,
            auto_switch_pending,
            monitor_stop,
        } = *screen;
        if let Some(goals) = self.follow_room(nav, sim) {
            self.pilot.update(now_s, live, mode, mapping, &goals);
            return;
        }
        let update = |pilot: &mut ScriptedPilot, goals: &[AxisGoal]| {
            // the monitor stops the base short of something: steer first, or back off a little
            let steered: Vec<AxisGoal>;
            let goals = if monitor_stop {
                steered = monitor_detour(goals);
                &steered[..]
            } else {
                goals
            };
            // an announced automatic switch: wait for it rather than switch by hand
            let wait = auto_switch_pending
                && pilot.wanted(mode, mapping, goals) == super::pilot::Intent::ModeChord;
            pilot.update(now_s, live, mode, mapping, if wait { &[] } else { goals });
        };
        let waiting = self.follow_alignment(now_s, align);
        if waiting {
            // the fingers wait with the user: no grasp is being tried
            self.grasp_stuck_since = None;
        } else {
            self.give_up_if_fallen(sim);
            self.regrasp_if_lost(now_s, sim);
            self.start_over_if_unfinished(now_s, sim);
            self.retarget_held_reach(sim);
            self.redrive_if_out_of_reach(sim, monitor_stop);
            self.on_blocked_drive(monitor_stop);
        }
        let goals = match self.plan.get(self.done) {
            Some(_) if waiting => Vec::new(),
            Some(sub) => {
                let goals = goals_for(sub, sim);
                let settled = goals.iter().all(|g| g.error.abs() <= g.tolerance)
                    && !matches!(sub, Subgoal::Grasp { .. } | Subgoal::Release);
                let reached = sub.reached(sim);
                let coarse = !reached && self.coarse_drive(self.done, sim);
                if reached
                    || coarse
                    || (settled && self.settled_since_s.is_some_and(|t| now_s - t >= SETTLE_S))
                {
                    let st = sim.state();
                    tracing::debug!(at = self.done, subgoal = sub.kind(), reached, coarse,
                        t_s = now_s, lift_m = st.joints.lift_m, arm_m = st.joints.arm_m,
                        velocity = ?st.velocity,
                        seen = ?goals.iter().map(|g| (g.axis, g.error)).collect::<Vec<_>>(),
                        objects = ?self.objects_at(sim), "subgoal done");
                    self.next_subgoal();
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
        update(&mut self.pilot, &goals);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::kinematics::{BasePose, JointState};
    use crate::robot::sim::SimConfig;
    use crate::robot::tasks::Purpose;
    use std::f64::consts::FRAC_PI_2;

    /// A robot at the origin turned `heading_rad` from +x, and a grasp-centre reach that needs
    /// `arm_m` of extension from the origin facing +x (the arm reaches towards −y), at a height
    /// the lift can reach.
    fn reach_at(arm_m: f64, heading_rad: f64) -> (SimRobot, Subgoal) {
        let sim = SimRobot::with_config(&SimConfig {
            base: BasePose::new(0.0, 0.0, heading_rad),
            ..SimConfig::default()
        })
        .expect("robot");
        let g = nalgebra::Vector3::new(kinematics::GRASP_CENTRE_X_M, 0.0, 0.0);
        let from = kinematics::base_for_point(
            0.0,
            arm_m,
            0.0,
            0.0,
            0.0,
            g,
            nalgebra::Vector3::new(0.5, -0.5, 0.8),
        );
        // the point, moved so that from the origin it needs `arm_m`
        let point = [0.5 - from.x_m, -0.5 - from.y_m, 0.8];
        let reach = Subgoal::ReachPoint {
            point,
            tool: Tool::GraspCentre,
            tol_m: 0.01,
            wrist_rad: [0.0; 3],
            purpose: Purpose::Reach,
        };
        (sim, reach)
    }

    #[test]
    fn a_fresh_plan_lifts_a_gripper_at_a_table_clear_first() {
        // where a replayed kitchen trial's grasp closed on nothing: beside the kitchen table,
        // facing north, the arm (towards the robot's right: east) over the table's west edge
        let at_table = |lift_m: f64| {
            SimRobot::with_config(&SimConfig {
                base: BasePose::new(7.70, 2.42, FRAC_PI_2),
                joints: JointState {
                    lift_m,
                    arm_m: 0.034,
                    wrist_yaw_rad: 0.0,
                    wrist_pitch_rad: 0.0,
                    ..JointState::default()
                },
                ..SimConfig::default()
            })
            .expect("robot")
        };
        // the grasp centre is 14 cm above the lift's height with the wrist level: 0.79 m, just
        // above the 0.75 m top, where the can was
        let sim = at_table(0.65);
        let g = kinematics::forward(&sim.state().base, &sim.state().joints).grasp_centre();
        let table = home::static_box("kitchen-table").expect("the kitchen table");
        assert!(
            g.x > table.aabb.min[0] - 0.15 && g.x < table.aabb.min[0] + 0.3,
            "{g:?}"
        );
        assert!((g.z - table.aabb.max[2]).abs() < 0.15, "{g:?}");
        let lift = lift_clear_of_furniture(&sim).expect("at the table");
        assert!((lift - 0.75).abs() < 1e-9, "{lift}");
        // high above the table, and stowed in the bedroom: nothing to clear
        assert_eq!(lift_clear_of_furniture(&at_table(1.05)), None);
        let stowed = SimRobot::with_config(&SimConfig::default()).expect("robot");
        assert_eq!(lift_clear_of_furniture(&stowed), None);
    }

    #[test]
    fn a_reach_beyond_the_arms_travel_is_redriven_to_just_inside_it_from_behind() {
        let (sim, within) = reach_at(0.45, 0.0);
        assert!(redrive(&within, 0.0, TURNED_OFF_RAD, &sim).is_none());
        let (sim, beyond) = reach_at(0.58, 0.0);
        let steps = redrive(&beyond, 0.0, TURNED_OFF_RAD, &sim)
            .expect("a re-drive for a reach 6 cm beyond");
        let [
            Subgoal::PoseArm(retract),
            Subgoal::DriveTo(back),
            Subgoal::DriveTo(b),
        ] = steps[..]
        else {
            panic!("not retract, back off, drive: {steps:?}");
        };
        assert_eq!(retract.arm_m, Some(0.0));
        // from the new base the same point needs the arm 4 cm inside its travel, heading kept
        let Subgoal::ReachPoint { point, .. } = beyond else {
            unreachable!()
        };
        let g = nalgebra::Vector3::new(kinematics::GRASP_CENTRE_X_M, 0.0, 0.0);
        let (_, arm, lateral) = kinematics::arm_for_point(
            &BasePose::new(b.x_m, b.y_m, b.heading_rad),
            0.0,
            0.0,
            0.0,
            g,
            nalgebra::Vector3::from(point),
        );
        assert!((arm - (0.52 - REDRIVE_MARGIN_M)).abs() < 1e-9, "{arm}");
        assert!(lateral.abs() < 1e-9, "{lateral}");
        assert_eq!((b.heading_rad, b.tol_m), (0.0, 0.01));
        // the last leg runs straight along the heading (+x here), from 30 cm behind
        assert!((b.x_m - back.x_m - REDRIVE_BACK_M).abs() < 1e-12);
        assert!((b.y_m - back.y_m).abs() < 1e-12);
        assert_eq!(back.heading_rad, 0.0);
    }

    #[test]
    fn the_drive_to_a_held_cups_reach_is_re_aimed_where_the_reach_fits() {
        use crate::robot::home::USER_MOUTH;
        use std::f64::consts::FRAC_PI_2;

        let sim = SimRobot::with_config(&SimConfig {
            held: Some(ObjectId::Cup),
            ..SimConfig::default()
        })
        .expect("robot");
        let p_g = Tool::STRAW_TIP.in_gripper(&sim).expect("the cup is held");
        let mouth = nalgebra::Vector3::from(USER_MOUTH);
        let south = -FRAC_PI_2;
        let drive = |x_m: f64, y_m: f64, tol_m: f64| {
            Subgoal::DriveTo(BaseTarget {
                x_m,
                y_m,
                heading_rad: south,
                tol_m,
                tol_rad: 0.01,
            })
        };
        // the plan's approach to the mouth: west along y = b + 0.4, then 0.4 m south into b
        let plan_for = |arm_m: f64| {
            let b = kinematics::base_for_point(south, arm_m, 0.0, 0.0, 0.0, p_g, mouth);
            vec![
                drive(b.x_m + 0.5, b.y_m + 0.4, 0.03),
                drive(b.x_m, b.y_m + 0.4, 0.03),
                drive(b.x_m, b.y_m, 0.01),
                Subgoal::ReachPoint {
                    point: USER_MOUTH,
                    tool: Tool::STRAW_TIP,
                    tol_m: 0.01,
                    wrist_rad: [0.0; 3],
                    purpose: Purpose::Reach,
                },
            ]
        };
        let reach_arm_m = |plan: &[Subgoal]| {
            let Subgoal::DriveTo(b) = plan[2] else {
                unreachable!()
            };
            let at = BasePose::new(b.x_m, b.y_m, b.heading_rad);
            kinematics::arm_for_point(&at, 0.0, 0.0, 0.0, p_g, mouth).1
        };
        let xy = |g: &Subgoal| match g {
            Subgoal::DriveTo(b) => [b.x_m, b.y_m],
            _ => unreachable!(),
        };

        // the cup sits so that the reach needs 4 cm beyond the arm's 0.52 m
        let mut plan = plan_for(0.56);
        let before = plan.clone();
        let shift = retarget_for_held(&mut plan, 0, &sim).expect("re-aimed");
        assert!((reach_arm_m(&plan) - (0.52 - RETARGET_MARGIN_M)).abs() < 1e-9);
        assert!(
            (shift[0].abs() - 0.06).abs() < 1e-9 && shift[1].abs() < 1e-12,
            "{shift:?}"
        );
        // the leg's start moves only as far as the turn there keeps clear: where the user turns
        // at (3.385, 1.91) the disc the base sweeps (radius hypot(0.25, 0.165) m) keeps 4.05 cm
        // from the side table (y ≥ 2.25); a full 6 cm west would bring it within 3.8 cm of the
        // wheelchair's corner (3.0, 1.82), three quarters keeps 5.2 cm
        let (leg, pose) = (xy(&plan[1]), xy(&plan[2]));
        assert!((xy(&before[1])[0] - 3.385).abs() < 1e-9, "{:?}", before[1]);
        assert!((pose[0] - (xy(&before[2])[0] - 0.06)).abs() < 1e-9);
        assert!(
            (leg[0] - (xy(&before[1])[0] - 0.045)).abs() < 1e-9,
            "{leg:?}"
        );
        assert!((leg[1] - xy(&before[1])[1]).abs() < 1e-12);
        assert_eq!(xy(&plan[0]), xy(&before[0]));
        assert_eq!(plan[3], before[3]);
        // a pose 5 cm short along the heading as well: only the across part moves (the reach
        // drives the rest), and the legs keep their y
        let mut plan = plan_for(0.56);
        for g in &mut plan[1..3] {
            if let Subgoal::DriveTo(b) = g {
                b.y_m += 0.05;
            }
        }
        let before = plan.clone();
        let shift = retarget_for_held(&mut plan, 0, &sim).expect("re-aimed");
        assert!(
            (shift[0].abs() - 0.06).abs() < 1e-9 && shift[1].abs() < 1e-12,
            "{shift:?}"
        );
        for k in 1..3 {
            assert!((xy(&plan[k])[1] - xy(&before[k])[1]).abs() < 1e-12);
        }
        // a cup that leaves the reach its travel: nothing moves
        let mut plan = plan_for(0.49);
        let before = plan.clone();
        assert_eq!(retarget_for_held(&mut plan, 0, &sim), None);
        assert_eq!(plan, before);
        // a grasp before the next held reach: that reach is another grasp's
        let mut plan = plan_for(0.56);
        plan.insert(3, Subgoal::Grasp { object: None });
        assert_eq!(retarget_for_held(&mut plan, 0, &sim), None);
        // nothing held: no straw tip to aim
        let empty = SimRobot::with_config(&SimConfig::default()).expect("robot");
        assert_eq!(retarget_for_held(&mut plan_for(0.56), 0, &empty), None);
    }

    #[test]
    fn the_arms_travel_is_judged_with_the_wrist_as_the_user_aims_with_it() {
        // a point 14 cm above the grasp centre (a straw tip), 5 mm short of the arm's end
        // plus the user's 1.2 cm with the reach's level wrist
        let (sim, mut reach) = reach_at(0.525, 0.0);
        let Subgoal::ReachPoint { point, tool, .. } = &mut reach else {
            unreachable!()
        };
        *tool = Tool::Gripper([kinematics::GRASP_CENTRE_X_M, 0.0, 0.14]);
        let (point, p_g) = (
            nalgebra::Vector3::from(*point),
            tool.in_gripper(&sim).unwrap(),
        );
        assert!(redrive(&reach, 0.0, TURNED_OFF_RAD, &sim).is_none());
        let arm_from =
            |b: &BasePose, pitch: f64| kinematics::arm_for_point(b, 0.0, pitch, 0.0, p_g, point).1;
        let base = sim.state().base;
        // pitched 0.07 rad (within the user's 0.08) the way that asks more of the arm
        let pitch = if arm_from(&base, 0.07) > arm_from(&base, -0.07) {
            0.07
        } else {
            -0.07
        };
        assert!(arm_from(&base, pitch) > 0.52 + REACH_AXIS_TOL_M);
        let mut cfg = SimConfig {
            base,
            joints: sim.state().joints,
            ..SimConfig::default()
        };
        cfg.joints.wrist_yaw_rad = 0.0;
        cfg.joints.wrist_pitch_rad = pitch;
        cfg.joints.wrist_roll_rad = 0.0;
        let pitched = SimRobot::with_config(&cfg).expect("robot");
        let steps = redrive(&reach, 0.0, TURNED_OFF_RAD, &pitched).expect("beyond as aimed");
        // the re-driven pose leaves the arm 4 cm inside its travel with the wrist as it is
        let Some(Subgoal::DriveTo(b)) = steps.last() else {
            panic!("{steps:?}")
        };
        let arm = arm_from(&BasePose::new(b.x_m, b.y_m, b.heading_rad), pitch);
        assert!((arm - (0.52 - REDRIVE_MARGIN_M)).abs() < 1e-9, "{arm}");
        // pitched beyond the user's tolerance the reach's wrist counts (it is yet to be set)
        cfg.joints.wrist_pitch_rad = 2.0 * pitch;
        let far_off = SimRobot::with_config(&cfg).expect("robot");
        assert!(redrive(&reach, 0.0, TURNED_OFF_RAD, &far_off).is_none());
    }

    #[test]
    fn a_base_turned_off_the_plans_heading_is_squared_up_in_place_first() {
        // planned at heading 0 with the point 30 cm ahead (the base corrects that along its
        // heading), the base turned 0.25 rad: the arm would need more than its travel
        let (sim, mut reach) = reach_at(0.5, 0.25);
        let Subgoal::ReachPoint {
            ref mut point,
            wrist_rad,
            ..
        } = reach
        else {
            unreachable!()
        };
        point[0] += 0.3;
        let point = *point;
        let g = nalgebra::Vector3::new(kinematics::GRASP_CENTRE_X_M, 0.0, 0.0);
        let arm_turned = |h: f64| {
            let [y, p, r] = wrist_rad;
            kinematics::arm_for_point(&BasePose::new(0.0, 0.0, h), y, p, r, g, point.into()).1
        };
        assert!(
            arm_turned(0.25) > 0.52 + REACH_AXIS_TOL_M,
            "{}",
            arm_turned(0.25)
        );
        let steps = redrive(&reach, 0.0, TURNED_OFF_RAD, &sim).expect("out of travel as turned");
        let [Subgoal::PoseArm(retract), Subgoal::DriveTo(turn)] = steps[..] else {
            panic!("not retract, turn: {steps:?}");
        };
        assert_eq!(retract.arm_m, Some(0.0));
        assert_eq!((turn.x_m, turn.y_m, turn.heading_rad), (0.0, 0.0, 0.0));
        // the same base at the plan's heading needs no re-drive at all
        assert!(arm_turned(0.0) <= 0.52);
        let (sim, _) = reach_at(0.5, 0.0);
        assert!(redrive(&reach, 0.0, TURNED_OFF_RAD, &sim).is_none());
    }

    #[test]
    fn a_visibly_turned_base_is_squared_up_even_when_the_reach_is_within_travel() {
        // a misdecoded turn left the base 0.3 rad off the plan's heading; from there the arm
        // still reaches the point, but the along-heading offset the base would have to drive
        // grows as the arm goes out
        let (sim, reach) = reach_at(0.3, 0.3);
        let Subgoal::ReachPoint { point, .. } = reach else {
            unreachable!()
        };
        let g = nalgebra::Vector3::new(kinematics::GRASP_CENTRE_X_M, 0.0, 0.0);
        let (_, arm_turned, _) = kinematics::arm_for_point(
            &BasePose::new(0.0, 0.0, 0.3),
            0.0,
            0.0,
            0.0,
            g,
            point.into(),
        );
        assert!((0.0..=0.52).contains(&arm_turned), "{arm_turned}");
        let steps = redrive(&reach, 0.0, TURNED_OFF_RAD, &sim).expect("squared up");
        let [Subgoal::PoseArm(retract), Subgoal::DriveTo(turn)] = steps[..] else {
            panic!("not retract, turn: {steps:?}");
        };
        assert_eq!(retract.arm_m, Some(0.0));
        assert_eq!((turn.x_m, turn.y_m, turn.heading_rad), (0.0, 0.0, 0.0));
        // a few degrees off are left to the reach, and so is any turn where the alignment
        // turned the base
        let (sim, reach) = reach_at(0.3, 0.5 * TURNED_OFF_RAD);
        assert!(redrive(&reach, 0.0, TURNED_OFF_RAD, &sim).is_none());
        let (sim, reach) = reach_at(0.3, 0.3);
        assert!(redrive(&reach, 0.0, f64::INFINITY, &sim).is_none());
    }

    /// A pilot of `task` and the index of its plan's grasp of `object`.
    fn grasp_pilot(task: &Task, sim: &SimRobot, object: ObjectId) -> (TaskPilot, usize) {
        use crate::signal::sim::SimControl;
        use crate::study::pilot::PilotConfig;

        let pilot = ScriptedPilot::new(SimControl::detached(), PilotConfig::default());
        let tp = TaskPilot::new(pilot, task, sim);
        let grasp = tp
            .plan
            .iter()
            .position(|g| matches!(g, Subgoal::Grasp { object: Some(o) } if *o == object))
            .expect("the task grasps the object");
        (tp, grasp)
    }

    fn cup_pilot(task: &Task, sim: &SimRobot) -> (TaskPilot, usize) {
        grasp_pilot(task, sim, ObjectId::Cup)
    }

    #[test]
    fn losing_the_carried_cup_starts_the_task_over_a_bounded_number_of_times() {
        let task = Task::new(TaskId::DrinkFromCup, 1);
        let sim = task.start().expect("robot");
        let (mut tp, grasp) = cup_pilot(&task, &sim);
        // before the grasp nothing is missing
        tp.done = grasp;
        tp.regrasp_if_lost(0.0, &sim);
        assert_eq!(tp.progress().0, grasp);
        // past it with an empty gripper (the cup fell): plan again, from the start
        for n in 1..=MAX_REGRASPS {
            tp.done = grasp + 2;
            tp.regrasp_if_lost(0.0, &sim);
            assert_eq!(tp.progress(), (0, task.plan(&sim).len()), "start {n}");
        }
        // then the user gives up, and the runner ends the trial there
        assert_eq!(tp.gave_up(), None);
        tp.done = grasp + 2;
        tp.regrasp_if_lost(0.0, &sim);
        assert_eq!(tp.progress().0, grasp + 2);
        assert_eq!(
            tp.gave_up(),
            Some("the object was lost again after 2 fresh starts")
        );
    }

    #[test]
    fn a_cup_lost_on_the_participant_ends_the_trial_instead_of_a_fresh_start() {
        use crate::robot::home::{Placement, USER_MOUTH};

        // the cup lies at the user's face (as one did when a misdecoded command opened the
        // gripper at the mouth): a drink spilled on them, which nobody regrasps
        let mut task = Task::new(TaskId::DrinkFromCup, 1);
        let at_face = Placement::on(USER_MOUTH[0] + 0.05, USER_MOUTH[1], 0.0, 0.75);
        task.setup.places.push((ObjectId::Cup, at_face));
        let sim = task.start().expect("robot");
        let (mut tp, grasp) = cup_pilot(&task, &sim);
        tp.done = grasp + 2;
        tp.regrasp_if_lost(0.0, &sim);
        assert_eq!(tp.gave_up(), Some("the cup fell on the participant"));
        assert_eq!(tp.progress().0, grasp + 2, "no fresh start");
    }

    #[test]
    fn near_a_precise_pose_the_user_squares_up_and_creeps_along_its_heading() {
        use crate::robot::tasks::BaseTarget;

        // the base at the origin facing +x; the pose 10 cm ahead along a heading 0.3 rad
        // left, `side` metres to its left
        let goals = |side: f64, heading_rad: f64| {
            let sim = SimRobot::with_config(&SimConfig {
                base: BasePose::new(0.0, 0.0, heading_rad),
                ..SimConfig::default()
            })
            .expect("robot");
            let h: f64 = 0.3;
            let pose = BasePose::new(
                0.1 * h.cos() - side * h.sin(),
                0.1 * h.sin() + side * h.cos(),
                h,
            );
            goals_for(&Subgoal::DriveTo(BaseTarget::precise(pose)), &sim)
        };
        let of = |g: &[AxisGoal], dof: Dof| g.iter().find(|g| g.axis == dof).map(|g| g.error);
        // 3 cm to the side: turn to the pose's heading (not towards the point) first ...
        let g = goals(0.03, 0.0);
        assert!((of(&g, Dof::BaseAngular).expect("a turn") - 0.3).abs() < 1e-9);
        assert_eq!(of(&g, Dof::BaseLinear), None, "no drive before squaring up");
        // ... then drive along it the 10 cm; the arm takes up the 3 cm
        let g = goals(0.03, 0.3);
        assert!((of(&g, Dof::BaseLinear).expect("a drive") - 0.1).abs() < 1e-9);
        // 10 cm to the side is more than the arm should take up: face the point as before
        let g = goals(0.10, 0.0);
        let bearing = (0.1 * 0.3f64.sin() + 0.1 * 0.3f64.cos())
            .atan2(0.1 * 0.3f64.cos() - 0.1 * 0.3f64.sin());
        assert!((of(&g, Dof::BaseAngular).expect("a turn") - bearing).abs() < 1e-9);
    }

    #[test]
    fn a_task_object_fallen_off_the_furniture_ends_the_trial() {
        use crate::robot::home::Placement;

        // on the table the cup is no reason to stop
        let task = Task::new(TaskId::LidOnCup, 3);
        let sim = task.start().expect("robot");
        let (mut tp, _) = grasp_pilot(&task, &sim, ObjectId::Lid);
        tp.give_up_if_fallen(&sim);
        assert_eq!(tp.gave_up(), None);
        // knocked off the table onto the floor beside it, as in a replayed trial: no plan
        // reaches it, the participant gives up
        let mut task = Task::new(TaskId::LidOnCup, 3);
        let floor = Placement::on(2.85, 2.97, 0.0, 0.0);
        task.setup.places.push((ObjectId::Cup, floor));
        let sim = task.start().expect("robot");
        let (mut tp, _) = grasp_pilot(&task, &sim, ObjectId::Lid);
        tp.give_up_if_fallen(&sim);
        assert_eq!(tp.gave_up(), Some("the cup fell down"));
        // an object the task does not use may lie anywhere
        let mut task = Task::new(TaskId::TurnOffLight, 3);
        task.setup.places.push((ObjectId::Cup, floor));
        let sim = task.start().expect("robot");
        let pilot = ScriptedPilot::new(
            crate::signal::sim::SimControl::detached(),
            crate::study::pilot::PilotConfig::default(),
        );
        let mut tp = TaskPilot::new(pilot, &task, &sim);
        tp.give_up_if_fallen(&sim);
        assert_eq!(tp.gave_up(), None);
    }

    #[test]
    fn a_waypoint_the_monitor_keeps_the_base_from_is_left_out_and_a_pose_approached_straight() {
        let task = Task::new(TaskId::DrinkFromCup, 1);
        let sim = task.start().expect("robot");
        let (mut tp, _) = cup_pilot(&task, &sim);
        let drive = |tp: &TaskPilot, i: usize| match tp.plan[i] {
            Subgoal::DriveTo(b) => Some(b.is_precise()),
            _ => None,
        };
        // the cup plan's first drive is the waypoint 0.6 m behind the grasp pose, then the
        // precise drive to it
        let waypoint = (0..tp.plan.len())
            .find(|&i| drive(&tp, i) == Some(false))
            .expect("a waypoint");
        assert_eq!(drive(&tp, waypoint + 1), Some(true));
        tp.done = waypoint;
        // a held base counts once per stop, however long the stop lasts
        for stop in 1..WAYPOINT_STOPS {
            for held in [true, true, true, false] {
                tp.on_blocked_drive(held);
            }
            assert_eq!(tp.progress().0, waypoint, "stop {stop}");
        }
        tp.on_blocked_drive(true);
        assert_eq!(tp.progress().0, waypoint + 1);
        // a precise drive is never left out (a reach is computed from it): after three stops
        // the user backs off 30 cm behind the pose, along its heading, to come at it straight
        let Subgoal::DriveTo(pose) = tp.plan[waypoint + 1] else {
            panic!("a drive")
        };
        let len = tp.plan.len();
        for redrive in 0..MAX_REDRIVES as usize {
            for held in [false, true].repeat(WAYPOINT_STOPS as usize) {
                tp.on_blocked_drive(held);
            }
            // the back-offs before stay in the plan, done
            let at = waypoint + 1 + redrive;
            assert_eq!(tp.progress().0, at, "redrive {redrive}");
            assert_eq!(tp.plan.len(), len + redrive + 1);
            assert_eq!(tp.plan[at + 1], Subgoal::DriveTo(pose), "the pose is next");
            let Subgoal::DriveTo(back) = tp.plan[at] else {
                panic!("a drive")
            };
            assert!(!back.is_precise());
            assert_eq!(back.heading_rad, pose.heading_rad);
            let (dx, dy) = (pose.x_m - back.x_m, pose.y_m - back.y_m);
            assert!((dx.hypot(dy) - 0.3).abs() < 1e-9, "{dx} {dy}");
            assert!(
                (dy.atan2(dx) - pose.heading_rad).abs() < 1e-9,
                "behind, along the heading"
            );
            // the back-off reached, the precise drive is next again
            tp.next_subgoal();
        }
        // at most MAX_REDRIVES a trial: then the user keeps trying
        let len = tp.plan.len();
        for held in [true, false].repeat(2 * WAYPOINT_STOPS as usize) {
            tp.on_blocked_drive(held);
        }
        assert_eq!(tp.plan.len(), len);
    }

    #[test]
    fn a_plan_done_without_doing_the_task_is_started_over_a_bounded_number_of_times() {
        use crate::signal::sim::SimControl;
        use crate::study::pilot::PilotConfig;

        // the curtain task's plan done, the curtain where it was (it slipped on the pull)
        let task = Task::new(TaskId::AdjustCurtains, 1);
        let sim = task.start().expect("robot");
        let pilot = ScriptedPilot::new(SimControl::detached(), PilotConfig::default());
        let mut tp = TaskPilot::new(pilot, &task, &sim);
        let n = tp.plan.len();
        // mid-plan nothing happens, however long it takes
        tp.done = n - 1;
        tp.start_over_if_unfinished(0.0, &sim);
        tp.start_over_if_unfinished(100.0, &sim);
        assert_eq!(tp.progress(), (n - 1, n));
        let mut t = 200.0;
        for start in 1..=MAX_REGRASPS {
            tp.done = n;
            tp.start_over_if_unfinished(t, &sim);
            tp.start_over_if_unfinished(t + 0.5 * UNFINISHED_AFTER_S, &sim);
            assert_eq!(tp.progress().0, n, "a look first ({start})");
            tp.start_over_if_unfinished(t + UNFINISHED_AFTER_S, &sim);
            assert_eq!(tp.progress(), (0, n), "start {start}");
            t += 100.0;
        }
        // then the user gives up
        tp.done = n;
        tp.start_over_if_unfinished(t, &sim);
        assert_eq!(tp.gave_up(), None);
        tp.start_over_if_unfinished(t + 10.0, &sim);
        assert_eq!(tp.progress().0, n);
        assert_eq!(
            tp.gave_up(),
            Some("the task was not done after 2 fresh starts")
        );
    }

    /// `task`'s starting scene with the fingers `gripper_m` apart.
    fn with_gripper(task: &Task, gripper_m: f64) -> SimRobot {
        let mut cfg = task.setup.clone();
        cfg.joints.gripper_m = gripper_m;
        SimRobot::with_config(&cfg).expect("robot")
    }

    #[test]
    fn fingers_closed_on_nothing_at_a_grasp_start_the_task_over() {
        use crate::signal::sim::SimControl;
        use crate::study::pilot::PilotConfig;

        let task = Task::new(TaskId::DrinkFromCup, 1);
        let (open, closed) = (with_gripper(&task, 0.09), with_gripper(&task, 0.0));
        let (mut tp, grasp) = cup_pilot(&task, &open);
        // arriving at the grasp with the fingers closed is not a miss: they have not closed yet
        tp.done = grasp;
        tp.regrasp_if_lost(0.0, &closed);
        assert_eq!(tp.progress().0, grasp);
        // open, then closed with nothing in them: a miss
        tp.regrasp_if_lost(0.0, &open);
        assert_eq!(tp.progress().0, grasp);
        tp.regrasp_if_lost(0.0, &closed);
        assert_eq!(tp.progress().0, 0);

        // the same at the curtain's edge, which is no object (a replayed trial closed the
        // fingers beside the handle and waited there until the time limit)
        let task = Task::new(TaskId::AdjustCurtains, 1);
        let (open, closed) = (with_gripper(&task, 0.09), with_gripper(&task, 0.0));
        let pilot = ScriptedPilot::new(SimControl::detached(), PilotConfig::default());
        let mut tp = TaskPilot::new(pilot, &task, &open);
        let grasp = tp
            .plan
            .iter()
            .position(|g| matches!(g, Subgoal::Grasp { object: None }))
            .expect("the curtain task grasps the edge");
        tp.done = grasp;
        tp.regrasp_if_lost(0.0, &open);
        assert_eq!(tp.progress().0, grasp);
        tp.regrasp_if_lost(0.0, &closed);
        assert_eq!(tp.progress().0, 0);
    }

    #[test]
    fn fingers_that_do_not_close_at_a_grasp_for_fifteen_seconds_are_a_missed_grasp() {
        let task = Task::new(TaskId::DrinkFromCup, 1);
        // open 8 cm and staying so: pressed against something
        let stuck = with_gripper(&task, 0.08);
        let (mut tp, grasp) = cup_pilot(&task, &stuck);
        tp.done = grasp;
        for t in [100.0, 105.0, 100.0 + GRASP_STUCK_S - 0.1] {
            tp.regrasp_if_lost(t, &stuck);
            assert_eq!(tp.progress().0, grasp, "at {t} s");
        }
        // closing resets the wait: 5 mm closer is progress
        let closing = with_gripper(&task, 0.08 - GRASP_PROGRESS_M);
        tp.regrasp_if_lost(100.0 + GRASP_STUCK_S, &closing);
        assert_eq!(tp.progress().0, grasp);
        tp.regrasp_if_lost(100.0 + 2.0 * GRASP_STUCK_S - 0.1, &closing);
        assert_eq!(tp.progress().0, grasp);
        tp.regrasp_if_lost(100.0 + 2.0 * GRASP_STUCK_S, &closing);
        assert_eq!(tp.progress().0, 0, "a fresh start");
    }

    #[test]
    fn the_wrong_object_in_the_fingers_is_a_missed_grasp() {
        let mut task = Task::new(TaskId::LidOnCup, 1);
        let sim = task.start().expect("robot");
        let (mut tp, grasp) = grasp_pilot(&task, &sim, ObjectId::Lid);
        // the cup in the gripper at the lid's grasp
        task.setup.held = Some(ObjectId::Cup);
        let holding_cup = task.start().expect("robot");
        tp.done = grasp;
        tp.regrasp_if_lost(0.0, &holding_cup);
        assert_eq!(tp.progress().0, 0, "a fresh start");
        // the lid itself is the grasp done, not a miss
        task.setup.held = Some(ObjectId::Lid);
        let holding_lid = task.start().expect("robot");
        tp.done = grasp;
        tp.regrasp_if_lost(0.0, &holding_lid);
        assert_eq!(tp.progress().0, grasp);
    }

    #[test]
    fn the_object_a_release_lets_go_of_is_put_down_not_lost() {
        // the lid-on-cup plan's release, the gripper open and empty
        let task = Task::new(TaskId::LidOnCup, 1);
        let open = with_gripper(&task, 0.09);
        let (mut tp, grasp) = grasp_pilot(&task, &open, ObjectId::Lid);
        let release = tp
            .plan
            .iter()
            .position(|g| matches!(g, Subgoal::Release))
            .expect("the lid is released");
        assert!(release > grasp + 1);
        tp.done = release;
        tp.regrasp_if_lost(0.0, &open);
        assert_eq!(tp.progress().0, release, "letting go is no loss");
        // carrying it over to the cup with the fingers empty is: it fell
        tp.done = release - 1;
        tp.regrasp_if_lost(0.0, &open);
        assert_eq!(tp.progress().0, 0, "a fresh start");
    }

    #[test]
    fn a_dropped_towel_is_picked_up_again_and_a_dropped_tablet_ends_the_trial() {
        use crate::robot::home::{Placement, SIDE_TABLE_TOP_M};

        // the wipe starts with the towel in the gripper: its plan has no grasp
        let mut task = Task::new(TaskId::TowelWipeTable, 1);
        let sim = task.start().expect("robot");
        let pilot = || {
            ScriptedPilot::new(
                crate::signal::sim::SimControl::detached(),
                crate::study::pilot::PilotConfig::default(),
            )
        };
        let mut tp = TaskPilot::new(pilot(), &task, &sim);
        assert!(!tp.plan.iter().any(|g| matches!(g, Subgoal::Grasp { .. })));
        tp.done = 3;
        tp.regrasp_if_lost(0.0, &sim);
        assert_eq!(tp.progress().0, 3, "still held");
        // a misdecoded opening dropped it on the table mid-wipe: a fresh plan picks it up
        task.setup.held = None;
        let on_table = Placement::on(3.0, 2.6, 0.0, SIDE_TABLE_TOP_M);
        task.setup.places.push((ObjectId::SmallTowel, on_table));
        let dropped = task.start().expect("robot");
        tp.regrasp_if_lost(0.0, &dropped);
        assert_eq!(tp.progress().0, 0, "a fresh start");
        assert_eq!(tp.gave_up(), None);
        let grasp = tp.plan.iter().position(
            |g| matches!(g, Subgoal::Grasp { object: Some(o) } if *o == ObjectId::SmallTowel),
        );
        let first_wipe = tp.plan.iter().position(|g| {
            matches!(
                g,
                Subgoal::ReachPoint {
                    tool: Tool::Held(_),
                    ..
                }
            )
        });
        assert!(grasp.is_some() && grasp < first_wipe, "{:?}", tp.plan);

        // the tablet is handed over before the photo: dropped, nobody here picks it up
        let mut task = Task::new(TaskId::AquariumPhoto, 1);
        let sim = task.start().expect("robot");
        let mut tp = TaskPilot::new(pilot(), &task, &sim);
        tp.done = 1;
        task.setup.held = None;
        tp.regrasp_if_lost(0.0, &task.start().expect("robot"));
        assert_eq!(tp.gave_up(), Some("the tablet was dropped"));
    }

    #[test]
    fn a_reach_with_the_wrist_a_little_off_brings_the_point_itself_to_its_target() {
        let (sim, reach) = reach_at(0.3, 0.0);
        // the wrist pitched 0.06 rad off the reach's level one (within the user's 0.08 for it)
        let mut cfg = SimConfig {
            base: sim.state().base,
            joints: sim.state().joints,
            ..SimConfig::default()
        };
        cfg.joints.wrist_yaw_rad = 0.0;
        cfg.joints.wrist_pitch_rad = 0.06;
        cfg.joints.wrist_roll_rad = 0.0;
        let tilted = SimRobot::with_config(&cfg).expect("robot");
        let Subgoal::ReachPoint { point, tool, .. } = &reach else {
            unreachable!()
        };
        // the joints moved by the errors the user acts on; where the point lands is read off
        // the simulator's forward kinematics, not the inverse kinematics the errors came from
        let landed = |error: &dyn Fn(Dof) -> f64| {
            let mut moved = cfg.clone();
            moved.joints.lift_m += error(Dof::Lift);
            moved.joints.arm_m += error(Dof::Arm);
            moved.base.x_m += error(Dof::BaseLinear);
            let robot = SimRobot::with_config(&moved).expect("robot");
            let at = tool.world(&robot).expect("the grasp centre");
            (at - nalgebra::Vector3::from(*point)).norm()
        };
        let goals = goals_for(&reach, &tilted);
        let seen = |dof| {
            goals
                .iter()
                .find(|g| g.axis == dof)
                .map_or(0.0, |g| g.error)
        };
        assert!(landed(&seen) < 0.001, "{} m off", landed(&seen));
        // the plan's errors take the wrist at its target: they leave the point centimetres off
        let planned = reach.error(&tilted);
        let planned = |dof: Dof| planned[dof.index()].unwrap_or(0.0);
        assert!(landed(&planned) > 0.005, "{} m off", landed(&planned));
        // with the wrist outside the user's tolerance the plan's errors stand (it is turned
        // first)
        cfg.joints.wrist_pitch_rad += 0.1;
        let far = SimRobot::with_config(&cfg).expect("robot");
        let (goals, planned) = (goals_for(&reach, &far), reach.error(&far));
        for g in goals
            .iter()
            .filter(|g| matches!(g.axis, Dof::Lift | Dof::Arm))
        {
            assert_eq!(Some(g.error), planned[g.axis.index()]);
        }
    }

    #[test]
    fn a_reach_is_brought_closer_per_joint_than_a_pose() {
        let (sim, reach) = reach_at(0.3, 0.0);
        let arm = |goals: Vec<AxisGoal>| {
            goals
                .into_iter()
                .find(|g| g.axis == Dof::Arm)
                .map(|g| g.tolerance)
        };
        assert_eq!(arm(goals_for(&reach, &sim)), Some(REACH_AXIS_TOL_M));
        let pose = Subgoal::PoseArm(ArmTarget {
            arm_m: Some(0.3),
            tol_m: 0.01,
            tol_rad: 0.05,
            ..ArmTarget::default()
        });
        assert_eq!(arm(goals_for(&pose, &sim)), Some(pilot_tolerance(Dof::Arm)));
    }
}
