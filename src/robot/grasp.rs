//! Grasping: an object inside the zone between the finger pads is held once the fingers have
//! closed onto it (aperture down to the object's grasp width); it then follows the gripper as a
//! kinematic body with the relative pose it had when taken, and falls (dynamic again) when the
//! fingers open beyond its width. The curtain's leading edge is taken the same way but slides
//! along its rail.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use super::home::{self, Kind, ObjectId};
use super::kinematics::{FINGER_END_M, LinkPoses};
use super::scene::{ColliderInfo, Scene};

/// The zone between the pads spans this range along the fingers (gripper frame x, m).
pub const ZONE_X_M: (f64, f64) = (0.09, FINGER_END_M + 0.005);
/// Half height of the zone across the fingers (m).
pub const ZONE_HALF_Z_M: f64 = 0.02;
/// Fingers close onto an object when the aperture is within this of its grasp width (m).
pub const CLOSE_MARGIN_M: f64 = 0.004;
/// An object is let go when the aperture exceeds its grasp width by this much (m), or the
/// gripper is fully open.
pub const RELEASE_MARGIN_M: f64 = 0.005;
/// The curtain's edge has this grasp width (m).
pub const CURTAIN_GRASP_WIDTH_M: f64 = 0.03;
/// A held curtain slips out when the gripper moves this far off its rail (m).
pub const CURTAIN_SLIP_M: f64 = 0.12;

/// What the gripper holds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Held {
    /// An object and its pose in the gripper frame.
    Object {
        id: ObjectId,
        in_gripper: Isometry3<f64>,
    },
    Curtain,
}

impl Held {
    pub fn grasp_width_m(&self) -> f64 {
        match self {
            Held::Object { id, .. } => id.spec().grasp_width_m,
            Held::Curtain => CURTAIN_GRASP_WIDTH_M,
        }
    }
}

/// The zone between the finger pads for an aperture: pose (centre) and half extents.
pub fn zone(poses: &LinkPoses, aperture_m: f64) -> (Isometry3<f64>, [f64; 3]) {
    let cx = (ZONE_X_M.0 + ZONE_X_M.1) / 2.0;
    let pose = poses.gripper * Isometry3::translation(cx, 0.0, 0.0);
    (
        pose,
        [
            (ZONE_X_M.1 - ZONE_X_M.0) / 2.0,
            (aperture_m / 2.0).max(0.002),
            ZONE_HALF_Z_M,
        ],
    )
}

/// The curtain edge's graspable strip for an edge position.
pub fn curtain_handle(edge_y_m: f64) -> (Isometry3<f64>, [f64; 3]) {
    let (z0, z1) = home::CURTAIN_HANDLE_Z;
    (
        Isometry3::translation(home::CURTAIN_RAIL_X_M, edge_y_m, (z0 + z1) / 2.0),
        [0.015, 0.015, (z1 - z0) / 2.0],
    )
}

/// What closing fingers at `aperture_m` take hold of, if anything: the object in the zone whose
/// grasp width the aperture has reached (nearest the grasp centre first), else the curtain.
pub fn try_grasp(
    scene: &Scene,
    poses: &LinkPoses,
    aperture_m: f64,
    curtain_edge_y_m: f64,
) -> Option<Held> {
    let (zpose, zhalf) = zone(poses, aperture_m);
    let centre = poses.grasp_centre();
    let mut best: Option<(f64, ObjectId)> = None;
    for h in scene.intersecting(&zpose, zhalf, |i: &ColliderInfo| i.kind == Kind::Object) {
        let Some(id) = scene.info(h).and_then(|i| i.object) else {
            continue;
        };
        if aperture_m > id.spec().grasp_width_m + CLOSE_MARGIN_M {
            continue;
        }
        let Some(p) = scene.object_pose(id) else {
            continue;
        };
        let d = (p.translation.vector - centre).norm();
        if best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, id));
        }
    }
    if let Some((_, id)) = best {
        let pose = scene.object_pose(id)?;
        return Some(Held::Object {
            id,
            in_gripper: poses.gripper.inverse() * pose,
        });
    }
    if aperture_m <= CURTAIN_GRASP_WIDTH_M + CLOSE_MARGIN_M {
        let (hpose, hhalf) = curtain_handle(curtain_edge_y_m);
        if boxes_intersect(&zpose, zhalf, &hpose, hhalf) {
            return Some(Held::Curtain);
        }
    }
    None
}

/// Whether two boxes (centre poses, half extents) overlap.
pub fn boxes_intersect(a: &Isometry3<f64>, ah: [f64; 3], b: &Isometry3<f64>, bh: [f64; 3]) -> bool {
    use rapier3d::parry::query;
    use rapier3d::prelude::Cuboid;
    let ca = Cuboid::new(super::scene::v3(Vector3::from(ah)));
    let cb = Cuboid::new(super::scene::v3(Vector3::from(bh)));
    query::intersection_test(
        &super::scene::to_pose(a),
        &ca,
        &super::scene::to_pose(b),
        &cb,
    )
    .is_ok_and(|hit| hit.intersecting)
}

/// The canonical grip used when a task starts with an object already in the gripper: the
/// object's pose in the gripper frame.
pub fn canonical_grip(id: ObjectId) -> Isometry3<f64> {
    use std::f64::consts::FRAC_PI_2;
    match id {
        // Tablet held by its short edge, its back (camera) facing −y of the gripper.
        ObjectId::Tablet => Isometry3::from_parts(
            Translation3::new(0.2, 0.0, 0.0),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), FRAC_PI_2),
        ),
        // Towels pinched at one edge, lying flat when the gripper points down.
        ObjectId::SmallTowel | ObjectId::LargeTowel => {
            let half_x = match id.spec().shape {
                home::ObjectShape::Box { half_m } => half_m[2],
                _ => 0.02,
            };
            Isometry3::from_parts(
                Translation3::new(0.19 + half_x, 0.0, 0.0),
                UnitQuaternion::from_axis_angle(&Vector3::y_axis(), FRAC_PI_2),
            )
        }
        _ => Isometry3::translation(super::kinematics::GRASP_CENTRE_X_M, 0.0, 0.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::kinematics::{self, BasePose, JointState};

    #[test]
    fn zone_is_as_wide_as_the_aperture_and_between_the_pads() {
        let poses = kinematics::forward(&BasePose::default(), &JointState::default());
        let (pose, half) = zone(&poses, 0.06);
        assert!((half[1] - 0.03).abs() < 1e-12);
        let centre_g = poses.gripper.inverse() * nalgebra::Point3::from(pose.translation.vector);
        assert!((centre_g.x - (ZONE_X_M.0 + ZONE_X_M.1) / 2.0).abs() < 1e-9);
        assert!(centre_g.y.abs() < 1e-9 && centre_g.z.abs() < 1e-9);
    }

    #[test]
    fn boxes_overlap_test() {
        let a = Isometry3::translation(0.0, 0.0, 0.0);
        let b = Isometry3::translation(0.15, 0.0, 0.0);
        assert!(boxes_intersect(&a, [0.1; 3], &b, [0.1; 3]));
        assert!(!boxes_intersect(&a, [0.05; 3], &b, [0.05; 3]));
    }

    #[test]
    fn every_object_fits_the_open_gripper() {
        for id in ObjectId::ALL {
            assert!(id.spec().grasp_width_m + CLOSE_MARGIN_M < 0.09, "{id:?}");
        }
    }
}
