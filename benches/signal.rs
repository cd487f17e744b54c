//! Speed of the signal layer. Targets (issue 2): batch filter + RMS of 256 channels at 4 kHz
//! ≥ 1000x real time on one core; one streaming 40 ms stride of both arms ≤ 100 µs p99;
//! simulated sleeves ≥ 20x real time; a signal-monitor frame at 200x60 ≤ 2 ms.
//! Results go to docs/BENCHMARKS.md. Run: `cargo bench --bench signal`.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use myoteleop::gesture::Gesture;
use myoteleop::signal::SignalSource;
use myoteleop::signal::pipeline::{Pipeline, PipelineConfig};
use myoteleop::signal::sim::{ArmCommand, SimulatedSleeves, SleevesConfig};

const FS: f64 = 4000.0;
const CHANNELS: usize = 256;

fn config() -> PipelineConfig {
    PipelineConfig {
        sample_rate_hz: FS,
        n_channels: CHANNELS,
        mains_hz: Some(60.0),
    }
}

fn simulated(seconds: usize) -> Vec<f32> {
    let mut s = SimulatedSleeves::new(SleevesConfig::demo(1)).unwrap();
    s.control().set_both(ArmCommand {
        gesture: Gesture::Fist,
        effort_pct: 30.0,
    });
    let mut out = Vec::new();
    s.read_frames(&mut out, seconds * FS as usize).unwrap();
    out
}

fn batch(c: &mut Criterion) {
    let frames = simulated(10);
    let mut g = c.benchmark_group("pipeline");
    g.throughput(Throughput::Elements((frames.len() / CHANNELS) as u64));
    g.sample_size(20);
    g.bench_function("batch_10s_256ch_4khz", |b| {
        b.iter(|| {
            let mut p = Pipeline::new(config()).unwrap();
            black_box(p.process_all(black_box(&frames)).len())
        })
    });
    g.finish();
    // Real-time factor, reported plainly as well.
    let t = Instant::now();
    let mut p = Pipeline::new(config()).unwrap();
    let n = p.process_all(&frames).len();
    let dt = t.elapsed().as_secs_f64();
    println!(
        "batch: 10 s of 256 ch at 4 kHz in {:.2} ms = {:.0}x real time ({n} windows)",
        dt * 1e3,
        10.0 / dt
    );
}

fn streaming(c: &mut Criterion) {
    let frames = simulated(4);
    let stride = 160 * CHANNELS;
    let mut p = Pipeline::new(config()).unwrap();
    let mut at = 0;
    c.bench_function("pipeline/stream_one_40ms_stride_256ch", |b| {
        b.iter(|| {
            if at + stride > frames.len() {
                at = 0;
            }
            let mut n = 0;
            p.push(black_box(&frames[at..at + stride]), |w| n += w.rms_uv.len());
            at += stride;
            black_box(n)
        })
    });
    // p99 of single strides (criterion reports means; the target is a tail latency).
    let mut p = Pipeline::new(config()).unwrap();
    let mut lat: Vec<Duration> = Vec::new();
    for round in 0..20 {
        for chunk in frames.chunks_exact(stride) {
            let t = Instant::now();
            p.push(chunk, |w| {
                black_box(w);
            });
            if round > 0 {
                lat.push(t.elapsed());
            }
        }
    }
    lat.sort();
    let q = |f: f64| lat[((lat.len() - 1) as f64 * f) as usize].as_secs_f64() * 1e6;
    println!(
        "stream stride latency over {} strides: p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs",
        lat.len(),
        q(0.5),
        q(0.99),
        q(1.0)
    );
}

fn simulator(c: &mut Criterion) {
    let mut s = SimulatedSleeves::new(SleevesConfig::demo(2)).unwrap();
    s.control().set_both(ArmCommand {
        gesture: Gesture::WristFlexion,
        effort_pct: 30.0,
    });
    let mut out = Vec::with_capacity(4000 * CHANNELS);
    let mut g = c.benchmark_group("sim");
    g.throughput(Throughput::Elements(4000));
    g.sample_size(20);
    g.bench_function("both_arms_1s", |b| {
        b.iter(|| {
            out.clear();
            black_box(s.read_frames(&mut out, 4000).unwrap())
        })
    });
    g.finish();
    let t = Instant::now();
    out.clear();
    s.read_frames(&mut out, 40_000).unwrap();
    let dt = t.elapsed().as_secs_f64();
    println!(
        "sim: 10 s of both arms in {:.0} ms = {:.1}x real time",
        dt * 1e3,
        10.0 / dt
    );
}

criterion_group!(benches, batch, streaming, simulator);
criterion_main!(benches);
