//! [`SimRobot`]: the simulated Stretch 3 in the home, stepping at a fixed 100 Hz.
//!
//! Each step: targets from the command still in its slot (else zero) → per-DOF acceleration
//! limits and Stretch's base rule → integration with joint ranges (braking before a limit) →
//! contact check of the proposed pose against walls, furniture, wheelchair and floor (motion
//! that would go deeper into them is refused and counted once per contact) → grasp/release →
//! link bodies, held object, door and curtain posed → rapier steps the dynamic objects → the
//! home's task state (light, tape, rubbing) is updated.

use nalgebra::{Isometry3, Vector3};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use rapier3d::prelude::*;
use serde::{Deserialize, Serialize};

use super::camera::{self, CameraId, DepthImage};
use super::grasp::{self, Held};
use super::home::{self, Kind, ObjectId, Placement};
use super::kinematics::{self, BasePose, JointState, LinkId, LinkPoses};
use super::lidar::{self, LidarScan};
use super::scene::{self, ColliderInfo, DT_S, Scene};
use super::stretch::{self, Dof};
use super::{JointCommand, Robot, RobotError, RobotState};

/// How a simulation starts: the robot, the objects, the home's movable parts.
#[derive(Clone, Debug, PartialEq)]
pub struct SimConfig {
    /// Varies object placement slightly (± `jitter_m`, ± 0.1 rad) and nothing else.
    pub seed: u64,
    pub jitter_m: f64,
    pub base: BasePose,
    pub joints: JointState,
    /// Places that differ from [`ObjectId::default_place`].
    pub places: Vec<(ObjectId, Placement)>,
    /// An object in the gripper at the start (its canonical grip).
    pub held: Option<ObjectId>,
    pub door_angle_rad: f64,
    pub light_on: bool,
    pub curtain_edge_y_m: f64,
}

impl Default for SimConfig {
    /// The robot in the bedroom facing west, stowed; objects at their default places; the
    /// door open (90°), the light on, the curtains open.
    fn default() -> Self {
        Self {
            seed: 0,
            jitter_m: 0.02,
            base: BasePose::new(4.0, 3.2, std::f64::consts::PI),
            joints: JointState::default(),
            places: Vec::new(),
            held: None,
            door_angle_rad: std::f64::consts::FRAC_PI_2,
            light_on: true,
            curtain_edge_y_m: home::CURTAIN_OPEN_Y_M,
        }
    }
}

/// The home's state that tasks judge, updated every step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HomeState {
    pub light_on: bool,
    /// Door opening (rad, 0 closed).
    pub door_angle_rad: f64,
    /// Curtain leading edge along the rail (m); smaller is more closed.
    pub curtain_edge_y_m: f64,
    /// The curtain's edge where the run started (m).
    pub curtain_start_y_m: f64,
    /// Tape pieces wiped by the held small towel (indexed like `home::TAPE_PIECES`).
    pub tapes_wiped: [bool; 5],
    /// Path length (m) of the gripper moving while touching the user's shoulder.
    pub shoulder_rub_m: f64,
    /// Path length (m) of the held small towel moving while touching the user's face.
    pub face_rub_m: f64,
}

/// Deepest penetration per part (m; negative: the gap to the nearest obstacle within
/// `scene::NEAR_M`).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Depths {
    base: f64,
    manip: f64,
    held: f64,
}

impl Default for Depths {
    fn default() -> Self {
        Self {
            base: -scene::NEAR_M,
            manip: -scene::NEAR_M,
            held: -scene::NEAR_M,
        }
    }
}

/// A contact episode ends once the part is this far (m) from every obstacle.
const SEPARATED_M: f64 = 0.005;

/// The simulated robot and its home.
pub struct SimRobot {
    pub(crate) scene: Scene,
    steps: u64,
    base: BasePose,
    joints: JointState,
    vel: [f64; 8],
    cmd: Option<JointCommand>,
    stopped: bool,
    held: Option<Held>,
    collisions: u32,
    user_contacts: u32,
    base_blocked: bool,
    arm_blocked: bool,
    base_episode: bool,
    arm_episode: bool,
    touching_user: bool,
    in_switch_zone: bool,
    home: HomeState,
    poses: LinkPoses,
    depths: Depths,
    rub_prev: Option<Vector3<f64>>,
    face_prev: Option<Vector3<f64>>,
}

const SKIN_M: f64 = 1e-3;

fn approach(v: f64, target: f64, dv: f64) -> f64 {
    if v < target {
        (v + dv).min(target)
    } else {
        (v - dv).max(target)
    }
}

impl SimRobot {
    /// The default home (see [`SimConfig::default`]) with a seed.
    pub fn new(seed: u64) -> Self {
        Self::with_config(&SimConfig {
            seed,
            ..SimConfig::default()
        })
        .expect("the default configuration is valid")
    }

    /// A simulation from a configuration; joint values outside their ranges are errors.
    pub fn with_config(cfg: &SimConfig) -> Result<Self, RobotError> {
        let j = &cfg.joints;
        let checks = [
            (Dof::Lift, j.lift_m),
            (Dof::Arm, j.arm_m),
            (Dof::WristYaw, j.wrist_yaw_rad),
            (Dof::WristPitch, j.wrist_pitch_rad),
            (Dof::WristRoll, j.wrist_roll_rad),
            (Dof::Gripper, j.gripper_m),
        ];
        for (dof, v) in checks {
            let (min, max) = dof.limits().range.unwrap_or((f64::MIN, f64::MAX));
            if !v.is_finite() {
                return Err(RobotError::NotFinite {
                    field: dof.name(),
                    value: v,
                });
            }
            if v < min - 1e-9 || v > max + 1e-9 {
                return Err(RobotError::OutOfRange {
                    field: dof.name(),
                    value: v,
                    min,
                    max,
                });
            }
        }
        for (field, v) in [
            ("base.x_m", cfg.base.x_m),
            ("base.y_m", cfg.base.y_m),
            ("base.heading_rad", cfg.base.heading_rad),
            ("door_angle_rad", cfg.door_angle_rad),
            ("curtain_edge_y_m", cfg.curtain_edge_y_m),
            ("jitter_m", cfg.jitter_m),
        ] {
            if !v.is_finite() {
                return Err(RobotError::NotFinite { field, value: v });
            }
        }
        if !(0.0..=home::DOOR_MAX_RAD).contains(&cfg.door_angle_rad) {
            return Err(RobotError::OutOfRange {
                field: "door_angle_rad",
                value: cfg.door_angle_rad,
                min: 0.0,
                max: home::DOOR_MAX_RAD,
            });
        }
        let curtain = cfg
            .curtain_edge_y_m
            .clamp(home::CURTAIN_CLOSED_Y_M, home::CURTAIN_NORTH_Y_M - 0.05);

        let mut joints = cfg.joints;
        let mut held = None;
        if let Some(id) = cfg.held {
            joints.gripper_m = id.spec().grasp_width_m;
            held = Some(Held::Object {
                id,
                in_gripper: grasp::canonical_grip(id),
            });
        }
        let base = cfg.base;
        let poses = kinematics::forward(&base, &joints);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(cfg.seed);
        let mut places = Vec::new();
        for id in ObjectId::ALL {
            // Draw for every object, so one object's override does not shift the others.
            let dx = rng.random_range(-1.0..=1.0) * cfg.jitter_m;
            let dy = rng.random_range(-1.0..=1.0) * cfg.jitter_m;
            let dyaw = rng.random_range(-0.1..=0.1);
            let pose = if Some(id) == cfg.held {
                poses.gripper * grasp::canonical_grip(id)
            } else {
                let mut p = cfg
                    .places
                    .iter()
                    .find(|(o, _)| *o == id)
                    .map(|(_, p)| *p)
                    .unwrap_or_else(|| id.default_place());
                p.x_m += dx;
                p.y_m += dy;
                p.yaw_rad += dyaw;
                scene::placement_pose(id, &p)
            };
            places.push((id, pose));
        }
        let mut scene = Scene::build(&places, &poses, cfg.door_angle_rad, curtain);
        if let Some(Held::Object { id, .. }) = held {
            scene.set_object_held(id, true);
        }
        // One physics step (not counted as robot time) fills the broad phase so queries work
        // from the start. `detect_collisions` would too, but it consumes the bodies' change
        // flags without registering them with the island manager, which later trips rapier's
        // island bookkeeping when a kinematic link first touches an object.
        scene.world.step();
        let mut sim = SimRobot {
            scene,
            steps: 0,
            base,
            joints,
            vel: [0.0; 8],
            cmd: None,
            stopped: false,
            held,
            collisions: 0,
            user_contacts: 0,
            base_blocked: false,
            arm_blocked: false,
            base_episode: false,
            arm_episode: false,
            touching_user: false,
            in_switch_zone: false,
            home: HomeState {
                light_on: cfg.light_on,
                door_angle_rad: cfg.door_angle_rad,
                curtain_edge_y_m: curtain,
                curtain_start_y_m: curtain,
                tapes_wiped: [false; 5],
                shoulder_rub_m: 0.0,
                face_rub_m: 0.0,
            },
            poses,
            depths: Depths::default(),
            rub_prev: None,
            face_prev: None,
        };
        sim.follow_with_head();
        sim.depths = sim.depths_at(&sim.base.clone(), &sim.joints.clone(), true, true);
        Ok(sim)
    }

    pub fn time_s(&self) -> f64 {
        self.steps as f64 * DT_S
    }

    pub fn home(&self) -> &HomeState {
        &self.home
    }

    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// Every link's world pose now.
    pub fn link_poses(&self) -> &LinkPoses {
        &self.poses
    }

    pub fn held(&self) -> Option<Held> {
        self.held
    }

    /// An object's world pose.
    pub fn object_pose(&self, id: ObjectId) -> Option<Isometry3<f64>> {
        self.scene.object_pose(id)
    }

    /// Points the head camera at the grasp centre (Stretch's "follow gripper" head mode).
    fn follow_with_head(&mut self) {
        let target = self.poses.grasp_centre();
        let (pan, tilt) = kinematics::head_look_at(&self.base, target);
        self.joints.head_pan_rad = pan;
        self.joints.head_tilt_rad = tilt;
        self.poses = kinematics::forward(&self.base, &self.joints);
    }

    fn held_pose(&self, poses: &LinkPoses) -> Option<(ObjectId, Isometry3<f64>)> {
        match self.held {
            Some(Held::Object { id, in_gripper }) => Some((id, poses.gripper * in_gripper)),
            _ => None,
        }
    }

    /// Penetration depths into blocking kinds for a candidate pose.
    fn depths_at(
        &self,
        base: &BasePose,
        joints: &JointState,
        base_links: bool,
        manip: bool,
    ) -> Depths {
        let poses = kinematics::forward(base, joints);
        let mut d = Depths::default();
        for (i, link) in LinkId::ALL.iter().enumerate() {
            let m = link.is_manipulator();
            if (m && !manip) || (!m && !base_links) {
                continue;
            }
            let depth = self.scene.penetration(
                &poses.poses[i],
                link.half_extents_m(),
                |info: &ColliderInfo| (m || info.kind != Kind::Floor) && info.kind.blocks_robot(),
            );
            if m {
                d.manip = d.manip.max(depth);
            } else {
                d.base = d.base.max(depth);
            }
        }
        if manip
            && let Some((id, pose)) = self.held_pose(&poses)
            && let Some(o) = self.scene.object(id)
            && let Some(co) = self.scene.world.colliders.get(o.collider)
        {
            let shape = co.shape();
            let local = co.position_wrt_parent().copied().unwrap_or(Pose::IDENTITY);
            let pos = scene::to_pose(&pose) * local;
            d.held = self
                .scene
                .penetration_shape(&pos, shape, |info: &ColliderInfo| info.kind.blocks_robot());
        }
        d
    }

    /// Motion is refused when it takes a link deeper than it was, beyond a 1 mm skin: creeping
    /// in by tiny steps cannot add up, and sliding at constant depth stays possible.
    fn deeper(new: f64, old: f64) -> bool {
        new > old.max(SKIN_M)
    }

    fn step(&mut self) {
        let t = self.time_s();
        let active = if self.stopped {
            None
        } else {
            self.cmd.filter(|c| t < c.until_s)
        };
        let wheel_limit = stretch::base_speed_limit_mps(self.joints.lift_m, self.joints.arm_m);
        let mut target = [0.0; 8];
        for dof in Dof::ALL {
            let lim = dof.limits().max_vel;
            target[dof.index()] = active
                .and_then(|c| c.get(dof))
                .unwrap_or(0.0)
                .clamp(-lim, lim);
        }
        let (tv, tw) = stretch::limit_base_twist(target[0], target[1], wheel_limit);
        target[0] = tv;
        target[1] = tw;

        // Velocities under acceleration limits.
        let base_accel = stretch::base_accel_limit_mps2(self.joints.lift_m, self.joints.arm_m);
        for dof in Dof::ALL {
            let l = dof.limits();
            let a = if self.stopped {
                l.emergency_decel
            } else {
                match dof {
                    Dof::BaseLinear => base_accel,
                    Dof::BaseAngular => base_accel / (stretch::WHEEL_SEPARATION_M / 2.0),
                    _ => l.max_accel,
                }
            };
            let i = dof.index();
            self.vel[i] = approach(self.vel[i], target[i], a * DT_S);
        }
        // Joints: integrate, brake before range ends, clamp.
        let mut cand = self.joints;
        let mut moved_manip = false;
        {
            let fields: [(Dof, f64); 6] = [
                (Dof::Lift, cand.lift_m),
                (Dof::Arm, cand.arm_m),
                (Dof::WristYaw, cand.wrist_yaw_rad),
                (Dof::WristPitch, cand.wrist_pitch_rad),
                (Dof::WristRoll, cand.wrist_roll_rad),
                (Dof::Gripper, cand.gripper_m),
            ];
            let mut out = [0.0; 6];
            for (k, (dof, pos)) in fields.into_iter().enumerate() {
                let i = dof.index();
                let l = dof.limits();
                let (mut min, max) = l.range.unwrap_or((f64::MIN, f64::MAX));
                if dof == Dof::Gripper
                    && let Some(h) = self.held
                {
                    min = min.max(h.grasp_width_m());
                }
                let a = l.max_accel.max(1e-9);
                let mut v = self.vel[i];
                if v > 0.0 {
                    v = v.min((2.0 * a * (max - pos).max(0.0)).sqrt());
                } else if v < 0.0 {
                    v = v.max(-(2.0 * a * (pos - min).max(0.0)).sqrt());
                }
                let mut p = pos + v * DT_S;
                if p >= max {
                    p = max;
                    v = v.min(0.0);
                }
                if p <= min {
                    p = min;
                    v = v.max(0.0);
                }
                self.vel[i] = v;
                if p != pos {
                    moved_manip = true;
                }
                out[k] = p;
            }
            cand.lift_m = out[0];
            cand.arm_m = out[1];
            cand.wrist_yaw_rad = out[2];
            cand.wrist_pitch_rad = out[3];
            cand.wrist_roll_rad = out[4];
            cand.gripper_m = out[5];
        }

        // Manipulator contact: refuse joint motions that go deeper into obstacles.
        let mut arm_blocked = false;
        let mut arm_hit = false;
        if moved_manip {
            let d = self.depths_at(&self.base, &cand, false, true);
            if Self::deeper(d.manip, self.depths.manip) || Self::deeper(d.held, self.depths.held) {
                // Keep each joint's motion that is harmless on its own.
                let mut accepted = self.joints;
                let mut acc_d = self.depths;
                for dof in [
                    Dof::Lift,
                    Dof::Arm,
                    Dof::WristYaw,
                    Dof::WristPitch,
                    Dof::WristRoll,
                    Dof::Gripper,
                ] {
                    let mut trial = accepted;
                    let moved = match dof {
                        Dof::Lift => {
                            trial.lift_m = cand.lift_m;
                            cand.lift_m != accepted.lift_m
                        }
                        Dof::Arm => {
                            trial.arm_m = cand.arm_m;
                            cand.arm_m != accepted.arm_m
                        }
                        Dof::WristYaw => {
                            trial.wrist_yaw_rad = cand.wrist_yaw_rad;
                            cand.wrist_yaw_rad != accepted.wrist_yaw_rad
                        }
                        Dof::WristPitch => {
                            trial.wrist_pitch_rad = cand.wrist_pitch_rad;
                            cand.wrist_pitch_rad != accepted.wrist_pitch_rad
                        }
                        Dof::WristRoll => {
                            trial.wrist_roll_rad = cand.wrist_roll_rad;
                            cand.wrist_roll_rad != accepted.wrist_roll_rad
                        }
                        _ => {
                            trial.gripper_m = cand.gripper_m;
                            cand.gripper_m != accepted.gripper_m
                        }
                    };
                    if !moved {
                        continue;
                    }
                    let td = self.depths_at(&self.base, &trial, false, true);
                    let link_deeper = Self::deeper(td.manip, acc_d.manip);
                    if link_deeper || Self::deeper(td.held, acc_d.held) {
                        self.vel[dof.index()] = 0.0;
                        arm_blocked = true;
                        arm_hit |= link_deeper;
                    } else {
                        accepted = trial;
                        acc_d = td;
                    }
                }
                cand = accepted;
                self.depths.manip = acc_d.manip;
                self.depths.held = acc_d.held;
            } else {
                self.depths.manip = d.manip;
                self.depths.held = d.held;
            }
        }
        self.joints.lift_m = cand.lift_m;
        self.joints.arm_m = cand.arm_m;
        self.joints.wrist_yaw_rad = cand.wrist_yaw_rad;
        self.joints.wrist_pitch_rad = cand.wrist_pitch_rad;
        self.joints.wrist_roll_rad = cand.wrist_roll_rad;
        self.joints.gripper_m = cand.gripper_m;

        // Base: differential drive, refused if any link would go deeper.
        let mut base_blocked = false;
        let mut base_hit = false;
        let (v, w) = (self.vel[0], self.vel[1]);
        if v != 0.0 || w != 0.0 {
            let mid = self.base.heading_rad + w * DT_S / 2.0;
            let nb = BasePose::new(
                self.base.x_m + v * mid.cos() * DT_S,
                self.base.y_m + v * mid.sin() * DT_S,
                kinematics::wrap_pi(self.base.heading_rad + w * DT_S),
            );
            let d = self.depths_at(&nb, &self.joints, true, true);
            let base_deeper = Self::deeper(d.base, self.depths.base);
            let manip_deeper = Self::deeper(d.manip, self.depths.manip);
            if base_deeper || manip_deeper || Self::deeper(d.held, self.depths.held) {
                self.vel[0] = 0.0;
                self.vel[1] = 0.0;
                base_blocked = true;
                base_hit = base_deeper;
                arm_hit |= manip_deeper;
            } else {
                self.base = nb;
                self.depths = d;
            }
        }
        // One collision per contact episode: it starts when motion is refused and ends when
        // the part has come clear again.
        if base_hit && !self.base_episode {
            self.collisions += 1;
            self.base_episode = true;
        } else if !base_hit && self.depths.base < -SEPARATED_M {
            self.base_episode = false;
        }
        if arm_hit && !self.arm_episode {
            self.collisions += 1;
            self.arm_episode = true;
        } else if !arm_hit && self.depths.manip < -SEPARATED_M {
            self.arm_episode = false;
        }
        self.base_blocked = base_blocked;
        self.arm_blocked = arm_blocked || (base_blocked && arm_hit);

        self.poses = kinematics::forward(&self.base, &self.joints);
        self.follow_with_head();
        self.update_grasp();
        self.push_door();
        self.pose_bodies();
        self.scene.world.step();
        self.steps += 1;
        self.update_home();
    }

    fn update_grasp(&mut self) {
        let aperture = self.joints.gripper_m;
        match self.held {
            Some(h) if aperture >= (h.grasp_width_m() + grasp::RELEASE_MARGIN_M).min(0.0895) => {
                self.release()
            }
            Some(Held::Curtain) => {
                let p = self.poses.grasp_centre();
                let off = ((p.x - home::CURTAIN_RAIL_X_M).powi(2)
                    + (p.z
                        .clamp(home::CURTAIN_HANDLE_Z.0, home::CURTAIN_HANDLE_Z.1)
                        - p.z)
                        .powi(2))
                .sqrt();
                if off > grasp::CURTAIN_SLIP_M {
                    self.held = None;
                } else {
                    self.home.curtain_edge_y_m =
                        p.y.clamp(home::CURTAIN_CLOSED_Y_M, home::CURTAIN_NORTH_Y_M - 0.05);
                }
            }
            Some(_) => {}
            None => {
                // Only fingers that are closing (or closed) take hold.
                if self.vel[Dof::Gripper.index()] <= 0.0
                    && let Some(h) = grasp::try_grasp(
                        &self.scene,
                        &self.poses,
                        aperture,
                        self.home.curtain_edge_y_m,
                    )
                {
                    self.attach(h);
                }
            }
        }
    }

    fn attach(&mut self, h: Held) {
        if let Held::Object { id, .. } = h {
            self.scene.set_object_held(id, true);
        }
        self.joints.gripper_m = self.joints.gripper_m.max(h.grasp_width_m());
        self.vel[Dof::Gripper.index()] = 0.0;
        self.held = Some(h);
        self.depths = self.depths_at(&self.base.clone(), &self.joints.clone(), true, true);
    }

    fn release(&mut self) {
        if let Some(Held::Object { id, .. }) = self.held {
            self.scene.set_object_held(id, false);
        }
        self.held = None;
        self.depths.held = -scene::NEAR_M;
    }

    /// The door turns away from any robot link (or held object) that presses into it.
    fn push_door(&mut self) {
        let hinge = Vector3::new(home::DOOR_HINGE[0], home::DOOR_HINGE[1], 0.0);
        let near = self
            .poses
            .poses
            .iter()
            .any(|p| (p.translation.vector - hinge).xy().norm() < home::DOOR_WIDTH_M + 0.5);
        if !near {
            return;
        }
        let leaf_half = [
            home::DOOR_THICKNESS_M / 2.0,
            home::DOOR_WIDTH_M / 2.0,
            home::DOOR_HEIGHT_M / 2.0,
        ];
        let leaf = |a: f64| {
            scene::door_pose(a)
                * Isometry3::translation(0.0, home::DOOR_WIDTH_M / 2.0, home::DOOR_HEIGHT_M / 2.0)
        };
        let hits = |a: f64| {
            let l = leaf(a);
            LinkId::ALL.iter().enumerate().any(|(i, link)| {
                grasp::boxes_intersect(&self.poses.poses[i], link.half_extents_m(), &l, leaf_half)
            })
        };
        let a0 = self.home.door_angle_rad;
        if !hits(a0) {
            return;
        }
        let step = 0.25f64.to_radians();
        for k in 1..=60 {
            for a in [a0 + k as f64 * step, a0 - k as f64 * step] {
                if (0.0..=home::DOOR_MAX_RAD).contains(&a) && !hits(a) {
                    self.home.door_angle_rad = a;
                    return;
                }
            }
        }
    }

    fn pose_bodies(&mut self) {
        self.scene.set_link_poses(&self.poses);
        if let Some((id, pose)) = self.held_pose(&self.poses)
            && let Some(o) = self.scene.object(id).copied()
            && let Some(b) = self.scene.world.bodies.get_mut(o.body)
        {
            b.set_next_kinematic_position(scene::to_pose(&pose));
        }
        let door = self.scene.door;
        if let Some(b) = self.scene.world.bodies.get_mut(door) {
            b.set_next_kinematic_position(scene::to_pose(&scene::door_pose(
                self.home.door_angle_rad,
            )));
        }
        let (cpose, chalf) = scene::curtain_box(self.home.curtain_edge_y_m);
        let curtain = self.scene.curtain;
        if let Some(b) = self.scene.world.bodies.get_mut(curtain) {
            b.set_next_kinematic_position(scene::to_pose(&cpose));
        }
        let cc = self.scene.curtain_collider;
        if let Some(c) = self.scene.world.colliders.get_mut(cc) {
            c.set_shape(SharedShape::cuboid(
                chalf[0] as f32,
                chalf[1] as f32,
                chalf[2] as f32,
            ));
        }
    }

    fn update_home(&mut self) {
        let tips = self.poses.fingertips();
        // Light switch: a fingertip entering the press zone toggles the light.
        let in_zone = home::LIGHT_SWITCH_PRESS_ZONE.contains(tips);
        if in_zone && !self.in_switch_zone {
            self.home.light_on = !self.home.light_on;
        }
        self.in_switch_zone = in_zone;

        // User contact events: a manipulator link or held object entering the user's body.
        let mut touching = false;
        for (i, link) in LinkId::ALL.iter().enumerate() {
            if link.is_manipulator()
                && !self
                    .scene
                    .intersecting(
                        &self.poses.poses[i],
                        link.half_extents_m(),
                        |info: &ColliderInfo| info.kind == Kind::User,
                    )
                    .is_empty()
            {
                touching = true;
                break;
            }
        }
        if touching && !self.touching_user {
            self.user_contacts += 1;
        }
        self.touching_user = touching;

        // Shoulder rub: gripper (fingertips, or what it holds) moving on the left shoulder.
        let tool = self
            .held_pose(&self.poses)
            .map(|(_, p)| p.translation.vector)
            .unwrap_or(tips);
        let shoulder = Vector3::from(home::USER_LEFT_SHOULDER);
        if (tool - shoulder).norm() < 0.06 || (tips - shoulder).norm() < 0.06 {
            if let Some(prev) = self.rub_prev {
                self.home.shoulder_rub_m += (tips - prev).norm();
            }
            self.rub_prev = Some(tips);
        } else {
            self.rub_prev = None;
        }

        // Small towel: wiping the face and the tape.
        if let Some((ObjectId::SmallTowel, pose)) = self.held_pose(&self.poses) {
            let c = pose.translation.vector;
            let face = Vector3::from(home::USER_FACE);
            if (c - face).norm() < 0.08 {
                if let Some(prev) = self.face_prev {
                    self.home.face_rub_m += (c - prev).norm();
                }
                self.face_prev = Some(c);
            } else {
                self.face_prev = None;
            }
            let bottom = self.object_bottom_m(ObjectId::SmallTowel).unwrap_or(c.z);
            for (k, t) in home::TAPE_PIECES.iter().enumerate() {
                let horizontal = ((c.x - t[0]).powi(2) + (c.y - t[1]).powi(2)).sqrt();
                if horizontal < 0.06 && bottom - home::SIDE_TABLE_TOP_M < 0.03 {
                    self.home.tapes_wiped[k] = true;
                }
            }
        } else {
            self.face_prev = None;
        }
    }

    /// Lowest point (m) of an object's collider.
    pub fn object_bottom_m(&self, id: ObjectId) -> Option<f64> {
        let o = self.scene.object(id)?;
        let co = self.scene.world.colliders.get(o.collider)?;
        Some(co.compute_aabb().mins.z as f64)
    }

    /// Top of an object's collider (m).
    pub fn object_top_m(&self, id: ObjectId) -> Option<f64> {
        let o = self.scene.object(id)?;
        let co = self.scene.world.colliders.get(o.collider)?;
        Some(co.compute_aabb().maxs.z as f64)
    }

    /// The held object's id, if an object (not the curtain) is held.
    pub fn held_object(&self) -> Option<ObjectId> {
        match self.held {
            Some(Held::Object { id, .. }) => Some(id),
            _ => None,
        }
    }
}

impl Robot for SimRobot {
    fn command(&mut self, cmd: &JointCommand) -> Result<(), RobotError> {
        cmd.validate()?;
        self.cmd = Some(*cmd);
        self.stopped = false;
        Ok(())
    }

    fn stop(&mut self) {
        self.cmd = None;
        self.stopped = true;
    }

    fn advance_to(&mut self, t_s: f64) -> Result<(), RobotError> {
        if !t_s.is_finite() {
            return Err(RobotError::NotFinite {
                field: "t_s",
                value: t_s,
            });
        }
        let target = (t_s / DT_S + 1e-6).floor().max(0.0) as u64;
        while self.steps < target {
            self.step();
        }
        Ok(())
    }

    fn state(&self) -> RobotState {
        RobotState {
            time_s: self.time_s(),
            base: self.base,
            joints: self.joints,
            velocity: self.vel,
            held: self.held_object(),
            collisions: self.collisions,
            user_contacts: self.user_contacts,
            base_capped: stretch::base_speed_capped(self.joints.lift_m, self.joints.arm_m),
            base_blocked: self.base_blocked,
            arm_blocked: self.arm_blocked,
            stopped: self.stopped,
        }
    }

    fn lidar(&self) -> LidarScan {
        lidar::scan(&self.scene, &self.poses.lidar)
    }

    fn render_depth(
        &self,
        camera: CameraId,
        width: usize,
        height: usize,
    ) -> Result<DepthImage, RobotError> {
        camera::render(&self.scene, &self.poses, camera, width, height)
    }
}
