//! Scene geometry as data for the TUI: a top-down list of footprints (world x, y polygons with
//! kinds and names) and the links' boxes for a side view. Nothing here draws.

use nalgebra::{Isometry3, Point3, Vector3};

use super::home::{self, Kind};
use super::kinematics::{LinkId, LinkPoses};
use super::scene;
use super::sim::SimRobot;

/// One outline on the floor plan.
#[derive(Clone, Debug, PartialEq)]
pub struct Footprint {
    pub name: String,
    pub kind: Kind,
    /// Corners in world (x, y), counter-clockwise, m.
    pub polygon: Vec<(f64, f64)>,
    /// Height range (m) of the thing, for drawing order or shading.
    pub z_m: (f64, f64),
}

fn box_outline(pose: &Isometry3<f64>, half: [f64; 3]) -> (Vec<(f64, f64)>, (f64, f64)) {
    let corners = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)];
    let poly = corners
        .iter()
        .map(|(sx, sy)| {
            let p = pose * Point3::new(sx * half[0], sy * half[1], 0.0);
            (p.x, p.y)
        })
        .collect();
    let mut zmin = f64::MAX;
    let mut zmax = f64::MIN;
    for sx in [-1.0, 1.0] {
        for sy in [-1.0, 1.0] {
            for sz in [-1.0, 1.0] {
                let p = pose * Point3::new(sx * half[0], sy * half[1], sz * half[2]);
                zmin = zmin.min(p.z);
                zmax = zmax.max(p.z);
            }
        }
    }
    (poly, (zmin, zmax))
}

/// Every footprint of the home and the robot now: walls, furniture, wheelchair, user, door,
/// curtain, switch, tape (not yet wiped), objects, and each robot link.
pub fn footprints(sim: &SimRobot) -> Vec<Footprint> {
    let mut out = Vec::new();
    let statics = home::STATIC_BOXES
        .iter()
        .chain(home::USER_BOXES)
        .chain(std::iter::once(&home::LIGHT_SWITCH));
    for b in statics {
        let c = b.aabb.centre();
        let h = b.aabb.half_extents();
        let (polygon, z_m) = box_outline(&Isometry3::translation(c.x, c.y, c.z), [h.x, h.y, h.z]);
        out.push(Footprint {
            name: b.name.to_string(),
            kind: b.kind,
            polygon,
            z_m,
        });
    }
    let hc = home::USER_HEAD_CENTRE;
    let r = home::USER_HEAD_RADIUS_M;
    out.push(Footprint {
        name: "user-head".into(),
        kind: Kind::User,
        polygon: (0..12)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 12.0;
                (hc[0] + r * a.cos(), hc[1] + r * a.sin())
            })
            .collect(),
        z_m: (hc[2] - r, hc[2] + r),
    });
    let st = sim.home();
    for (k, t) in home::TAPE_PIECES.iter().enumerate() {
        if st.tapes_wiped[k] {
            continue;
        }
        let (polygon, z_m) = box_outline(
            &Isometry3::translation(t[0], t[1], home::SIDE_TABLE_TOP_M),
            [home::TAPE_HALF_M[0], home::TAPE_HALF_M[1], 0.0005],
        );
        out.push(Footprint {
            name: format!("tape-{}", k + 1),
            kind: Kind::Tape,
            polygon,
            z_m,
        });
    }
    let leaf = scene::door_pose(st.door_angle_rad)
        * Isometry3::translation(0.0, home::DOOR_WIDTH_M / 2.0, home::DOOR_HEIGHT_M / 2.0);
    let (polygon, z_m) = box_outline(
        &leaf,
        [
            home::DOOR_THICKNESS_M / 2.0,
            home::DOOR_WIDTH_M / 2.0,
            home::DOOR_HEIGHT_M / 2.0,
        ],
    );
    out.push(Footprint {
        name: "door".into(),
        kind: Kind::Door,
        polygon,
        z_m,
    });
    let (cpose, chalf) = scene::curtain_box(st.curtain_edge_y_m);
    let (polygon, z_m) = box_outline(&cpose, chalf);
    out.push(Footprint {
        name: "curtain".into(),
        kind: Kind::Fixture,
        polygon,
        z_m,
    });
    for id in home::ObjectId::ALL {
        let Some(pose) = sim.object_pose(id) else {
            continue;
        };
        let half = match id.spec().shape {
            home::ObjectShape::Cylinder { radius_m, height_m } => {
                [radius_m, radius_m, height_m / 2.0]
            }
            home::ObjectShape::Box { half_m } => half_m,
        };
        let (polygon, z_m) = box_outline(&pose, half);
        out.push(Footprint {
            name: id.name().into(),
            kind: Kind::Object,
            polygon,
            z_m,
        });
    }
    for (link, pose, half) in link_boxes(sim.link_poses()) {
        let (polygon, z_m) = box_outline(&pose, half);
        out.push(Footprint {
            name: link.name().into(),
            kind: Kind::Robot,
            polygon,
            z_m,
        });
    }
    out
}

/// Each link's box: world pose of its centre and half extents (m), for a side view.
pub fn link_boxes(poses: &LinkPoses) -> Vec<(LinkId, Isometry3<f64>, [f64; 3])> {
    LinkId::ALL
        .iter()
        .enumerate()
        .map(|(i, l)| (*l, poses.poses[i], l.half_extents_m()))
        .collect()
}

/// A side view of lift, arm and wrist: each link's box corners projected on the base frame's
/// (y, z) plane, seen from the front (so the arm runs to −y), m.
pub fn side_profile(
    base: &super::kinematics::BasePose,
    poses: &LinkPoses,
) -> Vec<(LinkId, Vec<(f64, f64)>)> {
    let inv = base.isometry().inverse();
    link_boxes(poses)
        .into_iter()
        .map(|(l, pose, h)| {
            let mut pts = Vec::with_capacity(8);
            for sx in [-1.0, 1.0] {
                for sy in [-1.0, 1.0] {
                    for sz in [-1.0, 1.0] {
                        let p = inv
                            * (pose * Point3::from(Vector3::new(sx * h[0], sy * h[1], sz * h[2])));
                        pts.push((p.y, p.z));
                    }
                }
            }
            (l, pts)
        })
        .collect()
}
