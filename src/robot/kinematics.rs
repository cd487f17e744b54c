//! Forward kinematics of the simulated Stretch 3 (nalgebra, f64) and the link geometry.
//!
//! Frames: world z up, x east, y north; the base frame has x forward, y left, z up, its origin
//! on the floor midway between the drive wheels (the point the base turns about). The arm
//! points to the robot's right (−y); wrist yaw 0 continues the arm outwards, yaw π/2 points the
//! gripper forward, yaw ≈ 3 folds it back over the base (Stretch's stow). Pitch > 0 tilts the
//! fingertips up, roll turns the fingers about the gripper's pointing axis.
//!
//! The gripper frame G: x along the fingers (approach), y the closing axis, z up at zero pitch
//! and roll. Cameras: x the optical axis, y left, z up.
//!
//! Link dimensions are approximations of Stretch 3 (hardware guide drawings and URDF, rounded):
//! base footprint 0.34 m × 0.33 m, 0.18 m high; mast 1.14 m at the base's left rear; lift
//! carriage around the mast; five telescoping arm tubes of 0.32 m; dex wrist hanging 0.07 m
//! below the arm; fingers 0.14 m beyond the wrist body.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// Base footprint in the base frame (m): x from −0.25 to 0.09, y ±0.165.
pub const BASE_X_MIN_M: f64 = -0.25;
pub const BASE_X_MAX_M: f64 = 0.09;
pub const BASE_HALF_WIDTH_M: f64 = 0.165;

/// The base footprint's circumscribed radius about its rotation centre (the origin between
/// the drive wheels): the farthest corner of the 0.34 × 0.33 m box, ≈ 0.30 m — the disc a turn
/// in place sweeps.
pub fn base_circumscribed_radius_m() -> f64 {
    BASE_X_MIN_M
        .abs()
        .max(BASE_X_MAX_M.abs())
        .hypot(BASE_HALF_WIDTH_M)
}
/// Base body height (m); the body starts 2 cm above the floor (wheels and casters below).
pub const BASE_TOP_M: f64 = 0.18;
pub const BASE_BOTTOM_M: f64 = 0.02;
/// The mast's axis in the base frame (m): back-left.
pub const MAST_X_M: f64 = -0.07;
pub const MAST_Y_M: f64 = 0.13;
pub const MAST_TOP_M: f64 = 1.34;
/// The arm's centre line is this far in front of the mast (m).
pub const ARM_X_M: f64 = 0.01;
/// Arm axis height at lift 0 (m): just above the base.
pub const ARM_Z0_M: f64 = 0.21;
/// Length of each telescoping tube and the retracted reach from the mast axis (m).
pub const ARM_TUBE_M: f64 = 0.32;
pub const ARM_TUBES: usize = 5;
/// Pitch axis below the wrist yaw axis (m).
pub const WRIST_DROP_M: f64 = 0.07;
/// Roll axis origin beyond the pitch axis, along the gripper (m).
pub const PITCH_TO_ROLL_M: f64 = 0.04;
/// Fingers span x ∈ [FINGER_START, FINGER_END] in G (m); `finger_length_m` in stretch_body
/// is 0.171 m from the finger's pivot.
pub const FINGER_START_M: f64 = 0.06;
pub const FINGER_END_M: f64 = 0.20;
pub const FINGER_THICKNESS_M: f64 = 0.015;
pub const FINGER_HEIGHT_M: f64 = 0.03;
/// Grasp centre: the point between the finger pads an object is held at (in G, m).
pub const GRASP_CENTRE_X_M: f64 = 0.15;
/// Lidar (RPLidar A1) height above the floor and position in the base frame (m).
pub const LIDAR_X_M: f64 = 0.0;
pub const LIDAR_Z_M: f64 = 0.19;

/// The base's pose on the floor.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BasePose {
    pub x_m: f64,
    pub y_m: f64,
    pub heading_rad: f64,
}

impl BasePose {
    pub fn new(x_m: f64, y_m: f64, heading_rad: f64) -> Self {
        Self {
            x_m,
            y_m,
            heading_rad,
        }
    }

    pub fn isometry(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(self.x_m, self.y_m, 0.0),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.heading_rad),
        )
    }

    /// A point given in the base frame, in world coordinates.
    pub fn to_world(&self, p_base: Vector3<f64>) -> Vector3<f64> {
        (self.isometry() * Point3::from(p_base)).coords
    }

    /// A world point in the base frame.
    pub fn to_base(&self, p_world: Vector3<f64>) -> Vector3<f64> {
        (self.isometry().inverse() * Point3::from(p_world)).coords
    }
}

/// Positions of every joint (the base aside). Head pan/tilt are not commanded by the decoder:
/// the simulation points the head camera at the gripper.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    pub lift_m: f64,
    pub arm_m: f64,
    pub wrist_yaw_rad: f64,
    pub wrist_pitch_rad: f64,
    pub wrist_roll_rad: f64,
    /// Aperture between the finger pads (m).
    pub gripper_m: f64,
    pub head_pan_rad: f64,
    pub head_tilt_rad: f64,
}

impl Default for JointState {
    /// Stretch's stow pose (`robot.stow` of `robot_params_SE3.py`: lift 0.23… here 0.3 with
    /// the dex wrist's stow), gripper closed.
    fn default() -> Self {
        Self {
            lift_m: 0.3,
            arm_m: 0.0,
            wrist_yaw_rad: 3.0,
            wrist_pitch_rad: -0.52,
            wrist_roll_rad: 0.0,
            gripper_m: 0.0,
            head_pan_rad: 0.0,
            head_tilt_rad: 0.0,
        }
    }
}

/// The robot's links, in the order of [`LinkPoses::poses`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LinkId {
    Base,
    Mast,
    Head,
    LiftCarriage,
    ArmTube0,
    ArmTube1,
    ArmTube2,
    ArmTube3,
    ArmTube4,
    WristYaw,
    GripperBody,
    FingerLeft,
    FingerRight,
}

impl LinkId {
    pub const ALL: [LinkId; 13] = [
        LinkId::Base,
        LinkId::Mast,
        LinkId::Head,
        LinkId::LiftCarriage,
        LinkId::ArmTube0,
        LinkId::ArmTube1,
        LinkId::ArmTube2,
        LinkId::ArmTube3,
        LinkId::ArmTube4,
        LinkId::WristYaw,
        LinkId::GripperBody,
        LinkId::FingerLeft,
        LinkId::FingerRight,
    ];

    pub fn name(self) -> &'static str {
        match self {
            LinkId::Base => "base",
            LinkId::Mast => "mast",
            LinkId::Head => "head",
            LinkId::LiftCarriage => "lift-carriage",
            LinkId::ArmTube0 => "arm-tube-0",
            LinkId::ArmTube1 => "arm-tube-1",
            LinkId::ArmTube2 => "arm-tube-2",
            LinkId::ArmTube3 => "arm-tube-3",
            LinkId::ArmTube4 => "arm-tube-4",
            LinkId::WristYaw => "wrist-yaw",
            LinkId::GripperBody => "gripper-body",
            LinkId::FingerLeft => "finger-left",
            LinkId::FingerRight => "finger-right",
        }
    }

    /// Box half-extents (m) of the link in its own frame (the pose is the box centre).
    pub fn half_extents_m(self) -> [f64; 3] {
        match self {
            LinkId::Base => [
                (BASE_X_MAX_M - BASE_X_MIN_M) / 2.0,
                BASE_HALF_WIDTH_M,
                (BASE_TOP_M - BASE_BOTTOM_M) / 2.0,
            ],
            LinkId::Mast => [0.03, 0.03, (MAST_TOP_M - BASE_TOP_M) / 2.0],
            LinkId::Head => [0.06, 0.08, 0.04],
            LinkId::LiftCarriage => [0.05, 0.05, 0.07],
            LinkId::ArmTube0
            | LinkId::ArmTube1
            | LinkId::ArmTube2
            | LinkId::ArmTube3
            | LinkId::ArmTube4 => [0.03, ARM_TUBE_M / 2.0, 0.02],
            LinkId::WristYaw => [0.025, 0.025, 0.035],
            LinkId::GripperBody => [0.03, 0.045, 0.025],
            LinkId::FingerLeft | LinkId::FingerRight => [
                (FINGER_END_M - FINGER_START_M) / 2.0,
                FINGER_THICKNESS_M / 2.0,
                FINGER_HEIGHT_M / 2.0,
            ],
        }
    }

    /// Links carried by the lift and arm (the manipulator), as opposed to the base and mast.
    pub fn is_manipulator(self) -> bool {
        !matches!(self, LinkId::Base | LinkId::Mast | LinkId::Head)
    }
}

/// World poses of every link (box centres), the gripper frame, the grasp centre and cameras.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkPoses {
    /// Indexed like [`LinkId::ALL`].
    pub poses: [Isometry3<f64>; 13],
    /// Gripper frame G (origin on the roll axis, at the wrist body).
    pub gripper: Isometry3<f64>,
    /// Wrist yaw axis at the arm's end (its rotation: yaw applied).
    pub wrist: Isometry3<f64>,
    pub head_camera: Isometry3<f64>,
    pub wrist_camera: Isometry3<f64>,
    pub lidar: Isometry3<f64>,
}

impl LinkPoses {
    pub fn get(&self, link: LinkId) -> &Isometry3<f64> {
        &self.poses[link as usize]
    }

    /// The point between the finger pads where an object is held (world, m).
    pub fn grasp_centre(&self) -> Vector3<f64> {
        self.gripper_point(Vector3::new(GRASP_CENTRE_X_M, 0.0, 0.0))
    }

    /// Midpoint of the fingertips (world, m).
    pub fn fingertips(&self) -> Vector3<f64> {
        self.gripper_point(Vector3::new(FINGER_END_M, 0.0, 0.0))
    }

    /// A point given in the gripper frame G, in world coordinates.
    pub fn gripper_point(&self, p_g: Vector3<f64>) -> Vector3<f64> {
        (self.gripper * Point3::from(p_g)).coords
    }
}

fn rz(a: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a)
}
fn ry(a: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::y_axis(), a)
}
fn rx(a: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), a)
}

fn iso(t: Vector3<f64>, r: UnitQuaternion<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::from(t), r)
}

/// Arm axis height above the floor (m) for a lift position.
pub fn arm_height_m(lift_m: f64) -> f64 {
    ARM_Z0_M + lift_m
}

/// Gripper orientation relative to the base for the wrist angles: the arm's direction (−y),
/// then yaw about z, pitch (tip up for > 0) and roll about the pointing axis.
pub fn wrist_rotation(yaw: f64, pitch: f64, roll: f64) -> UnitQuaternion<f64> {
    rz(-std::f64::consts::FRAC_PI_2 + yaw) * ry(-pitch) * rx(roll)
}

/// Offset (base frame, m) from the wrist yaw axis at the arm's end to a point `p_g` of the
/// gripper frame, for the given wrist angles. Independent of lift, arm and base.
pub fn wrist_offset(yaw: f64, pitch: f64, roll: f64, p_g: Vector3<f64>) -> Vector3<f64> {
    let r_yaw = rz(-std::f64::consts::FRAC_PI_2 + yaw);
    let r_pitch = r_yaw * ry(-pitch);
    let r_roll = r_pitch * rx(roll);
    r_yaw * Vector3::new(0.0, 0.0, -WRIST_DROP_M)
        + r_pitch * Vector3::new(PITCH_TO_ROLL_M, 0.0, 0.0)
        + r_roll * p_g
}

/// The wrist yaw axis at the arm's end, in the base frame (m).
pub fn wrist_point_base(lift_m: f64, arm_m: f64) -> Vector3<f64> {
    Vector3::new(ARM_X_M, MAST_Y_M - ARM_TUBE_M - arm_m, arm_height_m(lift_m))
}

/// Forward kinematics: every link's world pose for a base pose and joint positions.
pub fn forward(base: &BasePose, j: &JointState) -> LinkPoses {
    let b = base.isometry();
    let z_arm = arm_height_m(j.lift_m);
    let identity = UnitQuaternion::identity();
    let in_world = |t: Vector3<f64>, r: UnitQuaternion<f64>| b * iso(t, r);

    let base_box = in_world(
        Vector3::new(
            (BASE_X_MIN_M + BASE_X_MAX_M) / 2.0,
            0.0,
            (BASE_TOP_M + BASE_BOTTOM_M) / 2.0,
        ),
        identity,
    );
    let mast = in_world(
        Vector3::new(MAST_X_M, MAST_Y_M, (MAST_TOP_M + BASE_TOP_M) / 2.0),
        identity,
    );
    let head_axis = Vector3::new(MAST_X_M, MAST_Y_M, MAST_TOP_M + 0.04);
    let r_pan = rz(j.head_pan_rad);
    let head = in_world(head_axis, r_pan);
    let carriage = in_world(Vector3::new(MAST_X_M, MAST_Y_M, z_arm), identity);

    let tube = |k: usize| {
        let end_y = MAST_Y_M - ARM_TUBE_M - j.arm_m * k as f64 / (ARM_TUBES - 1) as f64;
        in_world(
            Vector3::new(ARM_X_M, end_y + ARM_TUBE_M / 2.0, z_arm),
            identity,
        )
    };

    let w = wrist_point_base(j.lift_m, j.arm_m);
    let r_yaw = rz(-std::f64::consts::FRAC_PI_2 + j.wrist_yaw_rad);
    let wrist = in_world(w, r_yaw);
    let wrist_link = in_world(w + r_yaw * Vector3::new(0.0, 0.0, -0.035), r_yaw);
    let r_pitch = r_yaw * ry(-j.wrist_pitch_rad);
    let pitch_axis = w + r_yaw * Vector3::new(0.0, 0.0, -WRIST_DROP_M);
    let roll_origin = pitch_axis + r_pitch * Vector3::new(PITCH_TO_ROLL_M, 0.0, 0.0);
    let r_g = r_pitch * rx(j.wrist_roll_rad);
    let g = iso(roll_origin, r_g);
    let gripper = b * g;
    let at_g = |p: Vector3<f64>| b * (g * iso(p, identity));
    let gripper_body = at_g(Vector3::new(0.03, 0.0, 0.0));
    let finger_x = (FINGER_START_M + FINGER_END_M) / 2.0;
    let finger_y = j.gripper_m.max(0.0) / 2.0 + FINGER_THICKNESS_M / 2.0;
    let finger_left = at_g(Vector3::new(finger_x, finger_y, 0.0));
    let finger_right = at_g(Vector3::new(finger_x, -finger_y, 0.0));

    // Head camera (D435i) in front of the pan axis, tilted (tilt > 0 looks up).
    let head_camera = in_world(
        head_axis + r_pan * Vector3::new(0.05, 0.0, 0.02),
        r_pan * ry(-j.head_tilt_rad),
    );
    // Wrist camera (D405) above the gripper body, looking along the fingers, 0.35 rad down
    // so the grasp centre is in view.
    let wrist_camera = at_g(Vector3::new(0.0, 0.0, 0.05)) * iso(Vector3::zeros(), ry(0.35));
    let lidar = in_world(Vector3::new(LIDAR_X_M, 0.0, LIDAR_Z_M), identity);

    LinkPoses {
        poses: [
            base_box,
            mast,
            head,
            carriage,
            tube(0),
            tube(1),
            tube(2),
            tube(3),
            tube(4),
            wrist_link,
            gripper_body,
            finger_left,
            finger_right,
        ],
        gripper,
        wrist,
        head_camera,
        wrist_camera,
        lidar,
    }
}

/// Head pan and tilt (rad) that point the head camera at a world point, clamped to Stretch 3's
/// head range (pan −4.04…1.73, tilt −1.53…0.79 rad; approximate).
pub fn head_look_at(base: &BasePose, target_world: Vector3<f64>) -> (f64, f64) {
    let head_axis = Vector3::new(MAST_X_M, MAST_Y_M, MAST_TOP_M + 0.04);
    let p = base.to_base(target_world) - head_axis;
    let pan = p.y.atan2(p.x).clamp(-4.04, 1.73);
    let horizontal = (p.x * p.x + p.y * p.y).sqrt().max(1e-6);
    let tilt = p.z.atan2(horizontal).clamp(-1.53, 0.79);
    (pan, tilt)
}

/// Lift and arm positions that put the gripper point `p_g` (gripper frame) on a world point,
/// for the given base pose and wrist angles. Returns `(lift_m, arm_m, lateral_error_m)`: the
/// lateral error is how far the point lies off the arm's line (along the base's x axis); only
/// the base can remove it. The values may be outside the joint ranges: the caller checks.
pub fn arm_for_point(
    base: &BasePose,
    yaw: f64,
    pitch: f64,
    roll: f64,
    p_g: Vector3<f64>,
    target_world: Vector3<f64>,
) -> (f64, f64, f64) {
    let p = base.to_base(target_world);
    let d = wrist_offset(yaw, pitch, roll, p_g);
    let lift = p.z - d.z - ARM_Z0_M;
    let arm = MAST_Y_M - ARM_TUBE_M + d.y - p.y;
    let lateral = p.x - (ARM_X_M + d.x);
    (lift, arm, lateral)
}

/// A base pose with the given heading from which the gripper point `p_g` reaches a world point
/// with the arm extended by `arm_m` (the lift then follows from [`arm_for_point`]).
pub fn base_for_point(
    heading_rad: f64,
    arm_m: f64,
    yaw: f64,
    pitch: f64,
    roll: f64,
    p_g: Vector3<f64>,
    target_world: Vector3<f64>,
) -> BasePose {
    let d = wrist_offset(yaw, pitch, roll, p_g);
    // The point in the base frame at which the tool lands, height aside.
    let local = Vector3::new(ARM_X_M + d.x, MAST_Y_M - ARM_TUBE_M - arm_m + d.y, 0.0);
    let r = rz(heading_rad);
    let offset = r * local;
    BasePose::new(
        target_world.x - offset.x,
        target_world.y - offset.y,
        heading_rad,
    )
}

/// An angle brought into [−π, π) (headings, bearings, heading errors).
pub fn wrap_pi(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let mut x = (a + std::f64::consts::PI) % t;
    if x < 0.0 {
        x += t;
    }
    x - std::f64::consts::PI
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    fn close(a: Vector3<f64>, b: Vector3<f64>) -> bool {
        (a - b).norm() < 1e-9
    }

    #[test]
    fn grasp_centre_at_zero_wrist_is_straight_out_along_minus_y() {
        let j = JointState {
            lift_m: 0.5,
            arm_m: 0.2,
            wrist_yaw_rad: 0.0,
            wrist_pitch_rad: 0.0,
            wrist_roll_rad: 0.0,
            gripper_m: 0.05,
            ..JointState::default()
        };
        let poses = forward(&BasePose::default(), &j);
        // By hand: wrist at (0.01, 0.13 − 0.32 − 0.2, 0.21 + 0.5) = (0.01, −0.39, 0.71);
        // pitch axis 0.07 lower; the grasp centre 0.04 + 0.15 further along −y.
        let expected = Vector3::new(0.01, -0.39 - 0.19, 0.71 - 0.07);
        assert!(
            close(poses.grasp_centre(), expected),
            "{}",
            poses.grasp_centre()
        );
        // Fingers on either side along the closing axis (world x here).
        let fl = poses.get(LinkId::FingerLeft).translation.vector;
        let fr = poses.get(LinkId::FingerRight).translation.vector;
        assert!(((fl.x - fr.x) - (0.05 + FINGER_THICKNESS_M)).abs() < 1e-9);
    }

    #[test]
    fn base_heading_rotates_everything_and_yaw_turns_gripper_forward() {
        let j = JointState {
            lift_m: 0.0,
            arm_m: 0.0,
            wrist_yaw_rad: FRAC_PI_2,
            wrist_pitch_rad: 0.0,
            wrist_roll_rad: 0.0,
            ..JointState::default()
        };
        let base = BasePose::new(1.0, 2.0, FRAC_PI_2);
        let poses = forward(&base, &j);
        // Base frame: wrist (0.01, −0.19, 0.21); yaw π/2 points the gripper to +x (forward),
        // so the grasp centre is at (0.01 + 0.19, −0.19, 0.14). Heading π/2 maps base (x, y)
        // to world (−y, x), plus (1, 2).
        let expected = Vector3::new(1.0 + 0.19, 2.0 + 0.01 + 0.19, 0.14);
        assert!(
            close(poses.grasp_centre(), expected),
            "{}",
            poses.grasp_centre()
        );
    }

    #[test]
    fn pitch_down_puts_fingers_below_the_wrist() {
        let j = JointState {
            lift_m: 0.6,
            arm_m: 0.1,
            wrist_yaw_rad: 0.0,
            wrist_pitch_rad: -FRAC_PI_2,
            wrist_roll_rad: 0.0,
            ..JointState::default()
        };
        let poses = forward(&BasePose::default(), &j);
        let w = wrist_point_base(0.6, 0.1);
        let expected =
            w + Vector3::new(0.0, 0.0, -WRIST_DROP_M - PITCH_TO_ROLL_M - GRASP_CENTRE_X_M);
        assert!((poses.grasp_centre() - expected).norm() < 1e-9);
    }

    #[test]
    fn ik_inverts_fk() {
        let base = BasePose::new(0.3, -0.4, 0.7);
        let (yaw, pitch, roll) = (0.3, 0.2, -0.4);
        let j = JointState {
            lift_m: 0.8,
            arm_m: 0.33,
            wrist_yaw_rad: yaw,
            wrist_pitch_rad: pitch,
            wrist_roll_rad: roll,
            ..JointState::default()
        };
        let p = forward(&base, &j).grasp_centre();
        let g = Vector3::new(GRASP_CENTRE_X_M, 0.0, 0.0);
        let (lift, arm, lateral) = arm_for_point(&base, yaw, pitch, roll, g, p);
        assert!((lift - 0.8).abs() < 1e-9 && (arm - 0.33).abs() < 1e-9 && lateral.abs() < 1e-9);
        let b2 = base_for_point(0.7, 0.33, yaw, pitch, roll, g, p);
        assert!((b2.x_m - 0.3).abs() < 1e-9 && (b2.y_m + 0.4).abs() < 1e-9);
    }

    #[test]
    fn head_looks_at_point() {
        let base = BasePose::new(0.0, 0.0, 0.0);
        let target = Vector3::new(2.0 + MAST_X_M, MAST_Y_M, MAST_TOP_M + 0.04);
        let (pan, tilt) = head_look_at(&base, target);
        assert!(pan.abs() < 1e-9 && tilt.abs() < 1e-9);
    }
}
