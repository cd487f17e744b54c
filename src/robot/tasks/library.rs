//! Setups and plans of every task. Plans are computed from where things actually are (the seed
//! moves objects a little), with the inverse kinematics of `kinematics`. Base poses are chosen
//! so the straight drives and turns between them keep clear of the furniture (see the map in
//! `home`).

use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::Vector3;

use super::TaskId;
use super::plan::{ArmTarget, BaseTarget, Purpose, Subgoal, Tool};
use crate::robot::home::{self, ObjectId, Placement};
use crate::robot::kinematics::{self, BasePose, FINGER_END_M, GRASP_CENTRE_X_M, JointState};
use crate::robot::sim::{SimConfig, SimRobot};

const SOUTH: f64 = -FRAC_PI_2;
const NORTH: f64 = FRAC_PI_2;
const EAST: f64 = 0.0;
/// Wrist straight out (yaw, pitch, roll) and pointing down.
const OUT: [f64; 3] = [0.0, 0.0, 0.0];
/// Pitch −1.57 rad is the bottom of Stretch's pitch range.
const DOWN: [f64; 3] = [0.0, -1.57, 0.0];
const OPEN_M: f64 = 0.09;
/// Base y on the side table's north side (facing east, the arm reaches south over the table).
const NORTH_SIDE_Y_M: f64 = 3.07;

/// Arm extension that reaches `y_m` from the table's north side with the wrist pointing down.
fn arm_from_north(y_m: f64) -> f64 {
    NORTH_SIDE_Y_M + kinematics::MAST_Y_M - kinematics::ARM_TUBE_M - y_m
}

/// A waypoint `back_m` behind a base pose (against its heading).
fn behind(b: &BasePose, back_m: f64) -> Subgoal {
    drive(
        b.x_m - back_m * b.heading_rad.cos(),
        b.y_m - back_m * b.heading_rad.sin(),
        b.heading_rad,
    )
}

fn grasp_g() -> Vector3<f64> {
    Vector3::new(GRASP_CENTRE_X_M, 0.0, 0.0)
}

/// The setup of a task for a seed.
pub fn setup(id: TaskId, seed: u64) -> SimConfig {
    let base = SimConfig {
        seed,
        ..SimConfig::default()
    };
    let on_dresser = |x: f64| Placement::on(x, 4.7, 0.0, home::DRESSER_TOP_M);
    match id {
        TaskId::DrinkFromCup => base,
        TaskId::LidOnCup => SimConfig {
            base: BasePose::new(3.9, NORTH_SIDE_Y_M, EAST),
            ..base
        },
        TaskId::ScratchShoulder => SimConfig {
            base: BasePose::new(2.24, 2.6, EAST),
            ..base
        },
        TaskId::TowelWipeTable => SimConfig {
            base: BasePose::new(3.9, NORTH_SIDE_Y_M, EAST),
            joints: JointState {
                lift_m: 0.6,
                arm_m: 0.0,
                wrist_yaw_rad: 0.0,
                wrist_pitch_rad: -1.57,
                wrist_roll_rad: 0.0,
                ..JointState::default()
            },
            held: Some(ObjectId::SmallTowel),
            places: vec![
                (ObjectId::Cup, on_dresser(2.7)),
                (ObjectId::Lid, on_dresser(3.0)),
            ],
            ..base
        },
        TaskId::EnergyDrinkKitchen => SimConfig {
            base: BasePose::new(4.3, 2.45, EAST),
            ..base
        },
        TaskId::TowelWipeFace => SimConfig {
            places: vec![
                (
                    ObjectId::SmallTowel,
                    Placement::on(3.05, 2.6, 0.0, home::SIDE_TABLE_TOP_M),
                ),
                (ObjectId::Cup, on_dresser(2.7)),
                (ObjectId::Lid, on_dresser(3.0)),
            ],
            ..base
        },
        TaskId::BringTowel => SimConfig {
            base: BasePose::new(2.3, 3.5, PI),
            ..base
        },
        TaskId::AquariumPhoto => SimConfig {
            base: BasePose::new(3.3, 0.9, EAST),
            joints: JointState {
                lift_m: 0.6,
                arm_m: 0.0,
                wrist_yaw_rad: 0.0,
                wrist_pitch_rad: 0.0,
                wrist_roll_rad: 0.0,
                ..JointState::default()
            },
            held: Some(ObjectId::Tablet),
            ..base
        },
        TaskId::TurnOffLight => SimConfig {
            base: BasePose::new(4.3, 2.7, NORTH),
            ..base
        },
        TaskId::AdjustCurtains => SimConfig {
            base: BasePose::new(1.2, 1.4, SOUTH),
            ..base
        },
        TaskId::OpenDoor => SimConfig {
            base: BasePose::new(4.2, 2.45, EAST),
            door_angle_rad: 0.0,
            ..base
        },
    }
}

fn drive(x_m: f64, y_m: f64, heading_rad: f64) -> Subgoal {
    Subgoal::DriveTo(BaseTarget {
        x_m,
        y_m,
        heading_rad,
        tol_m: 0.03,
        tol_rad: 0.03,
    })
}

fn drive_precise(b: BasePose) -> Subgoal {
    Subgoal::DriveTo(BaseTarget::precise(b))
}

fn pose(
    lift: Option<f64>,
    arm: Option<f64>,
    wrist: Option<[f64; 3]>,
    gripper: Option<f64>,
) -> Subgoal {
    Subgoal::PoseArm(ArmTarget {
        lift_m: lift.map(|l| l.clamp(0.0, 1.1)),
        arm_m: arm.map(|a| a.clamp(0.0, 0.52)),
        wrist_yaw_rad: wrist.map(|w| w[0]),
        wrist_pitch_rad: wrist.map(|w| w[1]),
        wrist_roll_rad: wrist.map(|w| w[2]),
        gripper_m: gripper,
        tol_m: 0.01,
        tol_rad: 0.03,
    })
}

fn reach(
    point: Vector3<f64>,
    tool: Tool,
    wrist: [f64; 3],
    tol_m: f64,
    purpose: Purpose,
) -> Subgoal {
    Subgoal::ReachPoint {
        point: [point.x, point.y, point.z],
        tool,
        tol_m,
        wrist_rad: wrist,
        purpose,
    }
}

/// Base pose and lift for a gripper point to reach `point` with the arm out by `arm_m`.
fn approach(
    heading: f64,
    arm_m: f64,
    wrist: [f64; 3],
    p_g: Vector3<f64>,
    point: Vector3<f64>,
) -> (BasePose, f64) {
    let b = kinematics::base_for_point(heading, arm_m, wrist[0], wrist[1], wrist[2], p_g, point);
    let (lift, _, _) = kinematics::arm_for_point(&b, wrist[0], wrist[1], wrist[2], p_g, point);
    (b, lift)
}

/// The gap (m) a base pose for a grasp keeps between its footprint and the furniture and walls
/// the LiDAR sees. The collision monitor's zone is the footprint 2 cm wider each side; a drive
/// along the heading a gesture pulse (up to 0.05 rad) off it swings the zone's front corner
/// another 8 mm sideways; and the user ends a precise drive up to a few centimetres to its side
/// (the arm takes that up). 6 cm leaves 3.2 cm of that: a replayed cup trial whose plan kept 4.7
/// cm ended its drive 2.2 cm towards the table, turned 0.037 rad to it, and was stopped, backed
/// off and stopped again there for 500 s.
const APPROACH_CLEARANCE_M: f64 = 0.06;
/// The most a grasp's arm is extended to keep [`APPROACH_CLEARANCE_M`] (of its 0.52 m).
const APPROACH_ARM_MAX_M: f64 = 0.48;

/// The gap (m, in the LiDAR's plane) from a point to the nearest static box that reaches that
/// plane (walls, furniture, the wheelchair).
fn gap_to_furniture_m(x_m: f64, y_m: f64) -> f64 {
    home::STATIC_BOXES
        .iter()
        .filter(|sb| {
            sb.aabb.min[2] <= kinematics::LIDAR_Z_M && kinematics::LIDAR_Z_M <= sb.aabb.max[2]
        })
        .map(|sb| {
            let dx = (sb.aabb.min[0] - x_m).max(x_m - sb.aabb.max[0]).max(0.0);
            let dy = (sb.aabb.min[1] - y_m).max(y_m - sb.aabb.max[1]).max(0.0);
            dx.hypot(dy)
        })
        .fold(f64::INFINITY, f64::min)
}

/// The smallest gap (m, in the LiDAR's plane) between the base's footprint at `b` and the
/// static boxes that reach that plane, measured from points 2 cm apart along the outline.
fn footprint_clearance_m(b: &BasePose) -> f64 {
    use kinematics::{BASE_HALF_WIDTH_M, BASE_X_MAX_M, BASE_X_MIN_M};
    let mut outline = Vec::new();
    let (len, w) = (BASE_X_MAX_M - BASE_X_MIN_M, 2.0 * BASE_HALF_WIDTH_M);
    for k in 0..=(len / 0.02).ceil() as usize {
        let x = (BASE_X_MIN_M + k as f64 * 0.02).min(BASE_X_MAX_M);
        outline.extend([(x, -BASE_HALF_WIDTH_M), (x, BASE_HALF_WIDTH_M)]);
    }
    for k in 0..=(w / 0.02).ceil() as usize {
        let y = (-BASE_HALF_WIDTH_M + k as f64 * 0.02).min(BASE_HALF_WIDTH_M);
        outline.extend([(BASE_X_MIN_M, y), (BASE_X_MAX_M, y)]);
    }
    outline
        .iter()
        .map(|&(x, y)| {
            let p = b.to_world(Vector3::new(x, y, 0.0));
            gap_to_furniture_m(p.x, p.y)
        })
        .fold(f64::INFINITY, f64::min)
}

/// The smallest gap (m) between the disc the base's footprint sweeps turning in place at `b`
/// (radius: its farthest corner, 0.30 m) and the static boxes in the LiDAR's plane; negative
/// when a turn there would reach into one.
fn turning_clearance_m(b: &BasePose) -> f64 {
    gap_to_furniture_m(b.x_m, b.y_m) - kinematics::base_circumscribed_radius_m()
}

/// Whether a drive's pose moved from `from` to `to` keeps the base as clear of the furniture
/// as the plans keep a grasp's (`APPROACH_CLEARANCE_M`), or at least as clear as it was.
/// `turning`: the user turns the base in place there (a waypoint between legs), so the disc
/// that turn sweeps counts, not the footprint at the pose's heading. A replayed cup trial's
/// re-aimed waypoint 6 cm nearer the wheelchair had the base turn into it and stick there.
pub fn keeps_clear(from: &BasePose, to: &BasePose, turning: bool) -> bool {
    let gap = |b: &BasePose| {
        if turning {
            turning_clearance_m(b)
        } else {
            footprint_clearance_m(b)
        }
    };
    gap(to) >= APPROACH_CLEARANCE_M.min(gap(from)) - 1e-9
}

/// The approach `at(arm)` (base pose, lift) with the arm extended from `arm_m` in 5 mm steps
/// (up to [`APPROACH_ARM_MAX_M`]) until the base keeps [`APPROACH_CLEARANCE_M`] from the
/// furniture; `at(arm_m)` when no extension does.
fn clear_of_furniture(arm_m: f64, at: impl Fn(f64) -> (BasePose, f64)) -> (BasePose, f64) {
    let mut arm = arm_m;
    while arm <= APPROACH_ARM_MAX_M + 1e-9 {
        let (b, lift) = at(arm);
        if footprint_clearance_m(&b) >= APPROACH_CLEARANCE_M {
            return (b, lift);
        }
        arm += 0.005;
    }
    at(arm_m)
}

fn object_centre(sim: &SimRobot, id: ObjectId) -> Vector3<f64> {
    sim.object_pose(id)
        .map(|p| p.translation.vector)
        .unwrap_or_else(|| {
            let p = id.default_place();
            Vector3::new(p.x_m, p.y_m, p.surface_m + id.spec().shape.height_m() / 2.0)
        })
}

/// Side grasp of an upright object from the east side of the side table (facing south), or any
/// heading: ready pose, approach, reach, close.
fn side_grasp(
    sim: &SimRobot,
    id: ObjectId,
    heading: f64,
    arm_m: f64,
    back_m: Option<f64>,
) -> Vec<Subgoal> {
    let c = object_centre(sim, id);
    let (b, lift) = clear_of_furniture(arm_m, |arm| approach(heading, arm, OUT, grasp_g(), c));
    let mut p = vec![pose(Some(lift + 0.02), Some(0.0), Some(OUT), Some(OPEN_M))];
    p.extend(back_m.map(|m| behind(&b, m)));
    p.extend([
        drive_precise(b),
        reach(c, Tool::GraspCentre, OUT, 0.01, Purpose::Reach),
        Subgoal::Grasp { object: Some(id) },
    ]);
    p
}

/// Grasp from above (wrist pointing down), the fingertips `below_m` under `top`.
fn top_grasp(
    top: Vector3<f64>,
    id: Option<ObjectId>,
    heading: f64,
    arm_m: f64,
    below_m: f64,
    back_m: Option<f64>,
) -> Vec<Subgoal> {
    let tip = Vector3::new(FINGER_END_M, 0.0, 0.0);
    let target = top - Vector3::new(0.0, 0.0, below_m);
    let (b, lift) = clear_of_furniture(arm_m, |arm| approach(heading, arm, DOWN, tip, target));
    let mut p = vec![pose(Some(lift + 0.1), Some(0.0), Some(DOWN), Some(OPEN_M))];
    p.extend(back_m.map(|m| behind(&b, m)));
    p.extend([
        drive_precise(b),
        reach(
            target + Vector3::new(0.0, 0.0, 0.04),
            Tool::Fingertips,
            DOWN,
            0.01,
            Purpose::Reach,
        ),
        reach(target, Tool::Fingertips, DOWN, 0.008, Purpose::Reach),
        Subgoal::Grasp { object: id },
    ]);
    p
}

/// The base pose a plan drives to precisely first (after its ready pose and waypoint).
fn first_precise(p: &[Subgoal]) -> BasePose {
    p.iter()
        .find_map(|g| match g {
            Subgoal::DriveTo(b) if b.is_precise() => {
                Some(BasePose::new(b.x_m, b.y_m, b.heading_rad))
            }
            _ => None,
        })
        .unwrap_or_default()
}

/// From the side table's east side to in front of the user's face (facing south), the held
/// thing raised. Straight legs only: south, west, south.
fn to_user(face_base: &BasePose, from_x_m: f64) -> Vec<Subgoal> {
    vec![
        drive(from_x_m, 1.9, SOUTH),
        drive(face_base.x_m, 1.9, SOUTH),
        drive_precise(BasePose::new(face_base.x_m, face_base.y_m, SOUTH)),
    ]
}

/// The plan of a task for the scene as it is now.
pub fn plan(id: TaskId, sim: &SimRobot) -> Vec<Subgoal> {
    let straw_g = Vector3::new(
        GRASP_CENTRE_X_M + home::CUP_STRAW_TIP[0],
        0.0,
        home::CUP_STRAW_TIP[2],
    );
    match id {
        TaskId::DrinkFromCup => {
            let mut p = side_grasp(sim, ObjectId::Cup, SOUTH, 0.4, Some(0.6));
            let from_x = first_precise(&p).x_m;
            let mouth = Vector3::from(home::USER_MOUTH);
            let (mb, _) = approach(SOUTH, 0.5, OUT, straw_g, mouth);
            p.push(pose(Some(1.0), Some(0.0), None, None));
            p.extend(to_user(&mb, from_x));
            p.push(reach(mouth, Tool::STRAW_TIP, OUT, 0.01, Purpose::Reach));
            p
        }
        TaskId::LidOnCup => {
            let lid = object_centre(sim, ObjectId::Lid);
            let cup = object_centre(sim, ObjectId::Cup);
            let lid_top = lid + Vector3::new(0.0, 0.0, 0.006);
            let mut p = top_grasp(
                lid_top,
                Some(ObjectId::Lid),
                EAST,
                arm_from_north(lid.y),
                0.007,
                None,
            );
            let cup_top = cup.z + 0.06;
            let above = Vector3::new(cup.x, cup.y, cup_top + 0.006 + 0.006);
            let tip = Vector3::new(FINGER_END_M - 0.002, 0.0, 0.0);
            let (cb, _) = approach(EAST, arm_from_north(cup.y), DOWN, tip, above);
            let held = Tool::Held([0.0; 3]);
            p.push(reach(
                lid + Vector3::new(0.0, 0.0, 0.12),
                held,
                DOWN,
                0.02,
                Purpose::Reach,
            ));
            p.push(drive_precise(cb));
            p.push(reach(
                above + Vector3::new(0.0, 0.0, 0.05),
                held,
                DOWN,
                0.01,
                Purpose::Reach,
            ));
            p.push(reach(above, held, DOWN, 0.004, Purpose::Reach));
            p.push(Subgoal::Release);
            p.push(reach(
                above + Vector3::new(0.0, 0.0, 0.1),
                Tool::Fingertips,
                DOWN,
                0.03,
                Purpose::Reach,
            ));
            p
        }
        TaskId::ScratchShoulder => {
            let s = Vector3::from(home::USER_LEFT_SHOULDER);
            let tip = Vector3::new(FINGER_END_M, 0.0, 0.0);
            let (b, lift) = approach(EAST, 0.15, OUT, tip, s);
            vec![
                pose(Some(lift + 0.05), Some(0.0), Some(OUT), Some(0.0)),
                drive_precise(b),
                reach(s, Tool::Fingertips, OUT, 0.02, Purpose::Reach),
                reach(
                    s + Vector3::new(0.03, 0.0, 0.0),
                    Tool::Fingertips,
                    OUT,
                    0.01,
                    Purpose::Rub,
                ),
                reach(
                    s - Vector3::new(0.03, 0.0, 0.0),
                    Tool::Fingertips,
                    OUT,
                    0.01,
                    Purpose::Rub,
                ),
                reach(
                    s + Vector3::new(0.03, 0.0, 0.0),
                    Tool::Fingertips,
                    OUT,
                    0.01,
                    Purpose::Rub,
                ),
            ]
        }
        TaskId::TowelWipeTable => {
            // The towel hangs flat below the fingertips; its bottom is 2 cm below its centre.
            let bottom = Tool::Held([0.0, 0.0, 0.02]);
            let h = home::SIDE_TABLE_TOP_M + 0.012;
            let tool_g = Vector3::new(0.19 + 0.04, 0.0, 0.0);
            // what is left to wipe (a fresh start after a dropped towel wipes on)
            let wiped = sim.home().tapes_wiped;
            let mut order: Vec<[f64; 2]> = (home::TAPE_PIECES.iter().zip(wiped))
                .filter(|(_, w)| !w)
                .map(|(t, _)| *t)
                .collect();
            order.sort_by(|a, b| b[0].total_cmp(&a[0]).then(a[1].total_cmp(&b[1])));
            let mut p = Vec::new();
            if sim.held_object() != Some(ObjectId::SmallTowel) {
                // dropped (a misdecoded opening): the user picks it up from where it lies, from
                // the north side as the wipe works
                let towel = object_centre(sim, ObjectId::SmallTowel);
                let top = towel + Vector3::new(0.0, 0.0, 0.02);
                let arm_m = arm_from_north(towel.y);
                p = top_grasp(
                    top,
                    Some(ObjectId::SmallTowel),
                    EAST,
                    arm_m,
                    0.01,
                    Some(0.3),
                );
                // and lifts it clear of the table where it is (the wipe's starting pose, lift
                // at 0.75 m with the arm in, would press the towel onto the table from here:
                // a replayed fresh start pushed the lift down against it for 390 s)
                p.push(reach(
                    top + Vector3::new(0.0, 0.0, 0.1),
                    Tool::Fingertips,
                    DOWN,
                    0.03,
                    Purpose::Reach,
                ));
            } else {
                p.push(pose(Some(0.75), Some(0.0), Some(DOWN), None));
            }
            for t in order {
                let pt = Vector3::new(t[0], t[1], h);
                let (b, _) = approach(EAST, arm_from_north(t[1]), DOWN, tool_g, pt);
                p.push(reach(
                    pt + Vector3::new(0.0, 0.0, 0.05),
                    bottom,
                    DOWN,
                    0.03,
                    Purpose::Reach,
                ));
                p.push(drive_precise(b));
                p.push(reach(
                    pt + Vector3::new(0.0, 0.0, 0.03),
                    bottom,
                    DOWN,
                    0.02,
                    Purpose::Reach,
                ));
                p.push(reach(pt, bottom, DOWN, 0.01, Purpose::Sweep));
            }
            p
        }
        TaskId::EnergyDrinkKitchen => {
            let can = object_centre(sim, ObjectId::EnergyDrink);
            let (b, lift) = approach(NORTH, 0.1, OUT, grasp_g(), can);
            vec![
                pose(Some(0.3), Some(0.0), Some([3.0, -0.52, 0.0]), Some(0.0)),
                drive(5.75, 2.45, EAST),
                drive(5.75, 3.5, NORTH),
                drive(7.3, 3.5, EAST),
                drive(7.3, b.y_m + 0.4, SOUTH),
                pose(Some(lift + 0.02), Some(0.0), Some(OUT), Some(OPEN_M)),
                drive_precise(b),
                reach(can, Tool::GraspCentre, OUT, 0.01, Purpose::Reach),
                Subgoal::Grasp {
                    object: Some(ObjectId::EnergyDrink),
                },
                pose(Some(lift + 0.12), None, None, None),
            ]
        }
        TaskId::TowelWipeFace => {
            let towel = object_centre(sim, ObjectId::SmallTowel);
            let top = towel + Vector3::new(0.0, 0.0, 0.02);
            let mut p = top_grasp(top, Some(ObjectId::SmallTowel), SOUTH, 0.4, 0.01, Some(0.6));
            let from_x = first_precise(&p).x_m;
            let face = Vector3::from(home::USER_FACE);
            let up = [0.0, 0.45, 0.0];
            // The towel ends up about 0.23 m beyond the pitch axis along the fingers.
            let (fb, _) = approach(SOUTH, 0.48, up, Vector3::new(0.23, 0.0, 0.0), face);
            p.push(pose(Some(1.0), Some(0.0), Some(up), None));
            p.extend(to_user(&fb, from_x));
            let centre = Tool::Held([0.0; 3]);
            p.push(reach(face, centre, up, 0.03, Purpose::Reach));
            p.push(reach(
                face + Vector3::new(0.0, 0.04, 0.0),
                centre,
                up,
                0.015,
                Purpose::Rub,
            ));
            p.push(reach(
                face - Vector3::new(0.0, 0.04, 0.0),
                centre,
                up,
                0.015,
                Purpose::Rub,
            ));
            p
        }
        TaskId::BringTowel => {
            let towel = object_centre(sim, ObjectId::LargeTowel);
            let top = towel + Vector3::new(0.0, 0.0, 0.04);
            // From the bed's east side, coming in reverse from the south.
            let mut p = top_grasp(
                top,
                Some(ObjectId::LargeTowel),
                SOUTH,
                0.5,
                0.01,
                Some(-1.0),
            );
            let b = first_precise(&p);
            let hand = Vector3::from(home::USER_HANDOVER);
            let (hb, _) = approach(SOUTH, 0.5, DOWN, Vector3::new(0.27, 0.0, 0.0), hand);
            // Carried folded back over the base, around the side table's north side.
            let carry = [PI, -1.57, 0.0];
            p.extend([
                pose(Some(0.95), Some(0.0), None, None),
                pose(None, None, Some(carry), None),
                drive(b.x_m, NORTH_SIDE_Y_M, SOUTH),
                drive(3.9, NORTH_SIDE_Y_M, EAST),
                drive(3.9, 1.9, SOUTH),
                drive(hb.x_m, 1.9, SOUTH),
                drive_precise(hb),
                pose(None, None, Some(DOWN), None),
                reach(hand, Tool::Held([0.0; 3]), DOWN, 0.05, Purpose::Reach),
            ]);
            p
        }
        TaskId::AquariumPhoto => {
            // With the wrist rolled over, the tablet's camera looks along the gripper's +y,
            // which points at (heading + yaw); aim from where the tablet will be.
            let st = sim.link_poses();
            let base = sim_base(sim);
            let aq = home::aquarium_centre();
            let mut yaw = 0.0;
            let mut lift = 0.6;
            for _ in 0..3 {
                let j = JointState {
                    lift_m: lift,
                    arm_m: 0.1,
                    wrist_yaw_rad: yaw,
                    wrist_pitch_rad: 0.0,
                    wrist_roll_rad: 3.1,
                    ..JointState::default()
                };
                let poses = kinematics::forward(&base, &j);
                let tab = poses.gripper * nalgebra::Point3::new(0.2, 0.0, 0.0);
                let to = aq - tab.coords;
                yaw = (to.y.atan2(to.x) - base.heading_rad).clamp(-1.75, 4.0);
                lift = (lift + (aq.z - tab.z)).clamp(0.0, 1.1);
            }
            let _ = st;
            vec![pose(Some(lift), Some(0.1), Some([yaw, 0.0, 3.1]), None)]
        }
        TaskId::TurnOffLight => {
            let press = Vector3::new(4.925, 3.2, 1.10);
            let tip = Vector3::new(FINGER_END_M, 0.0, 0.0);
            let (b, lift) = approach(NORTH, 0.2, OUT, tip, press);
            vec![
                pose(Some(lift), Some(0.0), Some(OUT), Some(0.0)),
                drive_precise(b),
                reach(press, Tool::Fingertips, OUT, 0.008, Purpose::Press),
            ]
        }
        TaskId::AdjustCurtains => {
            let edge = sim.home().curtain_edge_y_m;
            let handle = Vector3::new(home::CURTAIN_RAIL_X_M, edge, 1.1);
            let (b, lift) = approach(SOUTH, 0.1, OUT, grasp_g(), handle);
            vec![
                pose(Some(lift), Some(0.0), Some(OUT), Some(OPEN_M)),
                drive_precise(b),
                reach(handle, Tool::GraspCentre, OUT, 0.01, Purpose::Reach),
                Subgoal::Grasp { object: None },
                drive(b.x_m, b.y_m - 0.25, SOUTH),
            ]
        }
        TaskId::OpenDoor => vec![
            pose(Some(0.3), Some(0.0), None, None),
            drive(5.75, 2.45, EAST),
        ],
    }
}

fn sim_base(sim: &SimRobot) -> BasePose {
    use crate::robot::Robot;
    sim.state().base
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_footprint_clearance_is_the_gap_to_the_nearest_furniture_face() {
        // facing south east of the side table (east face x = 3.4 m): the footprint's west
        // side is 0.165 m from the centre, beside the table's y span
        let b = BasePose::new(3.59, 2.65, SOUTH);
        assert!((footprint_clearance_m(&b) - 0.025).abs() < 1e-9);
        // on the open floor south-east of it the nearest box is the side table's south-east
        // corner (3.4, 2.25), seen from the footprint's back-west corner (3.835, 1.75)
        let open = BasePose::new(4.0, 1.5, SOUTH);
        let corner = (4.0f64 - 0.165 - 3.4).hypot(2.25 - (1.5 + 0.25));
        assert!((footprint_clearance_m(&open) - corner).abs() < 1e-9);
    }

    #[test]
    fn a_moved_drive_keeps_clear_at_its_heading_and_where_the_base_turns() {
        // east of the wheelchair (x ≤ 3.0, y 1.18–1.82) at y 1.9: turning in place sweeps a
        // disc of radius hypot(0.25, 0.165) m, nearest the wheelchair's north-east corner
        let r = 0.25f64.hypot(0.165);
        let w = BasePose::new(3.32, 1.9, SOUTH);
        assert!((turning_clearance_m(&w) - ((0.32f64).hypot(0.08) - r)).abs() < 1e-9);
        // 6 cm west the turn would reach into the chair; further east is clearer
        assert!(!keeps_clear(&w, &BasePose::new(3.26, 1.9, SOUTH), true));
        assert!(keeps_clear(&w, &BasePose::new(3.34, 1.9, SOUTH), true));
        // facing south beside the chair the footprint's west side is 0.165 m from the centre:
        // at x 3.26 it keeps 9.5 cm, more than the plans' 6, so the pose may move there
        let face = BasePose::new(3.32, 1.67, SOUTH);
        let moved = BasePose::new(3.26, 1.67, SOUTH);
        assert!((footprint_clearance_m(&moved) - 0.095).abs() < 1e-9);
        assert!(keeps_clear(&face, &moved, false));
        // at x 3.2 it would keep 3.5 cm: not kept; from there, 4 cm is (closer than 6 cm, but
        // no closer than it was) and 3 cm is not
        let close = BasePose::new(3.2, 1.67, SOUTH);
        assert!(!keeps_clear(&face, &close, false));
        assert!(keeps_clear(
            &close,
            &BasePose::new(3.205, 1.67, SOUTH),
            false
        ));
        assert!(!keeps_clear(
            &close,
            &BasePose::new(3.195, 1.67, SOUTH),
            false
        ));
    }

    #[test]
    fn the_cup_grasp_keeps_the_base_clear_of_the_table_wherever_the_cup_stands() {
        let mut extended = 0;
        for seed in 1..=60 {
            let sim = SimRobot::with_config(&setup(TaskId::DrinkFromCup, seed)).expect("robot");
            let p = plan(TaskId::DrinkFromCup, &sim);
            let b = first_precise(&p);
            assert!(
                footprint_clearance_m(&b) >= APPROACH_CLEARANCE_M - 1e-9,
                "seed {seed}: {b:?}"
            );
            let c = object_centre(&sim, ObjectId::Cup);
            let (as_planned, _) = approach(SOUTH, 0.4, OUT, grasp_g(), c);
            if footprint_clearance_m(&as_planned) < APPROACH_CLEARANCE_M {
                extended += 1;
                // the arm was extended: the base moved east, the heading kept
                assert!(
                    b.x_m > as_planned.x_m && b.heading_rad == SOUTH,
                    "seed {seed}"
                );
            } else {
                assert_eq!(b, as_planned, "seed {seed}");
            }
        }
        // the replayed trial that was held beside the table (seed 26, 4.7 cm) is one of them,
        // and most cups stand far enough in for the plan's 0.4 m
        assert!((1..30).contains(&extended), "{extended}");
    }
}
