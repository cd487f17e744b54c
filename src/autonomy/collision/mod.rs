//! The LiDAR collision monitor, always on (paper 001 §5.3), in the manner of Nav2's
//! `collision_monitor`: the base laser's points, in the base frame at the current pose, against
//! zones around the footprint in the direction of travel.
//!
//! - **Stop zone**: any point within [`MonitorConfig::stop_margin_m`] ahead of the footprint's
//!   leading edge (behind its trailing edge when reversing), or inside the footprint → the
//!   base's linear speed is zero. The robot's own deceleration limits make the stop smooth.
//! - **Slow-down zone**: within [`MonitorConfig::slowdown_margin_m`] → the twist is scaled by
//!   [`MonitorConfig::slowdown_ratio`] (Nav2's `slowdown_ratio`).
//! - **Approach** (time to collision): the footprint is moved along the commanded twist's arc in
//!   [`MonitorConfig::simulation_step_s`] steps; if a point enters it after t < T =
//!   [`MonitorConfig::time_before_collision_s`] (2 s), the twist is scaled by t / T, so the
//!   robot always keeps T seconds from contact and creeps to a halt (Nav2's `approach` action).
//! - **Pushing** (the door, which the paper's user pushes open with the base): for such a task
//!   the base may creep forward into contact at [`MonitorConfig::push_creep_mps`] (0.04 m/s).
//! - **On doubt, stop**: no scan yet, or a scan older than [`MonitorConfig::max_scan_age_s`]
//!   (Nav2's `source_timeout`), and the base may not move.
//!
//! The strictest of the three wins. Rotation in place is checked by the approach test only
//! (the zones concern forward and backward motion, as in the paper).
//!
//! The laser sees one plane (0.19 m high); the furniture of the simulated home reaches the
//! floor, so the plane sees it. The manipulator above the plane is not covered; its contacts
//! are the robot's own guarded stop (`robot::sim`).

mod monitor;
mod reach;

pub use monitor::{CollisionMonitor, MonitorConfig, Verdict, Zone};
pub use reach::{ReachConfig, ReachGuard};
