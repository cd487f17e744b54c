//! Object alignment benchmarks: the alignment IK (target ≤ 1 ms), one detection on a head view
//! (the render measured separately), and one blend step of the assist.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use myoteleop::autonomy::align::{AlignParams, Aligner, DetectorParams, align_config, detect};
use myoteleop::control::MotionSpeeds;
use myoteleop::robot::camera::CameraId;
use myoteleop::robot::kinematics;
use myoteleop::robot::{JointCommand, ObjectId, Robot, SimRobot};

#[path = "../tests/common/cup_fixtures.rs"]
mod cup_fixtures;
use cup_fixtures::beside_the_cup;

/// The drink-from-cup scene with the robot at the plan's grasp spot, turned 0.3 rad away.
fn scene() -> SimRobot {
    beside_the_cup(1, -0.3, 0.1).0.start().unwrap()
}

fn align(c: &mut Criterion) {
    let sim = scene();
    let state = sim.state();
    let cup = sim.object_pose(ObjectId::Cup).unwrap().translation.vector;
    c.bench_function("align/ik (heading + lift)", |b| {
        b.iter(|| {
            align_config(
                black_box(&state.base),
                black_box(&state.joints),
                black_box(cup),
            )
        })
    });

    let pose = kinematics::forward(&state.base, &state.joints).head_camera;
    for (w, h) in [(80, 40), (160, 96)] {
        c.bench_function(&format!("align/render head {w}x{h}"), |b| {
            b.iter(|| sim.render_depth(CameraId::Head, w, h).unwrap())
        });
        let img = sim.render_depth(CameraId::Head, w, h).unwrap();
        let params = DetectorParams::default();
        let mut seed = 0;
        c.bench_function(
            &format!("align/detect on head {w}x{h} (render excluded)"),
            |b| {
                b.iter(|| {
                    seed += 1;
                    detect(black_box(&img), &pose, "cup with straw", seed, &params).unwrap()
                })
            },
        );
    }

    let aligner = Aligner::new("cup", cup, 0.9, &state, AlignParams::default()).unwrap();
    let speeds = MotionSpeeds::default();
    let rest = JointCommand::new(0.1);
    c.bench_function("align/blend step (assist + blend)", |b| {
        b.iter(|| {
            aligner
                .command(black_box(&rest), black_box(&state), &speeds)
                .unwrap()
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    targets = align
}
criterion_main!(benches);
