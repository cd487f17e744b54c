//! The monitor: laser points kept in the world frame, checked in the current base frame; the
//! returns of earlier scans kept where the laser is now blind (closer than its minimum range).

use serde::{Deserialize, Serialize};

use crate::robot::kinematics::{BASE_HALF_WIDTH_M, BASE_X_MAX_M, BASE_X_MIN_M, LIDAR_X_M};
use crate::robot::{BasePose, LidarScan};

/// Zones and timing; defaults chosen for Stretch's base at teleoperation speeds (≤ 0.3 m/s,
/// 0.3 m/s² so ≤ 0.15 m to stop from full speed; 0.04 m from the default 0.15 m/s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MonitorConfig {
    /// Stop zone depth beyond the leading edge (m).
    pub stop_margin_m: f64,
    /// Slow-down zone depth beyond the leading edge (m).
    pub slowdown_margin_m: f64,
    /// Speed factor inside the slow-down zone.
    pub slowdown_ratio: f64,
    /// Zones reach this far beyond the footprint's sides (m).
    pub side_margin_m: f64,
    /// Keep at least this long from contact (s); Nav2's `time_before_collision`.
    pub time_before_collision_s: f64,
    /// Step of the approach simulation (s).
    pub simulation_step_s: f64,
    /// A scan older than this is no evidence (s).
    pub max_scan_age_s: f64,
    /// For a pushing task (the door): inside the stop zone the base may still creep forward at
    /// this speed (m/s) instead of stopping; `None` everywhere else.
    pub push_creep_mps: Option<f64>,
}

impl Default for MonitorConfig {
    fn default() -> Self {
        MonitorConfig {
            stop_margin_m: 0.06,
            slowdown_margin_m: 0.25,
            slowdown_ratio: 0.5,
            side_margin_m: 0.02,
            time_before_collision_s: 2.0,
            simulation_step_s: 0.05,
            max_scan_age_s: 0.35,
            push_creep_mps: None,
        }
    }
}

impl MonitorConfig {
    /// The stop (`slow: false`) or slow-down zone's corners in the world, ahead of the
    /// footprint (`forward`) or behind it, for drawing.
    pub fn zone_world(&self, base: &BasePose, forward: bool, slow: bool) -> [(f64, f64); 4] {
        let depth = if slow {
            self.slowdown_margin_m
        } else {
            self.stop_margin_m
        };
        let (x0, x1) = if forward {
            (BASE_X_MAX_M, BASE_X_MAX_M + depth)
        } else {
            (BASE_X_MIN_M - depth, BASE_X_MIN_M)
        };
        let hw = BASE_HALF_WIDTH_M + self.side_margin_m;
        let (s, c) = base.heading_rad.sin_cos();
        [(x0, -hw), (x1, -hw), (x1, hw), (x0, hw)]
            .map(|(x, y)| (base.x_m + c * x - s * y, base.y_m + s * x + c * y))
    }
}

/// Which rule limited the twist.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Zone {
    Clear,
    Approach,
    Slowdown,
    Stop,
    /// No recent scan.
    NoScan,
}

impl Zone {
    pub fn name(self) -> &'static str {
        match self {
            Zone::Clear => "clear",
            Zone::Approach => "approach",
            Zone::Slowdown => "slow-down",
            Zone::Stop => "stop",
            Zone::NoScan => "no scan",
        }
    }

    /// The base is held: in the stop zone, or without a recent scan.
    pub fn stops(self) -> bool {
        matches!(self, Zone::Stop | Zone::NoScan)
    }
}

/// The monitor's answer for one commanded twist.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Verdict {
    pub v_mps: f64,
    pub w_radps: f64,
    /// Applied factor (1: unchanged).
    pub scale: f64,
    pub zone: Zone,
    /// When the footprint would first touch a point at the commanded twist (s), within T.
    pub time_to_collision_s: Option<f64>,
}

/// Keeps the latest scan and limits base twists against it.
#[derive(Debug, Clone)]
pub struct CollisionMonitor {
    cfg: MonitorConfig,
    /// Laser returns, world frame (x, y).
    points_world: Vec<(f64, f64)>,
    scan_time_s: Option<f64>,
}

impl CollisionMonitor {
    pub fn new(cfg: MonitorConfig) -> Self {
        CollisionMonitor {
            cfg,
            points_world: Vec::new(),
            scan_time_s: None,
        }
    }

    pub fn config(&self) -> &MonitorConfig {
        &self.cfg
    }

    /// Takes a new revolution of the laser, scanned at `t_s`.
    ///
    /// Closer than its minimum range the laser reports nothing (an RPLidar gives no return
    /// there), and that blind disk reaches past the front bumper into the stop zone: an
    /// obstacle the base drives up to would vanish from the scan just as it enters the zone.
    /// So earlier returns that now lie inside the blind disk are kept — the scan has no
    /// evidence that they left — unless they are under the footprint, where nothing can stand
    /// (the object moved, as a pushed door does). Outside the disk the new scan alone counts.
    pub fn update_scan(&mut self, scan: &LidarScan, t_s: f64) {
        let to_laser = scan.origin.inverse();
        let blind_m = scan.range_min_m;
        let unseen = |&(x, y): &(f64, f64)| {
            let p = to_laser * nalgebra::Point3::new(x, y, scan.origin.translation.z);
            // the laser sits on the base's centreline, facing forward
            let (bx, by) = (p.x + LIDAR_X_M, p.y);
            let under_base =
                (BASE_X_MIN_M..=BASE_X_MAX_M).contains(&bx) && by.abs() <= BASE_HALF_WIDTH_M;
            p.x.hypot(p.y) < blind_m && !under_base
        };
        let mut points: Vec<(f64, f64)> =
            self.points_world.iter().copied().filter(unseen).collect();
        points.extend(scan.points_world());
        self.points_world = points;
        self.scan_time_s = Some(t_s);
    }

    /// When the latest scan was taken (s).
    pub fn scan_time_s(&self) -> Option<f64> {
        self.scan_time_s
    }

    /// The latest returns in the frame of `base`.
    fn points_base(&self, base: &BasePose) -> impl Iterator<Item = (f64, f64)> + '_ {
        let (s, c) = base.heading_rad.sin_cos();
        let (bx, by) = (base.x_m, base.y_m);
        self.points_world.iter().map(move |&(x, y)| {
            let (dx, dy) = (x - bx, y - by);
            (c * dx + s * dy, -s * dx + c * dy)
        })
    }

    /// The twist the base may run at `t_s` from `base` when `(v_mps, w_radps)` is commanded.
    pub fn limit(&self, t_s: f64, base: &BasePose, v_mps: f64, w_radps: f64) -> Verdict {
        let mut out = Verdict {
            v_mps,
            w_radps,
            scale: 1.0,
            zone: Zone::Clear,
            time_to_collision_s: None,
        };
        if v_mps == 0.0 && w_radps == 0.0 {
            return out;
        }
        let fresh = self
            .scan_time_s
            .is_some_and(|ts| t_s - ts <= self.cfg.max_scan_age_s && ts <= t_s + 1e-9);
        if !fresh {
            return Verdict {
                v_mps: 0.0,
                w_radps: 0.0,
                scale: 0.0,
                zone: Zone::NoScan,
                time_to_collision_s: None,
            };
        }
        let c = &self.cfg;
        let hw = BASE_HALF_WIDTH_M + c.side_margin_m;
        let mut in_stop = false;
        let mut in_slow = false;
        if v_mps != 0.0 {
            let fwd = v_mps > 0.0;
            for (x, y) in self.points_base(base) {
                if y.abs() > hw {
                    continue;
                }
                // distance beyond the leading edge (negative: within the footprint's length)
                let beyond = if fwd {
                    x - BASE_X_MAX_M
                } else {
                    BASE_X_MIN_M - x
                };
                let inside =
                    (BASE_X_MIN_M..=BASE_X_MAX_M).contains(&x) && y.abs() <= BASE_HALF_WIDTH_M;
                if inside || (0.0..=c.stop_margin_m).contains(&beyond) {
                    in_stop = true;
                    break;
                }
                if (0.0..=c.slowdown_margin_m).contains(&beyond) {
                    in_slow = true;
                }
            }
        }
        if in_stop {
            out.v_mps = match c.push_creep_mps {
                Some(creep) if v_mps > 0.0 => v_mps.min(creep),
                _ => 0.0,
            };
            out.scale = out.v_mps / v_mps;
            out.zone = Zone::Stop;
            // turning in place stays allowed, under the approach check below
            out.w_radps = w_radps;
            let ttc = self.time_to_collision_s(base, 0.0, w_radps);
            out.time_to_collision_s = ttc;
            if let Some(t) = ttc {
                out.w_radps = w_radps * (t / c.time_before_collision_s).min(1.0);
            }
            return out;
        }
        if in_slow {
            out.scale = c.slowdown_ratio;
            out.zone = Zone::Slowdown;
        }
        if let Some(t) = self.time_to_collision_s(base, v_mps, w_radps) {
            out.time_to_collision_s = Some(t);
            let k = (t / c.time_before_collision_s).min(1.0);
            if k < out.scale {
                out.scale = k;
                out.zone = Zone::Approach;
            }
        }
        out.v_mps = v_mps * out.scale;
        out.w_radps = w_radps * out.scale;
        out
    }

    /// First time (s, < T) at which a laser point lies inside the footprint moved along the
    /// constant twist's arc from `base`; points already inside are ignored (they cannot be
    /// avoided by slowing and are the stop zone's business).
    fn time_to_collision_s(&self, base: &BasePose, v_mps: f64, w_radps: f64) -> Option<f64> {
        let c = &self.cfg;
        let inside = |x: f64, y: f64| {
            (BASE_X_MIN_M..=BASE_X_MAX_M).contains(&x) && y.abs() <= BASE_HALF_WIDTH_M
        };
        let steps = (c.time_before_collision_s / c.simulation_step_s).ceil() as usize;
        let pts: Vec<(f64, f64)> = self
            .points_base(base)
            .filter(|&(x, y)| !inside(x, y) && x.hypot(y) < 0.5 + v_mps.abs() * 2.5)
            .collect();
        for k in 1..=steps {
            let t = k as f64 * c.simulation_step_s;
            // pose after t along the arc, in the current base frame
            let th = w_radps * t;
            let (px, py) = if w_radps.abs() < 1e-9 {
                (v_mps * t, 0.0)
            } else {
                let r = v_mps / w_radps;
                (r * th.sin(), r * (1.0 - th.cos()))
            };
            let (s, cth) = th.sin_cos();
            let hit = pts.iter().any(|&(x, y)| {
                let (dx, dy) = (x - px, y - py);
                inside(cth * dx + s * dy, -s * dx + cth * dy)
            });
            if hit {
                return Some(t);
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::lidar::{LIDAR_MAX_M, LIDAR_MIN_M, LIDAR_RAYS};

    /// A scan from `base` of a straight wall `ahead_m` in front of the base origin (x = const in
    /// the base frame), computed analytically ray by ray.
    fn wall_scan(base: &BasePose, wall_x_m: f64) -> LidarScan {
        let inc = std::f64::consts::TAU / LIDAR_RAYS as f64;
        let ranges_m = (0..LIDAR_RAYS)
            .map(|i| {
                let a = i as f64 * inc;
                let (r, c) = (wall_x_m / a.cos(), a.cos());
                if c * wall_x_m > 0.0 && (LIDAR_MIN_M..=LIDAR_MAX_M).contains(&r) {
                    r as f32
                } else {
                    f32::INFINITY
                }
            })
            .collect();
        LidarScan {
            origin: base.isometry(),
            angle_min_rad: 0.0,
            angle_increment_rad: inc,
            range_min_m: LIDAR_MIN_M,
            range_max_m: LIDAR_MAX_M,
            ranges_m,
        }
    }

    fn monitor_with_wall(base: &BasePose, wall_x_m: f64) -> CollisionMonitor {
        let mut m = CollisionMonitor::new(MonitorConfig::default());
        m.update_scan(&wall_scan(base, wall_x_m), 0.0);
        m
    }

    #[test]
    fn far_from_the_wall_the_twist_passes_unchanged() {
        let base = BasePose::new(1.0, 2.0, 0.7);
        // 1 m ahead of the front edge at 0.15 m/s: contact in 6.1 s, beyond T = 2 s
        let m = monitor_with_wall(&base, BASE_X_MAX_M + 1.0);
        let v = m.limit(0.05, &base, 0.15, 0.0);
        assert_eq!((v.zone, v.scale, v.v_mps), (Zone::Clear, 1.0, 0.15));
    }

    #[test]
    fn approaching_scales_by_time_to_collision_over_two_seconds() {
        let base = BasePose::new(0.0, 0.0, 0.0);
        // 0.27 m ahead at 0.3 m/s: contact after 0.9 s (analytically gap / v), so scale 0.45
        let m = monitor_with_wall(&base, BASE_X_MAX_M + 0.27);
        let v = m.limit(0.0, &base, 0.3, 0.0);
        assert_eq!(v.zone, Zone::Approach);
        let t = v.time_to_collision_s.unwrap();
        assert!((t - 0.9).abs() <= 0.05 + 1e-9, "t = {t}");
        assert!((v.scale - t / 2.0).abs() < 1e-12);
        assert!((v.v_mps - 0.3 * t / 2.0).abs() < 1e-12);
    }

    #[test]
    fn the_slowdown_and_stop_zones_act_ahead_only() {
        let base = BasePose::new(0.0, 0.0, 0.0);
        let slow = monitor_with_wall(&base, BASE_X_MAX_M + 0.2);
        let v = slow.limit(0.0, &base, 0.05, 0.0);
        // 0.2 m at 0.05 m/s is 4 s away: only the slow-down zone applies
        assert_eq!((v.zone, v.scale), (Zone::Slowdown, 0.5));
        let stop = monitor_with_wall(&base, BASE_X_MAX_M + 0.04);
        let v = stop.limit(0.0, &base, 0.15, 0.0);
        assert_eq!((v.zone, v.v_mps), (Zone::Stop, 0.0));
        // backing away from the wall is free
        let v = stop.limit(0.0, &base, -0.15, 0.0);
        assert_eq!((v.zone, v.v_mps), (Zone::Clear, -0.15));
        // a pushing task creeps on into contact
        let push = MonitorConfig {
            push_creep_mps: Some(0.04),
            ..MonitorConfig::default()
        };
        let mut m = CollisionMonitor::new(push);
        m.update_scan(&wall_scan(&base, BASE_X_MAX_M + 0.04), 0.0);
        let v = m.limit(0.0, &base, 0.15, 0.0);
        assert_eq!((v.zone, v.v_mps), (Zone::Stop, 0.04));
    }

    #[test]
    fn without_a_recent_scan_the_base_may_not_move() {
        let base = BasePose::new(0.0, 0.0, 0.0);
        let m = CollisionMonitor::new(MonitorConfig::default());
        assert_eq!(m.limit(0.0, &base, 0.1, 0.0).zone, Zone::NoScan);
        let m = monitor_with_wall(&base, 5.0);
        assert_eq!(m.limit(0.2, &base, 0.1, 0.0).zone, Zone::Clear);
        let stale = m.limit(0.5, &base, 0.1, 0.2);
        assert_eq!(
            (stale.zone, stale.v_mps, stale.w_radps),
            (Zone::NoScan, 0.0, 0.0)
        );
        // standing still needs no evidence
        assert_eq!(m.limit(9.0, &base, 0.0, 0.0).zone, Zone::Clear);
    }

    #[test]
    fn a_turn_in_place_is_slowed_when_a_corner_would_sweep_into_a_wall() {
        // the rear corners are 0.30 m from the origin; a wall 0.27 m behind is inside that
        // sweep but clear of the footprint now (rear edge at −0.25)
        let base = BasePose::new(0.0, 0.0, 0.0);
        let m = monitor_with_wall(&base, -0.27);
        let v = m.limit(0.0, &base, 0.0, 0.4);
        assert_eq!(v.zone, Zone::Approach, "{v:?}");
        assert!(v.w_radps < 0.4 && v.w_radps > 0.0);
        // a wall 0.4 m behind is outside the swept circle
        let m = monitor_with_wall(&base, -0.4);
        assert_eq!(m.limit(0.0, &base, 0.0, 0.4).zone, Zone::Clear);
    }

    /// A scan from `base` of a post (a chair leg, a jamb's edge) of radius `r_m` at `(x, 0)` in
    /// the base frame, ray by ray: the rays that hit it, at their analytic range, if the laser
    /// can see that close.
    fn post_scan(base: &BasePose, x_m: f64, r_m: f64) -> LidarScan {
        let mut s = wall_scan(base, 100.0);
        for (i, range) in s.ranges_m.iter_mut().enumerate() {
            let a = i as f64 * s.angle_increment_rad;
            // ray (cos a, sin a)·t meets the circle |p − (x, 0)| = r
            let b = x_m * a.cos();
            let disc = b * b - (x_m * x_m - r_m * r_m);
            *range = if disc >= 0.0 && b - disc.sqrt() >= LIDAR_MIN_M {
                (b - disc.sqrt()) as f32
            } else {
                f32::INFINITY
            };
        }
        s
    }

    #[test]
    fn an_obstacle_too_close_for_the_laser_to_see_still_stops_the_base() {
        // a 1 cm post 3 cm beyond the bumper, 0.12 m from the laser: inside its 0.15 m blind
        // disk, so the scan taken there has no return from it at all
        let post_x = BASE_X_MAX_M + 0.03;
        let here = BasePose::new(0.0, 0.0, 0.0);
        let blind = post_scan(&here, post_x, 0.01);
        assert!(blind.ranges_m.iter().all(|r| r.is_infinite()));
        let mut fresh = CollisionMonitor::new(MonitorConfig::default());
        fresh.update_scan(&blind, 0.0);
        assert_eq!(
            fresh.limit(0.0, &here, 0.15, 0.0).zone,
            Zone::Clear,
            "a monitor without memory drives into it"
        );
        // scanned on the way in, 0.25 m back: the post was seen, and stays known
        let before = BasePose::new(-0.25, 0.0, 0.0);
        let mut m = CollisionMonitor::new(MonitorConfig::default());
        m.update_scan(&post_scan(&before, post_x + 0.25, 0.01), 0.0);
        assert_eq!(m.limit(0.0, &before, 0.15, 0.0).zone, Zone::Approach);
        m.update_scan(&blind, 0.1);
        let v = m.limit(0.1, &here, 0.15, 0.0);
        assert_eq!((v.zone, v.v_mps), (Zone::Stop, 0.0), "{v:?}");
        // and is kept scan after scan while the laser cannot see it
        m.update_scan(&blind, 0.2);
        assert_eq!(m.limit(0.2, &here, 0.15, 0.0).zone, Zone::Stop);
        // backing away stays free; once out of the blind disk the scan decides again
        assert_eq!(m.limit(0.2, &here, -0.1, 0.0).zone, Zone::Clear);
        let back = BasePose::new(-0.2, 0.0, 0.0);
        m.update_scan(&wall_scan(&back, 100.0), 0.3);
        assert_eq!(
            m.limit(0.3, &back, 0.15, 0.0).zone,
            Zone::Clear,
            "the post was taken away: the new scan sees nothing there"
        );
    }

    #[test]
    fn a_kept_return_under_the_footprint_is_dropped() {
        // a door leaf pushed ahead of the bumper: once the base has crept over where it was,
        // the old return cannot be an obstacle
        let at = BasePose::new(0.0, 0.0, 0.0);
        let mut m = CollisionMonitor::new(MonitorConfig::default());
        m.update_scan(&post_scan(&BasePose::new(-0.3, 0.0, 0.0), 0.42, 0.01), 0.0);
        m.update_scan(&wall_scan(&at, 100.0), 0.1);
        assert_eq!(m.limit(0.1, &at, 0.1, 0.0).zone, Zone::Stop);
        let over = BasePose::new(0.1, 0.0, 0.0);
        m.update_scan(&wall_scan(&over, 100.0), 0.2);
        assert_eq!(m.limit(0.2, &over, -0.1, 0.0).zone, Zone::Clear);
        assert_eq!(m.limit(0.2, &over, 0.1, 0.0).zone, Zone::Clear);
    }

    #[test]
    fn points_are_checked_in_the_current_frame_not_the_scan_frame() {
        // scanned facing a wall 0.2 m ahead (slow-down zone); the robot has since turned 90°:
        // the wall runs along its right side, 0.29 m away, and nothing is ahead
        let scanned = BasePose::new(0.0, 0.0, 0.0);
        let m = monitor_with_wall(&scanned, BASE_X_MAX_M + 0.2);
        assert_eq!(m.limit(0.1, &scanned, 0.05, 0.0).zone, Zone::Slowdown);
        let turned = BasePose::new(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        assert_eq!(m.limit(0.1, &turned, 0.05, 0.0).zone, Zone::Clear);
    }
}
