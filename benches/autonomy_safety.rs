//! The always-on safety of the shared autonomy, per control tick (25 Hz): the LiDAR collision
//! monitor limiting a twist against a scan (360 rays), the manipulator guard limiting a
//! command with the lift and arm moving over a table, and the laser scan itself (≤ 1 ms).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use myoteleop::autonomy::collision::{CollisionMonitor, MonitorConfig, ReachConfig, ReachGuard};
use myoteleop::robot::kinematics::{BasePose, JointState};
use myoteleop::robot::{Dof, JointCommand, Robot, SimConfig, SimRobot};

fn beside_the_table() -> SimRobot {
    SimRobot::with_config(&SimConfig {
        base: BasePose::new(3.0, 3.25, 0.0),
        joints: JointState {
            lift_m: 0.8,
            arm_m: 0.3,
            wrist_yaw_rad: std::f64::consts::FRAC_PI_2,
            wrist_pitch_rad: 0.0,
            wrist_roll_rad: 0.0,
            ..JointState::default()
        },
        ..SimConfig::default()
    })
    .unwrap()
}

fn safety(c: &mut Criterion) {
    let sim = beside_the_table();
    let st = sim.state();
    c.bench_function("autonomy/lidar scan, 360 rays", |b| {
        b.iter(|| black_box(sim.lidar()))
    });
    let mut m = CollisionMonitor::new(MonitorConfig::default());
    m.update_scan(&sim.lidar(), 0.0);
    c.bench_function("autonomy/collision monitor limit (forward + turn)", |b| {
        b.iter(|| black_box(m.limit(0.05, &st.base, black_box(0.15), 0.2)))
    });
    let g = ReachGuard::new(ReachConfig::default());
    let cmd = JointCommand::new(1.0)
        .with(Dof::Lift, -0.08)
        .with(Dof::Arm, 0.08);
    c.bench_function("autonomy/manipulator guard limit (lift + arm)", |b| {
        b.iter(|| black_box(g.limit(&st.base, &st.joints, black_box(&cmd))))
    });
}

criterion_group!(benches, safety);
criterion_main!(benches);
