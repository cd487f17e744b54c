//! `myoteleop bench`: training throughput and single-window inference latency of the gesture
//! CNN on random data (compare with `benches/pytorch_cnn.py`).

use clap::{Args, Subcommand};

use super::args::OutputFormat;

use crate::learn::cnn::bench::{BATCH, infer_latency, train_throughput};

/// Which measurement.
#[derive(Debug, Clone, Subcommand)]
pub enum BenchCommand {
    /// Training throughput: batches of 64 random windows, Adam, after one warm-up batch.
    Train(TrainArgs),
    /// Latency of one window's eval-mode prediction (batch 1).
    Infer(InferArgs),
    /// Live decoder latency: a window's last sample to its robot command, both arms, one core.
    Decoder(DecoderArgs),
    /// Mode-switch SVM (libsvm-rs, C = 1, γ = 10): fit on noisy 2-D points, one prediction's
    /// latency, peak memory (compare with benches/modeswitch_sklearn.py).
    Modeswitch(ModeswitchArgs),
}

/// Options of `bench modeswitch`.
#[derive(Debug, Clone, Args)]
pub struct ModeswitchArgs {
    /// Training points.
    #[arg(long, default_value_t = 20_000)]
    pub points: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Write train.csv, test.csv and rust_test_labels.csv here (for the scikit-learn peer).
    #[arg(long, value_name = "DIR")]
    pub save_data: Option<std::path::PathBuf>,
    #[arg(long, value_enum, default_value_t = OutputFormat::Table)]
    pub format: OutputFormat,
}

/// Options of `bench decoder`.
#[derive(Debug, Clone, Args)]
pub struct DecoderArgs {
    /// Strides timed (40 ms of stream each).
    #[arg(long, default_value_t = 2000, value_parser = at_least_one)]
    pub strides: usize,
    #[arg(long, value_enum, default_value_t = OutputFormat::Table)]
    pub format: OutputFormat,
}

/// A count of at least one: zero strides, windows or predictions time nothing.
fn at_least_one(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(0) => Err("must be at least 1 (zero times nothing)".into()),
        Ok(n) => Ok(n),
        Err(_) => Err("must be a whole number of at least 1".into()),
    }
}

/// Options of `bench train`.
#[derive(Debug, Clone, Args)]
pub struct TrainArgs {
    /// Windows to train on (rounded up to whole batches of 64).
    #[arg(long, default_value_t = 4096, value_parser = at_least_one)]
    pub windows: usize,
    /// Cores the batch is split across (1 or 2).
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u8).range(1..=2))]
    pub threads: u8,
    /// Seed of the random data and the model.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[arg(long, value_enum, default_value_t = OutputFormat::Table)]
    pub format: OutputFormat,
}

/// Options of `bench infer`.
#[derive(Debug, Clone, Args)]
pub struct InferArgs {
    /// Predictions timed.
    #[arg(long, default_value_t = 2000, value_parser = at_least_one)]
    pub iterations: usize,
    #[arg(long, value_enum, default_value_t = OutputFormat::Table)]
    pub format: OutputFormat,
}

/// Runs a `bench` subcommand.
pub fn run(c: &BenchCommand) -> anyhow::Result<()> {
    match c {
        BenchCommand::Train(a) => {
            let r = train_throughput(a.windows, a.threads as usize, a.seed);
            match a.format {
                OutputFormat::Json => println!("{}", serde_json::to_string(&r)?),
                OutputFormat::Table => {
                    println!("CNN training, batch {BATCH}, Adam, {} thread(s)", r.threads);
                    println!("  windows        {}", r.windows);
                    println!("  samples/s      {:.0}", r.samples_per_s);
                    println!("  median batch   {:.1} ms", r.median_batch_ms);
                    if let Some(c) = r.samples_per_cpu_s {
                        println!("  samples/CPU-s  {c:.0}");
                    }
                }
            }
        }
        BenchCommand::Infer(a) => {
            let r = infer_latency(a.iterations);
            match a.format {
                OutputFormat::Json => println!("{}", serde_json::to_string(&r)?),
                OutputFormat::Table => {
                    println!(
                        "CNN inference, one window, eval mode ({} calls)",
                        r.iterations
                    );
                    println!("  median   {:.0} µs", r.median_us);
                    println!("  p99      {:.0} µs", r.p99_us);
                    println!("  mean     {:.0} µs", r.mean_us);
                }
            }
        }
        BenchCommand::Decoder(a) => {
            let r = crate::live::bench::decoder_latency(a.strides)?;
            match a.format {
                OutputFormat::Json => println!("{}", serde_json::to_string(&r)?),
                OutputFormat::Table => {
                    println!(
                        "live decoder, window's last sample → robot command, both arms, one core ({} strides, {} commands)",
                        r.strides, r.commands
                    );
                    println!("  median   {:.0} µs", r.median_us);
                    println!("  p99      {:.0} µs", r.p99_us);
                    println!("  max      {:.0} µs", r.max_us);
                }
            }
        }
        BenchCommand::Modeswitch(a) => {
            let r =
                crate::autonomy::modeswitch::bench::run(a.points, a.seed, a.save_data.as_deref())?;
            match a.format {
                OutputFormat::Json => println!("{}", serde_json::to_string(&r)?),
                OutputFormat::Table => {
                    println!(
                        "mode-switch SVM (libsvm-rs RBF C-SVC, C = 1, γ = 10), {} noisy 2-D points, seed {}",
                        r.points, r.seed
                    );
                    println!("  fit               {:.2} s", r.fit_s);
                    println!("  support vectors   {}", r.support_vectors);
                    println!(
                        "  test accuracy     {:.2}% ({} points)",
                        100.0 * r.test_accuracy,
                        r.test_points
                    );
                    println!(
                        "  predict (ours)    median {:.2} µs, p99 {:.2} µs",
                        r.predict_median_us, r.predict_p99_us
                    );
                    println!(
                        "  predict (libsvm)  median {:.2} µs",
                        r.libsvm_predict_median_us
                    );
                    if let Some(m) = r.peak_rss_mb {
                        println!("  peak RSS          {m:.0} MB");
                    }
                }
            }
        }
    }
    Ok(())
}
