//! Completion criteria, judged on the simulation's physical state.

use nalgebra::Vector3;

use super::TaskId;
use crate::robot::home::{self, Kind, ObjectId};
use crate::robot::scene::ColliderInfo;
use crate::robot::sim::SimRobot;

/// Straw tip to mouth (m) for drinking.
pub const DRINK_TOL_M: f64 = 0.03;
/// Lid centre to cup axis (m) and lid bottom above the rim (m).
pub const LID_CENTRE_TOL_M: f64 = 0.015;
pub const LID_GAP_M: (f64, f64) = (-0.005, 0.01);
/// Rubbing path (m) for the shoulder and the face.
pub const RUB_M: f64 = 0.05;
/// Can lifted above the kitchen table (m).
pub const LIFTED_M: f64 = 0.05;
/// Large towel within this of the handover point (m).
pub const HANDOVER_TOL_M: f64 = 0.2;
/// Tablet camera: angle to the aquarium (rad) and distance range (m).
pub const PHOTO_ANGLE_RAD: f64 = 20.0 * std::f64::consts::PI / 180.0;
pub const PHOTO_RANGE_M: (f64, f64) = (0.3, 1.5);
/// Curtain edge moved towards closed (m).
pub const CURTAIN_MOVED_M: f64 = 0.05;
/// Door opening (rad).
pub const DOOR_OPEN_RAD: f64 = 45.0 * std::f64::consts::PI / 180.0;

pub fn describe(id: TaskId) -> &'static str {
    match id {
        TaskId::DrinkFromCup => {
            "the cup is held and its straw tip is within 3 cm of the user's mouth"
        }
        TaskId::LidOnCup => {
            "the lid is released and rests on the cup: centre within 1.5 cm of the cup's axis, \
             bottom −0.5…1 cm from the rim, cup upright"
        }
        TaskId::ScratchShoulder => "the gripper has rubbed 5 cm along the user's left shoulder",
        TaskId::TowelWipeTable => {
            "the held towel has passed over all five tape pieces (within 6 cm, less than 3 cm above the table)"
        }
        TaskId::EnergyDrinkKitchen => {
            "the energy drink is held and lifted 5 cm above the kitchen table"
        }
        TaskId::TowelWipeFace => "the held small towel has rubbed 5 cm across the user's face",
        TaskId::BringTowel => "the large towel is held within 20 cm of the user's handover point",
        TaskId::AquariumPhoto => {
            "the held tablet's camera points at the aquarium (within 20°) from 0.3–1.5 m with a \
             clear line of sight"
        }
        TaskId::TurnOffLight => "the light is off (a fingertip pressed the switch)",
        TaskId::AdjustCurtains => {
            "the curtain's edge, taken by the gripper, moved 5 cm towards closed"
        }
        TaskId::OpenDoor => "the door is open at least 45°",
    }
}

/// The cup's straw tip in the world (m).
pub fn straw_tip(sim: &SimRobot) -> Option<Vector3<f64>> {
    let cup = sim.object_pose(ObjectId::Cup)?;
    Some((cup * nalgebra::Point3::from(Vector3::from(home::CUP_STRAW_TIP))).coords)
}

fn upright(sim: &SimRobot, id: ObjectId) -> bool {
    sim.object_pose(id)
        .is_some_and(|p| (p.rotation * Vector3::z()).z > 0.97)
}

pub fn is_complete(id: TaskId, sim: &SimRobot) -> bool {
    let held = sim.held_object();
    let st = sim.home();
    match id {
        TaskId::DrinkFromCup => {
            held == Some(ObjectId::Cup)
                && straw_tip(sim)
                    .is_some_and(|p| (p - Vector3::from(home::USER_MOUTH)).norm() <= DRINK_TOL_M)
        }
        TaskId::LidOnCup => {
            let (Some(lid), Some(cup), Some(lid_bottom), Some(cup_top)) = (
                sim.object_pose(ObjectId::Lid),
                sim.object_pose(ObjectId::Cup),
                sim.object_bottom_m(ObjectId::Lid),
                sim.object_top_m(ObjectId::Cup),
            ) else {
                return false;
            };
            let d = (lid.translation.vector - cup.translation.vector)
                .xy()
                .norm();
            let gap = lid_bottom - cup_top;
            held != Some(ObjectId::Lid)
                && d <= LID_CENTRE_TOL_M
                && (LID_GAP_M.0..=LID_GAP_M.1).contains(&gap)
                && upright(sim, ObjectId::Cup)
        }
        TaskId::ScratchShoulder => st.shoulder_rub_m >= RUB_M,
        TaskId::TowelWipeTable => st.tapes_wiped.iter().all(|w| *w),
        TaskId::EnergyDrinkKitchen => {
            held == Some(ObjectId::EnergyDrink)
                && sim
                    .object_bottom_m(ObjectId::EnergyDrink)
                    .is_some_and(|z| z >= home::KITCHEN_TABLE_TOP_M + LIFTED_M)
        }
        TaskId::TowelWipeFace => st.face_rub_m >= RUB_M,
        TaskId::BringTowel => {
            held == Some(ObjectId::LargeTowel)
                && sim.object_pose(ObjectId::LargeTowel).is_some_and(|p| {
                    (p.translation.vector - Vector3::from(home::USER_HANDOVER)).norm()
                        <= HANDOVER_TOL_M
                })
        }
        TaskId::AquariumPhoto => held == Some(ObjectId::Tablet) && photo_ok(sim),
        TaskId::TurnOffLight => !st.light_on,
        TaskId::AdjustCurtains => st.curtain_start_y_m - st.curtain_edge_y_m >= CURTAIN_MOVED_M,
        TaskId::OpenDoor => st.door_angle_rad >= DOOR_OPEN_RAD,
    }
}

/// The tablet's camera sees the aquarium: pointing, range and a clear line of sight.
pub fn photo_ok(sim: &SimRobot) -> bool {
    let Some(tab) = sim.object_pose(ObjectId::Tablet) else {
        return false;
    };
    let axis = tab.rotation * Vector3::from(home::TABLET_CAMERA_AXIS);
    let origin = tab.translation.vector;
    let to = home::aquarium_centre() - origin;
    let dist = to.norm();
    if !(PHOTO_RANGE_M.0..=PHOTO_RANGE_M.1).contains(&dist) {
        return false;
    }
    let dir = to / dist;
    if axis.dot(&dir).clamp(-1.0, 1.0).acos() > PHOTO_ANGLE_RAD {
        return false;
    }
    let pred = |i: &ColliderInfo| i.object != Some(ObjectId::Tablet) && i.kind != Kind::Tape;
    sim.scene()
        .cast_ray(origin, dir, dist + 0.5, &pred)
        .and_then(|(_, h)| sim.scene().info(h).map(|i| i.name))
        == Some("aquarium")
}
