//! [`GatedNavigator`]: paper 001 §5.2's gated autonomy. The planner's follower proposes
//! (v_nav, ω_nav); the user's base command decides what reaches the robot:
//!
//! | user (v_user, ω_user) | base twist | why |
//! |---|---|---|
//! | v > 0, ω = 0 | (v_nav, ω_nav) | progress along the path only while the user commands forward |
//! | v > 0, ω ≠ 0 | (v_nav, ω_nav + ω_user) | left/right modulate the planner's rotation |
//! | v = 0, ω ≠ 0 | (0, ω_user) | turning alone overrides the planner |
//! | v < 0 | (v_user, ω_user) | reverse backs away from obstacles |
//! | v = 0, ω = 0 | (0, 0) | rest halts at once |
//!
//! Once arrived, or while no path exists, the user's command passes unchanged (plain
//! teleoperation; the status tells the screen why). The robot is replanned from when it is more
//! than [`GateParams::replan_off_path_m`] from the path (e.g. after the user steered away).
//! Pure: inputs (time, pose, user command, wheel limit) → outputs; no robot access.

use std::sync::Arc;

use super::follower::RegulatedPurePursuit;
use super::path::Path;
use super::planner::{PlanError, Planner};
use crate::robot::kinematics::BasePose;
use crate::robot::stretch::limit_base_twist;

/// A base twist: linear m/s (forward +), angular rad/s (counter-clockwise +).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BaseTwist {
    pub v_mps: f64,
    pub w_radps: f64,
}

impl BaseTwist {
    pub const ZERO: BaseTwist = BaseTwist {
        v_mps: 0.0,
        w_radps: 0.0,
    };
    pub fn new(v_mps: f64, w_radps: f64) -> Self {
        Self { v_mps, w_radps }
    }
}

/// Navigation's state, for the screen.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NavStatus {
    Following,
    Arrived,
    /// No path to the goal (see [`GateOutput::error`]); the user's command passes through.
    NoPath,
}

/// Which rule of the table produced the twist.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GateRule {
    /// Forward: the planner's twist.
    Follow,
    /// Forward and turning: the planner's twist plus the user's rotation.
    Modulate,
    /// Turning only: the user's rotation.
    Override,
    /// Reverse: the user's twist.
    Reverse,
    /// Rest: zero.
    Halt,
    /// Arrived or no path: the user's command unchanged.
    PassThrough,
}

/// One step's inputs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GateInput {
    /// Robot time (s): paces replanning retries.
    pub t_s: f64,
    pub pose: BasePose,
    /// The user's base command from their gesture (zero at rest).
    pub user: BaseTwist,
    /// Stretch's wheel limit now (`stretch::base_speed_limit_mps(lift, arm)`).
    pub wheel_limit_mps: f64,
}

/// One step's outputs.
#[derive(Clone, Debug, PartialEq)]
pub struct GateOutput {
    /// The twist to command.
    pub twist: BaseTwist,
    pub rule: GateRule,
    pub status: NavStatus,
    /// The follower's proposal (zero without a path).
    pub nav: BaseTwist,
    /// Path length (m) from the robot's projection to the goal (0 without a path).
    pub remaining_m: f64,
    /// Distance (m) from the robot to the path.
    pub off_path_m: f64,
    /// A new path was planned this step.
    pub replanned: bool,
    /// Why there is no path, when there is none.
    pub error: Option<PlanError>,
}

/// The gate's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GateParams {
    /// Replan when the robot is farther than this (m) from the path.
    pub replan_off_path_m: f64,
    /// After a failed plan, wait this long (s) before trying again.
    pub retry_after_s: f64,
    /// |ω_user| at or below this (rad/s) counts as no turn; |v_user| likewise (m/s).
    pub deadband: f64,
    /// The projection onto the path may move back this far (m) per step (reverse) and
    /// forward this far; keeps it from jumping across a path that doubles back.
    pub back_window_m: f64,
    pub forward_window_m: f64,
}

impl Default for GateParams {
    fn default() -> Self {
        Self {
            replan_off_path_m: 0.5,
            retry_after_s: 1.0,
            deadband: 1e-6,
            back_window_m: 1.0,
            forward_window_m: 1.5,
        }
    }
}

/// User-gated navigation to one goal pose.
#[derive(Clone, Debug)]
pub struct GatedNavigator {
    planner: Arc<Planner>,
    follower: RegulatedPurePursuit,
    params: GateParams,
    goal: BasePose,
    path: Option<Path>,
    along_m: f64,
    arrived: bool,
    last_error: Option<PlanError>,
    last_attempt_s: Option<f64>,
}

impl GatedNavigator {
    /// A navigator to `goal`; it plans on its first step, from the pose it is given then.
    pub fn new(
        planner: Arc<Planner>,
        follower: RegulatedPurePursuit,
        params: GateParams,
        goal: BasePose,
    ) -> Self {
        Self {
            planner,
            follower,
            params,
            goal,
            path: None,
            along_m: 0.0,
            arrived: false,
            last_error: None,
            last_attempt_s: None,
        }
    }

    pub fn goal(&self) -> BasePose {
        self.goal
    }

    /// The current path (world, m), for display.
    pub fn path(&self) -> Option<&Path> {
        self.path.as_ref()
    }

    pub fn arrived(&self) -> bool {
        self.arrived
    }

    fn replan(&mut self, t_s: f64, pose: &BasePose) -> bool {
        self.last_attempt_s = Some(t_s);
        match self
            .planner
            .plan([pose.x_m, pose.y_m], [self.goal.x_m, self.goal.y_m])
        {
            Ok(p) => {
                self.path = Some(p);
                self.along_m = 0.0;
                self.last_error = None;
                true
            }
            Err(e) => {
                self.path = None;
                self.last_error = Some(e);
                false
            }
        }
    }

    /// One control step (see the module's table).
    pub fn step(&mut self, input: &GateInput) -> GateOutput {
        let GateInput {
            t_s,
            pose,
            user,
            wheel_limit_mps,
        } = *input;
        let p = self.params;
        let mut replanned = false;
        let mut off_path_m = 0.0;
        let mut nav = BaseTwist::ZERO;
        let mut remaining_m = 0.0;

        if !self.arrived {
            let retry_due = self
                .last_attempt_s
                .is_none_or(|t0| t_s - t0 >= p.retry_after_s);
            if self.path.is_none() && retry_due {
                replanned = self.replan(t_s, &pose);
            }
            if let Some(path) = &self.path {
                let proj = path.project(
                    [pose.x_m, pose.y_m],
                    self.along_m - p.back_window_m,
                    self.along_m + p.forward_window_m,
                );
                if proj.distance_m > p.replan_off_path_m && !replanned {
                    replanned = self.replan(t_s, &pose);
                } else {
                    self.along_m = proj.along_m;
                    off_path_m = proj.distance_m;
                }
            }
            if let Some(path) = &self.path {
                if replanned {
                    let proj = path.project([pose.x_m, pose.y_m], 0.0, p.forward_window_m);
                    self.along_m = proj.along_m;
                    off_path_m = proj.distance_m;
                }
                let c = self.follower.command(
                    &pose,
                    path,
                    self.along_m,
                    self.goal.heading_rad,
                    wheel_limit_mps,
                );
                if c.arrived {
                    self.arrived = true;
                } else {
                    nav = BaseTwist::new(c.v_mps, c.w_radps);
                    remaining_m = (path.length_m() - self.along_m).max(0.0);
                }
            }
        }

        let status = if self.arrived {
            NavStatus::Arrived
        } else if self.path.is_some() {
            NavStatus::Following
        } else {
            NavStatus::NoPath
        };
        let forward = user.v_mps > p.deadband;
        let reverse = user.v_mps < -p.deadband;
        let turning = user.w_radps.abs() > p.deadband;
        let (rule, twist) = if status != NavStatus::Following {
            (GateRule::PassThrough, user)
        } else if reverse {
            (GateRule::Reverse, user)
        } else if forward && !turning {
            (GateRule::Follow, nav)
        } else if forward {
            let (v, w) = limit_base_twist(nav.v_mps, nav.w_radps + user.w_radps, wheel_limit_mps);
            (GateRule::Modulate, BaseTwist::new(v, w))
        } else if turning {
            (GateRule::Override, BaseTwist::new(0.0, user.w_radps))
        } else {
            (GateRule::Halt, BaseTwist::ZERO)
        };
        GateOutput {
            twist,
            rule,
            status,
            nav,
            remaining_m,
            off_path_m,
            replanned,
            error: self.last_error.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::costmap::{Costmap, InflationParams};
    use super::super::map::OccupancyGrid;
    use super::super::planner::PlannerParams;
    use super::*;
    use crate::robot::stretch::BASE_MAX_MPS;
    use std::sync::OnceLock;

    fn planner() -> Arc<Planner> {
        static P: OnceLock<Arc<Planner>> = OnceLock::new();
        P.get_or_init(|| {
            Arc::new(Planner::new(
                Costmap::new(&OccupancyGrid::paper_home(), InflationParams::default()),
                PlannerParams::default(),
            ))
        })
        .clone()
    }

    fn nav_to_kitchen() -> GatedNavigator {
        GatedNavigator::new(
            planner(),
            RegulatedPurePursuit::default(),
            GateParams::default(),
            BasePose::new(7.8, 3.6, 0.0),
        )
    }

    fn input(t_s: f64, pose: BasePose, v: f64, w: f64) -> GateInput {
        GateInput {
            t_s,
            pose,
            user: BaseTwist::new(v, w),
            wheel_limit_mps: BASE_MAX_MPS,
        }
    }

    /// A pose on the way, slightly off the path so the planner turns.
    const START: BasePose = BasePose {
        x_m: 4.3,
        y_m: 2.45,
        heading_rad: 0.3,
    };

    #[test]
    fn each_rule_of_the_gate() {
        let mut g = nav_to_kitchen();
        let rest = g.step(&input(0.0, START, 0.0, 0.0));
        assert_eq!(rest.status, NavStatus::Following);
        assert!(rest.replanned && g.path().is_some());
        assert_eq!((rest.rule, rest.twist), (GateRule::Halt, BaseTwist::ZERO));
        // The planner has something to say: forward and turning back towards the path.
        assert!(
            rest.nav.v_mps > 0.0 && rest.nav.w_radps < 0.0,
            "{:?}",
            rest.nav
        );

        let fwd = g.step(&input(0.1, START, 0.15, 0.0));
        assert_eq!((fwd.rule, fwd.twist), (GateRule::Follow, fwd.nav));

        let m = g.step(&input(0.2, START, 0.15, 0.5));
        assert_eq!(m.rule, GateRule::Modulate);
        let (v, w) = limit_base_twist(m.nav.v_mps, m.nav.w_radps + 0.5, BASE_MAX_MPS);
        assert_eq!(m.twist, BaseTwist::new(v, w));
        assert!(m.twist.w_radps > fwd.twist.w_radps);

        let o = g.step(&input(0.3, START, 0.0, -0.4));
        assert_eq!(
            (o.rule, o.twist),
            (GateRule::Override, BaseTwist::new(0.0, -0.4))
        );

        let r = g.step(&input(0.4, START, -0.1, 0.2));
        assert_eq!(
            (r.rule, r.twist),
            (GateRule::Reverse, BaseTwist::new(-0.1, 0.2))
        );

        let h = g.step(&input(0.5, START, 0.0, 0.0));
        assert_eq!((h.rule, h.twist), (GateRule::Halt, BaseTwist::ZERO));
        assert!(
            h.remaining_m > 3.0 && h.remaining_m < 5.0,
            "{}",
            h.remaining_m
        );
    }

    #[test]
    fn replans_when_steered_off_the_path_and_passes_through_after_arrival() {
        let mut g = nav_to_kitchen();
        g.step(&input(0.0, START, 0.15, 0.0));
        let first = g.path().unwrap().clone();
        // The user took the robot 0.8 m north of the path.
        let away = BasePose::new(4.3, 3.3, 0.0);
        let out = g.step(&input(0.1, away, 0.15, 0.0));
        assert!(out.replanned && out.status == NavStatus::Following);
        assert_ne!(g.path().unwrap(), &first);
        assert_eq!(g.path().unwrap().points[0], [4.3, 3.3]);
        // At the goal: arrived, and the user's command passes unchanged from then on.
        let out = g.step(&input(0.2, BasePose::new(7.78, 3.6, 0.05), 0.15, 0.0));
        assert_eq!(out.status, NavStatus::Arrived);
        assert_eq!(
            (out.rule, out.twist),
            (GateRule::PassThrough, BaseTwist::new(0.15, 0.0))
        );
        let out = g.step(&input(0.3, BasePose::new(7.9, 3.6, 0.05), 0.0, 0.7));
        assert_eq!(out.twist, BaseTwist::new(0.0, 0.7));
    }

    #[test]
    fn without_a_path_the_user_drives_and_planning_retries_once_a_second() {
        let mut g = GatedNavigator::new(
            planner(),
            RegulatedPurePursuit::default(),
            GateParams::default(),
            BasePose::new(8.5, 2.4, 0.0), // on the kitchen table
        );
        let out = g.step(&input(0.0, START, 0.1, 0.0));
        assert_eq!(out.status, NavStatus::NoPath);
        assert!(out.error.is_some());
        assert_eq!(
            (out.rule, out.twist),
            (GateRule::PassThrough, BaseTwist::new(0.1, 0.0))
        );
        assert!(!g.step(&input(0.5, START, 0.1, 0.0)).replanned);
        let again = g.step(&input(1.0, START, 0.1, 0.0));
        assert!(again.error.is_some() && again.status == NavStatus::NoPath);
    }
}
