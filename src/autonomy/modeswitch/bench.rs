//! `myoteleop bench modeswitch`: fit time, support vectors and one prediction's latency of the
//! mode classifier on seeded synthetic points ([`synthetic_points`]); the peer is
//! `benches/modeswitch_sklearn.py` (scikit-learn's SVC, i.e. LIBSVM) on the same files.

use std::io::Write;
use std::path::Path;
use std::time::Instant;

use serde::Serialize;

use super::demo::ModeClass;
use super::svm::{ModeSwitchModel, ModelError, SvmParams, synthetic_points};

/// Test points predicted after the fit (their labels are written for the peer to compare).
pub const TEST_POINTS: usize = 5000;

/// One run's figures.
#[derive(Debug, Clone, Serialize)]
pub struct BenchResult {
    pub points: usize,
    pub seed: u64,
    pub fit_s: f64,
    pub support_vectors: usize,
    pub test_points: usize,
    pub test_accuracy: f64,
    /// One prediction through our flat decision function.
    pub predict_median_us: f64,
    pub predict_p99_us: f64,
    /// One prediction through `libsvm_rs::predict` (for comparison).
    pub libsvm_predict_median_us: f64,
    /// Peak resident memory of this process (Linux `VmHWM`), MB.
    pub peak_rss_mb: Option<f64>,
}

fn percentile(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    let i = ((v.len() as f64 - 1.0) * p).round() as usize;
    v[i.min(v.len() - 1)]
}

fn write_csv(path: &Path, x: &[[f64; 2]], y: &[ModeClass]) -> std::io::Result<()> {
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(w, "distance,alignment,mode")?;
    for (v, c) in x.iter().zip(y) {
        writeln!(w, "{:?},{:?},{}", v[0], v[1], c.label())?;
    }
    w.flush()
}

/// Fits on `points` synthetic points and times predictions of [`TEST_POINTS`] fresh ones.
/// With `save_dir`, writes `train.csv`, `test.csv` and `rust_test_labels.csv` there.
pub fn run(points: usize, seed: u64, save_dir: Option<&Path>) -> Result<BenchResult, ModelError> {
    let (x, y) = synthetic_points(points, seed);
    let (tx, ty) = synthetic_points(TEST_POINTS, seed.wrapping_add(1));
    let t = Instant::now();
    let m = ModeSwitchModel::fit_points(&x, &y, SvmParams::default())?;
    let fit_s = t.elapsed().as_secs_f64();
    let mut ours = Vec::with_capacity(tx.len());
    let mut labels = Vec::with_capacity(tx.len());
    for v in &tx {
        let t = Instant::now();
        let c = std::hint::black_box(m.predict(std::hint::black_box(*v)));
        ours.push(t.elapsed().as_secs_f64() * 1e6);
        labels.push(c);
    }
    let mut theirs: Vec<f64> = tx
        .iter()
        .take(1000)
        .map(|v| {
            let t = Instant::now();
            std::hint::black_box(m.predict_libsvm(std::hint::black_box(*v)));
            t.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    if let Some(dir) = save_dir {
        let io = |e: std::io::Error| ModelError::File {
            path: dir.display().to_string(),
            message: e.to_string(),
        };
        std::fs::create_dir_all(dir).map_err(io)?;
        write_csv(&dir.join("train.csv"), &x, &y).map_err(io)?;
        write_csv(&dir.join("test.csv"), &tx, &ty).map_err(io)?;
        let mut w = std::fs::File::create(dir.join("rust_test_labels.csv")).map_err(io)?;
        let text: String = std::iter::once("mode\n".to_string())
            .chain(labels.iter().map(|c| format!("{}\n", c.label())))
            .collect();
        w.write_all(text.as_bytes()).map_err(io)?;
    }
    Ok(BenchResult {
        points,
        seed,
        fit_s,
        support_vectors: m.support_vectors(),
        test_points: tx.len(),
        test_accuracy: m.accuracy(&tx, &ty),
        predict_median_us: percentile(&mut ours.clone(), 0.5),
        predict_p99_us: percentile(&mut ours, 0.99),
        libsvm_predict_median_us: percentile(&mut theirs, 0.5),
        peak_rss_mb: peak_rss_mb(),
    })
}

/// Peak resident set size of this process (MB), from `/proc/self/status` on Linux.
pub fn peak_rss_mb() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}
