//! Room navigation with gated autonomy (paper 001 §5.2): the home is pre-mapped, room goals are
//! recorded, a planner gives a path and a follower velocities (v_nav, ω_nav), and the user's
//! gestures gate them: the robot advances along the path only while the user commands forward,
//! left/right modulate or override the planner's rotation, rest halts at once, reverse backs
//! away. Pure library code: poses, commands and time come in, twists and status go out.
//!
//! The model, in the order data flows:
//!
//! | file | holds | library |
//! |---|---|---|
//! | [`map`] | [`OccupancyGrid`] (5 cm cells) built from the rapier scene with the door open; ROS `map_server` files (`map.pgm` + `map.yaml`) | rapier3d (box queries); our PGM/YAML code |
//! | [`rooms`] | [`RoomGoals`] per home (`rooms.toml`), [`home_map`]: map and rooms from a data dir, built on first use | serde + toml via `config_file` |
//! | [`costmap`] | [`Costmap`]: exact distance transform, inflation by the base's circumscribed radius + margin, decaying penalty | ours |
//! | [`planner`] | [`Planner`]: 8-connected A* on the costmap, then line-of-sight string pulling that keeps A*'s clearance | `pathfinding` (`astar`) |
//! | [`path`] | [`Path`]: polyline, arc length, projection | ours |
//! | [`follower`] | [`RegulatedPurePursuit`]: Nav2 RPP-style lookahead, curvature and approach regulation, rotate to heading, goal tolerance, ≤ 0.3 m/s and Stretch's wheel limit | `robot::stretch::limit_base_twist` |
//! | [`gate`] | [`GatedNavigator`]: the user-gated rules, replanning when off the path, status for the screen | ours |
//!
//! Coordinates: the world (map) frame of `robot::home`: x east, y north, metres; headings
//! counter-clockwise from east; the tracked point is the base's origin (between the wheels).
//! See `docs/autonomy-navigate.md` for parameters and their sources.

pub mod costmap;
pub mod follower;
pub mod gate;
pub mod map;
pub mod path;
pub mod planner;
pub mod rooms;

pub use costmap::{Costmap, InflationParams};
pub use follower::{FollowerCommand, RegulatedPurePursuit, RppParams};
pub use gate::{BaseTwist, GateInput, GateOutput, GateParams, GateRule, GatedNavigator, NavStatus};
pub use map::{MapError, Occupancy, OccupancyGrid};
pub use path::{Path, Projection};
pub use planner::{PlanError, Planner, PlannerParams};
pub use rooms::{
    HomeMap, HomeMapError, PAPER_HOME, RoomGoal, RoomGoals, home_map, home_map_dir, load_or_build,
};

/// The planner for a home's map with the default inflation and settings.
pub fn planner_for(grid: &OccupancyGrid) -> Planner {
    Planner::new(
        Costmap::new(grid, InflationParams::default()),
        PlannerParams::default(),
    )
}
