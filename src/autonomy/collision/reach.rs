//! The manipulator's guard: what the base laser cannot see. The lift, arm, wrist and gripper
//! move above the laser's plane, where table tops and dresser edges are. The guard knows the
//! home's fixed geometry (walls, furniture, wheelchair, floor: the same static map the
//! occupancy grid is made from; movable objects are not in it, so grasping is unaffected) and
//! the robot's own kinematics. For each moving DOF of a command it moves the manipulator's link
//! boxes along that DOF alone (forward kinematics) and applies the base monitor's rule: contact
//! within T = [`ReachConfig::time_before_contact_s`] → that DOF's speed scaled by t / T;
//! already within [`ReachConfig::clearance_m`] and getting closer → that DOF stops.

use nalgebra::{Point3, Vector3};

use crate::robot::home::{Kind, STATIC_BOXES, StaticBox};
use crate::robot::kinematics::{self, BasePose, JointState, LinkId};
use crate::robot::{Dof, JointCommand};

/// The guard's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReachConfig {
    /// Keep this gap between any manipulator link and the fixed home (m).
    pub clearance_m: f64,
    /// Look-ahead of the approach check (s).
    pub time_before_contact_s: f64,
    /// Step of the look-ahead (s).
    pub step_s: f64,
}

impl Default for ReachConfig {
    fn default() -> Self {
        ReachConfig {
            clearance_m: 0.004,
            time_before_contact_s: 1.0,
            step_s: 0.1,
        }
    }
}

/// Scales manipulator (and base) velocities before the manipulator touches the fixed home.
#[derive(Debug, Clone)]
pub struct ReachGuard {
    cfg: ReachConfig,
    boxes: Vec<StaticBox>,
    /// Per manipulator link: its id, bounding radius and surface sample points.
    links: Vec<(LinkId, f64, Vec<Vector3<f64>>)>,
}

/// Nothing of the manipulator is further than this from the base origin (m): arm fully out
/// (0.52 + 0.32 tubes + wrist and fingers) with margin.
const REACH_RADIUS_M: f64 = 1.5;

/// Sample points of a link box in its own frame: a 3 × n × 3 grid over the box (n along the
/// long side, about every 5 cm), so an edge pressing on a face is seen, not just the corners.
fn samples(half: [f64; 3]) -> Vec<Vector3<f64>> {
    let n = |h: f64| ((2.0 * h / 0.05).ceil() as usize).max(2) + 1;
    let (nx, ny, nz) = (n(half[0]), n(half[1]), n(half[2]));
    let mut out = Vec::with_capacity(nx * ny * nz);
    let at = |i: usize, n: usize, h: f64| -h + 2.0 * h * i as f64 / (n - 1) as f64;
    for i in 0..nx {
        for j in 0..ny {
            for k in 0..nz {
                // the surface only: interior points are never the closest
                if (0 < i && i < nx - 1) && (0 < j && j < ny - 1) && (0 < k && k < nz - 1) {
                    continue;
                }
                out.push(Vector3::new(
                    at(i, nx, half[0]),
                    at(j, ny, half[1]),
                    at(k, nz, half[2]),
                ));
            }
        }
    }
    out
}

fn distance_to_box(p: &Vector3<f64>, b: &StaticBox) -> f64 {
    let mut d2 = 0.0;
    for i in 0..3 {
        let e = (b.aabb.min[i] - p[i]).max(0.0).max(p[i] - b.aabb.max[i]);
        d2 += e * e;
    }
    d2.sqrt()
}

/// Moves one DOF by `delta` (m or rad); the base's pair moves the base pose.
fn moved(
    base: &BasePose,
    j: &JointState,
    dof: Dof,
    delta: f64,
    v_base: (f64, f64),
    t: f64,
) -> (BasePose, JointState) {
    let mut b = *base;
    let mut j = *j;
    match dof {
        Dof::BaseLinear | Dof::BaseAngular => {
            let (v, w) = v_base;
            let h = b.heading_rad + w * t / 2.0;
            b = BasePose::new(
                b.x_m + v * t * h.cos(),
                b.y_m + v * t * h.sin(),
                b.heading_rad + w * t,
            );
        }
        Dof::Lift => j.lift_m += delta,
        Dof::Arm => j.arm_m += delta,
        Dof::WristYaw => j.wrist_yaw_rad += delta,
        Dof::WristPitch => j.wrist_pitch_rad += delta,
        Dof::WristRoll => j.wrist_roll_rad += delta,
        Dof::Gripper => j.gripper_m += delta,
    }
    (b, j)
}

impl ReachGuard {
    pub fn new(cfg: ReachConfig) -> Self {
        // the floor as a slab below z = 0
        let floor = StaticBox {
            name: "floor",
            kind: Kind::Floor,
            aabb: crate::robot::home::Aabb::new([-1.0, -1.0, -1.0], [11.0, 6.0, 0.0]),
        };
        let boxes = STATIC_BOXES
            .iter()
            .filter(|b| b.kind.blocks_robot())
            .copied()
            .chain(std::iter::once(floor))
            .collect();
        let links = LinkId::ALL
            .into_iter()
            .filter(|l| l.is_manipulator())
            .map(|l| {
                let half = l.half_extents_m();
                (l, Vector3::from(half).norm(), samples(half))
            })
            .collect();
        ReachGuard { cfg, boxes, links }
    }

    /// The fixed boxes within reach of the manipulator from near `base`.
    fn near(&self, base: &BasePose) -> Vec<&StaticBox> {
        let c = Vector3::new(base.x_m, base.y_m, 0.5);
        self.boxes
            .iter()
            .filter(|b| {
                // horizontal distance only; the floor slab and tall walls count at any height
                let mut d2 = 0.0;
                for i in 0..2 {
                    let e = (b.aabb.min[i] - c[i]).max(0.0).max(c[i] - b.aabb.max[i]);
                    d2 += e * e;
                }
                d2.sqrt() <= REACH_RADIUS_M + 1.0
            })
            .collect()
    }

    /// The smallest gap (m) between the manipulator's links and the fixed home.
    pub fn clearance_m(&self, base: &BasePose, j: &JointState) -> f64 {
        self.clearance_among(&self.near(base), base, j)
    }

    fn clearance_among(&self, boxes: &[&StaticBox], base: &BasePose, j: &JointState) -> f64 {
        let poses = kinematics::forward(base, j);
        let mut best = f64::INFINITY;
        for (link, radius, points) in &self.links {
            let pose = poses.get(*link);
            let centre = pose.translation.vector;
            for b in boxes {
                // a box further than the link's own size cannot be the closest contact
                if distance_to_box(&centre, b) - radius > best {
                    continue;
                }
                for s in points {
                    let p = (pose * Point3::from(*s)).coords;
                    best = best.min(distance_to_box(&p, b));
                }
            }
        }
        best
    }

    /// `cmd` with each manipulator DOF (and the base) slowed or stopped before contact.
    pub fn limit(&self, base: &BasePose, j: &JointState, cmd: &JointCommand) -> JointCommand {
        let c = &self.cfg;
        let boxes = self.near(base);
        let now = self.clearance_among(&boxes, base, j);
        let mut out = *cmd;
        let v_base = (
            cmd.get(Dof::BaseLinear).unwrap_or(0.0),
            cmd.get(Dof::BaseAngular).unwrap_or(0.0),
        );
        let mut base_done = false;
        for dof in Dof::ALL {
            let Some(v) = cmd.get(dof) else { continue };
            if v == 0.0 || dof == Dof::Gripper {
                continue;
            }
            let is_base = matches!(dof, Dof::BaseLinear | Dof::BaseAngular);
            if is_base && (base_done || v_base == (0.0, 0.0)) {
                continue;
            }
            let at = |t: f64| {
                let (b, jj) = moved(base, j, dof, v * t, v_base, t);
                self.clearance_among(&boxes, &b, &jj)
            };
            let scale = if now < c.clearance_m {
                // touching distance already: only motions that open the gap
                if at(c.step_s) < now - 1e-5 { 0.0 } else { 1.0 }
            } else {
                let steps = (c.time_before_contact_s / c.step_s).ceil() as usize;
                (1..=steps)
                    .map(|k| k as f64 * c.step_s)
                    .find(|&t| at(t) < c.clearance_m)
                    .map_or(1.0, |t| t / c.time_before_contact_s)
            };
            if scale < 1.0 {
                if is_base {
                    out = out
                        .with(Dof::BaseLinear, v_base.0 * scale)
                        .with(Dof::BaseAngular, v_base.1 * scale);
                } else {
                    out = out.with(dof, v * scale);
                }
            }
            base_done |= is_base;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::home::SIDE_TABLE_TOP_M;

    /// The robot beside the side table (x 2.6–3.4, y 2.25–2.85), facing east, so the arm
    /// (along −y) reaches over the table from the north; the wrist stowed forward.
    fn over_table(lift_above_top_m: f64) -> (BasePose, JointState) {
        let base = BasePose::new(3.0, 3.25, 0.0);
        let mut j = JointState {
            arm_m: 0.3,
            wrist_yaw_rad: std::f64::consts::FRAC_PI_2,
            wrist_pitch_rad: 0.0,
            wrist_roll_rad: 0.0,
            ..JointState::default()
        };
        // put the lowest manipulator point `lift_above_top_m` above the table top
        j.lift_m = 0.8;
        let g = ReachGuard::new(ReachConfig::default());
        let gap = g.clearance_m(&base, &j);
        j.lift_m += lift_above_top_m - gap;
        (base, j)
    }

    #[test]
    fn the_clearance_is_the_gap_to_the_table_top() {
        let (base, j) = over_table(0.05);
        let g = ReachGuard::new(ReachConfig::default());
        assert!((g.clearance_m(&base, &j) - 0.05).abs() < 1e-3);
        // and it is the table: the lowest link point sits 5 cm above the top
        let poses = kinematics::forward(&base, &j);
        let lowest = LinkId::ALL
            .into_iter()
            .filter(|l| l.is_manipulator())
            .flat_map(|l| {
                let p = *poses.get(l);
                samples(l.half_extents_m())
                    .into_iter()
                    .map(move |s| (p * Point3::from(s)).z)
            })
            .fold(f64::INFINITY, f64::min);
        assert!(
            (lowest - SIDE_TABLE_TOP_M - 0.05).abs() < 2e-3,
            "lowest {lowest}"
        );
    }

    #[test]
    fn lowering_onto_the_table_slows_by_time_to_contact_then_stops() {
        let g = ReachGuard::new(ReachConfig::default());
        let down = JointCommand::new(1.0).with(Dof::Lift, -0.08);
        // 20 cm above: 2.4 s away at 8 cm/s, beyond the 1 s look-ahead
        let (b, j) = over_table(0.20);
        assert_eq!(g.limit(&b, &j, &down).get(Dof::Lift), Some(-0.08));
        // 4 cm above: the gap closes below 4 mm after (0.04 − 0.004) / 0.08 = 0.45 s, seen at
        // the next 0.1 s step → half the speed
        let (b, j) = over_table(0.04);
        let v = g.limit(&b, &j, &down).get(Dof::Lift).unwrap();
        assert!((v - (-0.08 * 0.5)).abs() < 1e-9, "v {v}");
        // 2 mm above: stop; raising is free
        let (b, j) = over_table(0.002);
        assert_eq!(g.limit(&b, &j, &down).get(Dof::Lift), Some(0.0));
        let up = JointCommand::new(1.0).with(Dof::Lift, 0.08);
        assert_eq!(g.limit(&b, &j, &up).get(Dof::Lift), Some(0.08));
        // extending the arm along the table top is not an approach
        let out = JointCommand::new(1.0).with(Dof::Arm, 0.05);
        assert_eq!(g.limit(&b, &j, &out).get(Dof::Arm), Some(0.05));
    }
}
