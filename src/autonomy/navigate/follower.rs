//! [`RegulatedPurePursuit`]: a path follower in the manner of Nav2's Regulated Pure Pursuit
//! controller (Macenski et al., 2023): a lookahead point on the path, the arc through it, the
//! linear speed scaled down on tight curvature and when approaching the goal, rotation in place
//! when the heading error is large, and a goal tolerance. Then Stretch's wheel limit.

use super::path::Path;
use crate::robot::kinematics::{BasePose, wrap_pi};
use crate::robot::stretch::limit_base_twist;

/// The follower's parameters. Nav2 RPP names in brackets; values are Nav2's defaults where the
/// robot allows them, else ours (said so).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RppParams {
    /// `desired_linear_vel` 0.3 m/s: the cap (Nav2's default 0.5 is above it).
    pub desired_linear_mps: f64,
    /// `lookahead_dist` 0.6 m (fixed lookahead; Nav2's default, velocity scaling off).
    pub lookahead_m: f64,
    /// `regulated_linear_scaling_min_radius` 0.9 m: below this turning radius speed scales
    /// with the radius.
    pub min_radius_m: f64,
    /// `regulated_linear_scaling_min_speed` 0.1 m/s (ours: Nav2's 0.25 is most of our cap).
    pub min_regulated_mps: f64,
    /// `approach_velocity_scaling_dist` 0.6 m and `min_approach_linear_velocity` 0.05 m/s.
    pub approach_dist_m: f64,
    pub min_approach_mps: f64,
    /// `rotate_to_heading_min_angle` 0.785 rad: rotate in place above this heading error.
    pub rotate_min_angle_rad: f64,
    /// `rotate_to_heading_angular_vel` 1.0 rad/s (ours: Nav2's 1.8 is near Stretch's 1.9
    /// limit; gentler for a supervised user), approached proportionally (gain below).
    pub rotate_max_radps: f64,
    /// Proportional gain of rotation in place (1/s), so turns end without overshoot at 10 Hz.
    pub rotate_gain_per_s: f64,
    /// Goal checker: `xy_goal_tolerance` 0.10 m (ours, Nav2's 0.25 is loose for a doorway
    /// spot) and `yaw_goal_tolerance` 0.15 rad.
    pub xy_goal_tolerance_m: f64,
    pub yaw_goal_tolerance_rad: f64,
}

impl Default for RppParams {
    fn default() -> Self {
        Self {
            desired_linear_mps: 0.3,
            lookahead_m: 0.6,
            min_radius_m: 0.9,
            min_regulated_mps: 0.1,
            approach_dist_m: 0.6,
            min_approach_mps: 0.05,
            rotate_min_angle_rad: 0.785,
            rotate_max_radps: 1.0,
            rotate_gain_per_s: 2.0,
            xy_goal_tolerance_m: 0.10,
            yaw_goal_tolerance_rad: 0.15,
        }
    }
}

/// What the follower wants this step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FollowerCommand {
    pub v_mps: f64,
    pub w_radps: f64,
    /// Within both goal tolerances: stop.
    pub arrived: bool,
    /// The lookahead point (world, m), for display.
    pub lookahead: [f64; 2],
    /// Rotating in place (large heading error, or at the goal position).
    pub rotating: bool,
}

/// The regulated pure pursuit controller (stateless: all inputs each step).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RegulatedPurePursuit {
    pub params: RppParams,
}

impl RegulatedPurePursuit {
    pub fn new(params: RppParams) -> Self {
        Self { params }
    }

    fn rotate(&self, error_rad: f64) -> f64 {
        let p = &self.params;
        (p.rotate_gain_per_s * error_rad).clamp(-p.rotate_max_radps, p.rotate_max_radps)
    }

    /// The twist for a base at `pose` on `path`, whose projection onto it is at `along_m`;
    /// `goal_heading_rad` is the final heading; `wheel_limit_mps` Stretch's current wheel limit
    /// (`stretch::base_speed_limit_mps`).
    pub fn command(
        &self,
        pose: &BasePose,
        path: &Path,
        along_m: f64,
        goal_heading_rad: f64,
        wheel_limit_mps: f64,
    ) -> FollowerCommand {
        let p = &self.params;
        let goal = path.end();
        let to_goal_m = (goal[0] - pose.x_m).hypot(goal[1] - pose.y_m);
        let remaining_m = (path.length_m() - along_m).max(0.0);
        if to_goal_m <= p.xy_goal_tolerance_m {
            let err = wrap_pi(goal_heading_rad - pose.heading_rad);
            if err.abs() <= p.yaw_goal_tolerance_rad {
                return FollowerCommand {
                    v_mps: 0.0,
                    w_radps: 0.0,
                    arrived: true,
                    lookahead: goal,
                    rotating: false,
                };
            }
            let (v, w) = limit_base_twist(0.0, self.rotate(err), wheel_limit_mps);
            return FollowerCommand {
                v_mps: v,
                w_radps: w,
                arrived: false,
                lookahead: goal,
                rotating: true,
            };
        }
        // The first path point at least a lookahead from the robot, searched from the
        // projection on (the goal when the rest is shorter).
        let mut look = path.point_at(along_m + p.lookahead_m);
        let mut s = along_m + p.lookahead_m;
        while s < path.length_m() {
            let q = path.point_at(s);
            if (q[0] - pose.x_m).hypot(q[1] - pose.y_m) >= p.lookahead_m {
                look = q;
                break;
            }
            s += 0.05;
            look = path.point_at(s);
        }
        let (dxw, dyw) = (look[0] - pose.x_m, look[1] - pose.y_m);
        let (sin, cos) = pose.heading_rad.sin_cos();
        let (x, y) = (cos * dxw + sin * dyw, -sin * dxw + cos * dyw);
        let angle = y.atan2(x);
        if angle.abs() > p.rotate_min_angle_rad {
            let (v, w) = limit_base_twist(0.0, self.rotate(angle), wheel_limit_mps);
            return FollowerCommand {
                v_mps: v,
                w_radps: w,
                arrived: false,
                lookahead: look,
                rotating: true,
            };
        }
        let l2 = x * x + y * y;
        let curvature = if l2 > 1e-9 { 2.0 * y / l2 } else { 0.0 };
        let mut v = p.desired_linear_mps.min(wheel_limit_mps);
        // Curvature regulation.
        let radius = if curvature.abs() > 1e-9 {
            1.0 / curvature.abs()
        } else {
            f64::INFINITY
        };
        if radius < p.min_radius_m {
            v = (v * radius / p.min_radius_m).max(p.min_regulated_mps.min(v));
        }
        // Approach regulation on the path length still to go.
        if remaining_m < p.approach_dist_m {
            v = v.min((v * remaining_m / p.approach_dist_m).max(p.min_approach_mps));
        }
        let (v, w) = limit_base_twist(v, v * curvature, wheel_limit_mps);
        FollowerCommand {
            v_mps: v,
            w_radps: w,
            arrived: false,
            lookahead: look,
            rotating: false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::stretch::{BASE_MAX_MPS, WHEEL_SEPARATION_M};

    fn straight() -> Path {
        Path::new(vec![[0.0, 0.0], [5.0, 0.0]])
    }

    #[test]
    fn full_speed_on_a_straight_path_slower_on_a_curve_capped_per_wheel() {
        let f = RegulatedPurePursuit::default();
        let c = f.command(
            &BasePose::new(0.0, 0.0, 0.0),
            &straight(),
            0.0,
            0.0,
            BASE_MAX_MPS,
        );
        assert!((c.v_mps - 0.3).abs() < 1e-12 && c.w_radps.abs() < 1e-12);
        // Off to the right of the path: turns left, slower, within the wheel limit.
        let c = f.command(
            &BasePose::new(1.0, -0.3, 0.0),
            &straight(),
            1.0,
            0.0,
            BASE_MAX_MPS,
        );
        assert!(c.w_radps > 0.0 && c.v_mps < 0.3 && c.v_mps > 0.0, "{c:?}");
        let wheel = c.v_mps.abs() + c.w_radps.abs() * WHEEL_SEPARATION_M / 2.0;
        assert!(wheel <= BASE_MAX_MPS + 1e-12);
        // The lift-up cap (0.1 m/s per wheel) is respected.
        let c = f.command(&BasePose::new(0.0, 0.0, 0.0), &straight(), 0.0, 0.0, 0.1);
        assert!((c.v_mps - 0.1).abs() < 1e-12);
    }

    #[test]
    fn rotates_in_place_when_facing_away_and_at_the_goal_then_arrives() {
        let f = RegulatedPurePursuit::default();
        let c = f.command(
            &BasePose::new(0.0, 0.0, 3.0),
            &straight(),
            0.0,
            0.0,
            BASE_MAX_MPS,
        );
        assert!(c.rotating && c.v_mps == 0.0 && c.w_radps != 0.0, "{c:?}");
        let c = f.command(
            &BasePose::new(4.95, 0.0, 0.0),
            &straight(),
            4.95,
            1.0,
            BASE_MAX_MPS,
        );
        assert!(c.rotating && c.w_radps > 0.0 && c.v_mps == 0.0, "{c:?}");
        let c = f.command(
            &BasePose::new(4.95, 0.0, 0.95),
            &straight(),
            4.95,
            1.0,
            BASE_MAX_MPS,
        );
        assert!(c.arrived && c.v_mps == 0.0 && c.w_radps == 0.0);
        // Approaching: slower than far away.
        let c = f.command(
            &BasePose::new(4.7, 0.0, 0.0),
            &straight(),
            4.7,
            0.0,
            BASE_MAX_MPS,
        );
        assert!(c.v_mps < 0.3 && c.v_mps >= 0.05, "{c:?}");
    }
}
