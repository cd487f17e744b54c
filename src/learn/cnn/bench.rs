//! Throughput and latency measurements of the CNN, for `myoteleop bench` (pure computation on
//! random data: no output, no progress).

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

use super::{AdamConfig, Cnn, INPUT_LEN, Trainer};

/// Windows per training batch, as in the paper's training and PyTorch's benchmark.
pub const BATCH: usize = 64;
/// Classes of the benchmark model.
pub const BENCH_CLASSES: usize = 10;

/// Training throughput.
#[derive(Clone, Debug, serde::Serialize)]
pub struct TrainBench {
    pub samples_per_s: f64,
    /// Windows trained on (whole batches, excluding the warm-up batch).
    pub windows: usize,
    pub batches: usize,
    pub threads: usize,
    pub seconds: f64,
    /// Median wall time of one batch, ms.
    pub median_batch_ms: f64,
    /// CPU time of the whole process (all threads) during the timed batches, where the OS
    /// reports it (Linux): unlike wall time, barely affected by other jobs on the machine.
    pub cpu_seconds: Option<f64>,
    /// `windows / cpu_seconds`: throughput per busy core-second.
    pub samples_per_cpu_s: Option<f64>,
}

/// User + system CPU time of this process so far (Linux `/proc/self/stat`, in the kernel's
/// fixed USER_HZ of 100 ticks per second).
fn process_cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let rest = &stat[stat.rfind(')')? + 2..];
    let mut f = rest.split_whitespace().skip(11);
    let utime: f64 = f.next()?.parse().ok()?;
    let stime: f64 = f.next()?.parse().ok()?;
    Some((utime + stime) / 100.0)
}

/// Inference latency of one window (eval mode, batch 1).
#[derive(Clone, Debug, serde::Serialize)]
pub struct InferBench {
    pub median_us: f64,
    pub p99_us: f64,
    pub mean_us: f64,
    pub iterations: usize,
}

fn random_windows(rng: &mut Xoshiro256PlusPlus, n: usize) -> (Vec<f32>, Vec<u32>) {
    let xs = (0..n * INPUT_LEN)
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    let ys = (0..n)
        .map(|_| rng.random_range(0..BENCH_CLASSES as u32))
        .collect();
    (xs, ys)
}

/// Percentile `q` (0–1) of sorted values, nearest rank.
/// The `q` quantile of sorted values, nearest rank (NaN for none).
pub fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len()) - 1;
    sorted[i]
}

/// Trains on `windows` random windows (rounded up to whole batches of [`BATCH`]) with Adam on
/// `threads` cores, after one untimed warm-up batch.
pub fn train_throughput(windows: usize, threads: usize, seed: u64) -> TrainBench {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let batches = windows.div_ceil(BATCH).max(1);
    let (xs, ys) = random_windows(&mut rng, BATCH * (batches + 1));
    let mut trainer = Trainer::new(
        Cnn::new(BENCH_CLASSES, seed),
        AdamConfig::default(),
        threads,
    );
    let batch = |i: usize| {
        (
            &xs[i * BATCH * INPUT_LEN..(i + 1) * BATCH * INPUT_LEN],
            &ys[i * BATCH..(i + 1) * BATCH],
        )
    };
    let (x0, y0) = batch(0);
    trainer.train_batch(x0, y0);
    let mut times = Vec::with_capacity(batches);
    let cpu0 = process_cpu_seconds();
    let t0 = Instant::now();
    for i in 1..=batches {
        let (x, y) = batch(i);
        let t = Instant::now();
        std::hint::black_box(trainer.train_batch(x, y));
        times.push(t.elapsed().as_secs_f64());
    }
    let seconds = t0.elapsed().as_secs_f64();
    let cpu_seconds = cpu0.zip(process_cpu_seconds()).map(|(a, b)| b - a);
    times.sort_by(f64::total_cmp);
    TrainBench {
        samples_per_s: (batches * BATCH) as f64 / seconds,
        windows: batches * BATCH,
        batches,
        threads: threads.clamp(1, 2),
        seconds,
        median_batch_ms: percentile(&times, 0.5) * 1e3,
        cpu_seconds,
        samples_per_cpu_s: cpu_seconds.map(|c| (batches * BATCH) as f64 / c),
    }
}

/// Latency of [`Cnn::predict_proba`] on one window, over `iterations` calls after a warm-up.
pub fn infer_latency(iterations: usize) -> InferBench {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    let model = Cnn::new(BENCH_CLASSES, 1);
    let (xs, _) = random_windows(&mut rng, 16);
    let mut out = vec![0.0f32; BENCH_CLASSES];
    for w in xs.chunks(INPUT_LEN) {
        model.predict_proba(w, &mut out);
    }
    let iterations = iterations.max(1);
    let mut times = Vec::with_capacity(iterations);
    for i in 0..iterations {
        let w = &xs[(i % 16) * INPUT_LEN..(i % 16 + 1) * INPUT_LEN];
        let t = Instant::now();
        model.predict_proba(std::hint::black_box(w), &mut out);
        std::hint::black_box(&out);
        times.push(t.elapsed().as_secs_f64() * 1e6);
    }
    let mean_us = times.iter().sum::<f64>() / times.len() as f64;
    times.sort_by(f64::total_cmp);
    InferBench {
        median_us: percentile(&times, 0.5),
        p99_us: percentile(&times, 0.99),
        mean_us,
        iterations,
    }
}
