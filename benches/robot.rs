//! Robot benchmarks: one physics step of the home, a depth camera view at 80×40, a lidar scan,
//! and the headless real-time factor of a whole scripted task.

use std::time::Instant;

use criterion::{Criterion, criterion_group, criterion_main};
use myoteleop::robot::camera::CameraId;
use myoteleop::robot::tasks::{Task, TaskId, follow_plan};
use myoteleop::robot::{Dof, JointCommand, Robot, SimRobot};

fn moving_sim() -> SimRobot {
    let mut s = SimRobot::new(1);
    // Turning in place and lifting: links move every step, contact checks run.
    s.command(
        &JointCommand::new(1e9)
            .with(Dof::BaseAngular, 0.3)
            .with(Dof::Lift, 0.02)
            .with(Dof::Arm, 0.01),
    )
    .unwrap();
    s
}

fn physics_step(c: &mut Criterion) {
    let mut s = moving_sim();
    let mut t = 0.0;
    c.bench_function("robot/step (home, robot moving, 100 Hz)", |b| {
        b.iter(|| {
            t += 0.01;
            s.advance_to(t).unwrap();
        })
    });
    let mut idle = SimRobot::new(1);
    let mut t = 0.0;
    c.bench_function("robot/step (home, robot idle)", |b| {
        b.iter(|| {
            t += 0.01;
            idle.advance_to(t).unwrap();
        })
    });
}

fn cameras(c: &mut Criterion) {
    let task = Task::new(TaskId::DrinkFromCup, 1);
    let s = task.start().unwrap();
    c.bench_function("robot/head camera 80x40", |b| {
        b.iter(|| s.render_depth(CameraId::Head, 80, 40).unwrap())
    });
    c.bench_function("robot/wrist camera 80x40", |b| {
        b.iter(|| s.render_depth(CameraId::Wrist, 80, 40).unwrap())
    });
    c.bench_function("robot/lidar 360 rays", |b| b.iter(|| s.lidar()));
}

fn real_time_factor(c: &mut Criterion) {
    // Printed once, not a criterion measurement: robot seconds per wall second for the
    // drink-from-cup plan (driving, grasping, reaching).
    let task = Task::new(TaskId::DrinkFromCup, 1);
    let mut s = task.start().unwrap();
    let plan = task.plan(&s);
    let start = Instant::now();
    let out = follow_plan(&mut s, plan, 120.0, |sim| task.is_complete(sim));
    let wall = start.elapsed().as_secs_f64();
    println!(
        "robot/real-time factor (drink-from-cup, {:.1} s robot time, completed {}): {:.0}x",
        out.time_s,
        out.completed,
        out.time_s / wall
    );
    let _ = c;
}

criterion_group!(benches, physics_step, cameras, real_time_factor);
criterion_main!(benches);
