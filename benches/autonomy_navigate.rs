//! Navigation benchmarks: planning across the home (bedroom → kitchen: A* on the inflated
//! 202 × 102 grid plus smoothing; target ≤ 50 ms), building the costmap, and one gated
//! follower step.

use std::sync::Arc;

use criterion::{Criterion, criterion_group, criterion_main};
use myoteleop::autonomy::navigate::{
    BaseTwist, Costmap, GateInput, GateParams, GatedNavigator, InflationParams, OccupancyGrid,
    RegulatedPurePursuit, RoomGoals, planner_for,
};
use myoteleop::robot::BasePose;

fn navigate(c: &mut Criterion) {
    let grid = OccupancyGrid::paper_home();
    let planner = Arc::new(planner_for(&grid));
    let rooms = RoomGoals::paper_home();
    let kitchen = rooms.get("kitchen").expect("kitchen").pose();
    // The Energy Drink Kitchen start in the bedroom.
    let start = [4.3, 2.45];
    c.bench_function("navigate/plan bedroom → kitchen", |b| {
        b.iter(|| planner.plan(start, [kitchen.x_m, kitchen.y_m]).unwrap())
    });
    let bed = rooms.get("bedroom-user").expect("bedroom-user").pose();
    c.bench_function("navigate/plan bedroom-user → kitchen-table", |b| {
        let table = rooms.get("kitchen-table").expect("table").pose();
        b.iter(|| {
            planner
                .plan([bed.x_m, bed.y_m], [table.x_m, table.y_m])
                .unwrap()
        })
    });
    c.bench_function("navigate/costmap (inflate 202 × 102)", |b| {
        b.iter(|| Costmap::new(&grid, InflationParams::default()))
    });
    let mut nav = GatedNavigator::new(
        planner.clone(),
        RegulatedPurePursuit::default(),
        GateParams::default(),
        kitchen,
    );
    let input = GateInput {
        t_s: 0.0,
        pose: BasePose::new(5.6, 2.6, 0.5),
        user: BaseTwist::new(0.15, 0.0),
        wheel_limit_mps: 0.3,
    };
    nav.step(&input);
    c.bench_function("navigate/gated follower step", |b| {
        b.iter(|| nav.step(&input))
    });
}

fn map_build(c: &mut Criterion) {
    let mut g = c.benchmark_group("navigate/map");
    g.sample_size(10);
    g.bench_function("build from the simulation", |b| {
        b.iter(OccupancyGrid::paper_home)
    });
    g.finish();
}

criterion_group!(benches, navigate, map_build);
criterion_main!(benches);
