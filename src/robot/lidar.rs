//! The base laser: a 2-D scan like Stretch's RPLidar A1 (360 rays, 0.15–12 m) by rapier ray
//! casts in the horizontal plane at the laser's height, the robot's own links excluded.

use nalgebra::{Isometry3, Vector3};

use super::home::Kind;
use super::scene::{ColliderInfo, Scene};

pub const LIDAR_RAYS: usize = 360;
pub const LIDAR_MIN_M: f64 = 0.15;
pub const LIDAR_MAX_M: f64 = 12.0;

/// One revolution. Ray `i` points at `angle_min_rad + i · angle_increment_rad` in the base frame
/// (0 = forward, counter-clockwise positive), like ROS's `LaserScan`.
#[derive(Clone, Debug, PartialEq)]
pub struct LidarScan {
    /// The laser's world pose when scanned.
    pub origin: Isometry3<f64>,
    pub angle_min_rad: f64,
    pub angle_increment_rad: f64,
    pub range_min_m: f64,
    pub range_max_m: f64,
    /// Metres; `f32::INFINITY` where nothing was within range (or closer than the minimum).
    pub ranges_m: Vec<f32>,
}

impl LidarScan {
    /// Hit points in world coordinates (x, y), skipping rays without a return.
    pub fn points_world(&self) -> Vec<(f64, f64)> {
        self.ranges_m
            .iter()
            .enumerate()
            .filter(|(_, r)| r.is_finite())
            .map(|(i, r)| {
                let a = self.angle_min_rad + i as f64 * self.angle_increment_rad;
                let p = self.origin
                    * nalgebra::Point3::new(a.cos() * *r as f64, a.sin() * *r as f64, 0.0);
                (p.x, p.y)
            })
            .collect()
    }

    /// Shortest return (m), if any.
    pub fn min_range_m(&self) -> Option<f32> {
        self.ranges_m
            .iter()
            .copied()
            .filter(|r| r.is_finite())
            .min_by(|a, b| a.total_cmp(b))
    }
}

/// Scans from the laser's world pose.
pub fn scan(scene: &Scene, origin: &Isometry3<f64>) -> LidarScan {
    let pred =
        |i: &ColliderInfo| !matches!(i.kind, Kind::Robot | Kind::Tape) && !(i.kind == Kind::Floor);
    let inc = std::f64::consts::TAU / LIDAR_RAYS as f64;
    let o = origin.translation.vector;
    let ranges_m = (0..LIDAR_RAYS)
        .map(|i| {
            let a = i as f64 * inc;
            let dir = origin.rotation * Vector3::new(a.cos(), a.sin(), 0.0);
            match scene.cast_ray(o, dir, LIDAR_MAX_M, &pred) {
                Some((d, _)) if d >= LIDAR_MIN_M => d as f32,
                _ => f32::INFINITY,
            }
        })
        .collect();
    LidarScan {
        origin: *origin,
        angle_min_rad: 0.0,
        angle_increment_rad: inc,
        range_min_m: LIDAR_MIN_M,
        range_max_m: LIDAR_MAX_M,
        ranges_m,
    }
}
