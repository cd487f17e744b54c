//! `myoteleop train`: the day's per-arm CNNs, trained on a background thread with progress on
//! stderr, stored with their metrics, printed as accuracy and confusion matrices.

use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use chrono::NaiveDate;
use clap::{Args, ValueEnum};

use super::args::{ArmArg, OutputFormat};
use serde_json::json;

use crate::learn::dataset::is_training_session;
use crate::learn::job::{ArmReport, DayReport, JobEvent, TrainRequest, TrainingJob};
use crate::learn::training::{TrainConfig, TrainEvent};
use crate::paths::DataPaths;
use crate::store::{Store, TrainingScope};

/// Which days train the model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ScopeArg {
    /// The day's own sessions (the paper's choice).
    Today,
    /// The day plus every earlier day.
    Cumulative,
    /// Both, each stored and evaluated on the same held-out windows; the today model is
    /// the one activated.
    Both,
}

/// Options of `train`.
#[derive(Debug, Clone, Args)]
pub struct TrainArgs {
    #[arg(long)]
    pub user: String,
    /// The day to train for, YYYY-MM-DD (default: the latest day with collection data).
    #[arg(long, value_parser = super::parse_date, value_name = "YYYY-MM-DD")]
    pub day: Option<NaiveDate>,
    /// Train one arm only (default: every arm in use).
    #[arg(long, value_enum)]
    pub arm: Option<ArmArg>,
    #[arg(long, value_enum, default_value = "today")]
    pub scope: ScopeArg,
    /// Epochs (the paper trains 3 and keeps the one with the lowest validation loss).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=100))]
    pub epochs: u32,
    /// Seeds initialisation, split and batch order.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Cores for training (1 or 2).
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u8).range(1..=2))]
    pub threads: u8,
    /// Store the new models without making them active (the previous ones keep decoding).
    #[arg(long)]
    pub keep_previous: bool,
    /// Start from each arm's active model instead of fresh weights (when it has the same
    /// gestures and normalisation; otherwise that arm trains from scratch): after a targeted
    /// re-collection, `--fine-tune --epochs 1` retrains in a third of the time.
    #[arg(long)]
    pub fine_tune: bool,
    #[arg(long, value_enum, default_value = "table")]
    pub format: OutputFormat,
}

/// The latest day with a collection session of the user.
fn latest_collection_day(store: &Store, user: &str) -> anyhow::Result<NaiveDate> {
    store
        .sessions(user, None)?
        .iter()
        .filter(|s| is_training_session(s.kind))
        .map(|s| s.date)
        .max()
        .with_context(|| {
            format!("user '{user}' has no collection sessions yet: run `myoteleop collect` first")
        })
}

/// Prints progress on stderr: a rewritten line on a terminal, a line every 2 s otherwise.
struct ProgressPrinter {
    tty: bool,
    last: Option<Instant>,
}

impl ProgressPrinter {
    fn show(&mut self, e: &TrainEvent) {
        let mut err = std::io::stderr().lock();
        match e {
            TrainEvent::ArmStarted {
                arm,
                train_windows,
                val_windows,
                test_windows,
            } => {
                let _ = writeln!(
                    err,
                    "{} arm: {train_windows} training, {val_windows} validation, {test_windows} held-out windows",
                    arm.name()
                );
            }
            TrainEvent::Progress(p) => {
                let every = if self.tty {
                    Duration::from_millis(200)
                } else {
                    Duration::from_secs(2)
                };
                if self.last.is_some_and(|t| t.elapsed() < every) && p.batch != p.batches {
                    return;
                }
                self.last = Some(Instant::now());
                let line = format!("  {p}");
                if self.tty {
                    let _ = write!(err, "\r{line:<72}");
                } else {
                    let _ = writeln!(err, "{line}");
                }
            }
            TrainEvent::EpochDone {
                arm,
                epoch,
                train_loss,
                val_loss,
            } => {
                if self.tty {
                    let _ = writeln!(err);
                }
                let _ = writeln!(
                    err,
                    "  {} epoch {}: training loss {train_loss:.4}, validation loss {val_loss:.4}",
                    arm.name(),
                    epoch + 1
                );
            }
        }
    }
}

pub fn run(a: &TrainArgs, paths: &DataPaths) -> anyhow::Result<()> {
    let store = Store::open(&paths.db)?;
    if store.user(&a.user)?.is_none() {
        bail!("no user '{}' in the database", a.user);
    }
    let date = match a.day {
        Some(d) => d,
        None => latest_collection_day(&store, &a.user)?,
    };
    let scopes = match a.scope {
        ScopeArg::Today => vec![TrainingScope::Today],
        ScopeArg::Cumulative => vec![TrainingScope::Cumulative],
        ScopeArg::Both => vec![TrainingScope::Today, TrainingScope::Cumulative],
    };
    let req = TrainRequest {
        user: a.user.clone(),
        date,
        scopes,
        arms: a.arm.map(|x| vec![x.into()]).unwrap_or_default(),
        config: TrainConfig {
            epochs: a.epochs,
            seed: a.seed,
            threads: a.threads as usize,
            ..TrainConfig::default()
        },
        activate: !a.keep_previous,
        warm_start: a.fine_tune,
    };
    eprintln!("training {} for {date}", a.user);
    let (job, rx) = TrainingJob::spawn_with_channel(store, req)?;
    let mut printer = ProgressPrinter {
        tty: std::io::stderr().is_terminal(),
        last: None,
    };
    let mut outcome = None;
    for ev in rx {
        match ev {
            JobEvent::Train(e) => printer.show(&e),
            JobEvent::Stored(r) => {
                let (tuned, scratch) = match r.fine_tuned_from {
                    Some(id) => (format!(", fine-tuned from model {id}"), ""),
                    None if a.fine_tune => (
                        String::new(),
                        ": trained from scratch, as the arm has no active model with these \
                         gestures and this normalisation to fine-tune",
                    ),
                    None => (String::new(), ""),
                };
                eprintln!(
                    "stored {} arm model {} ({:.1} % held-out accuracy){tuned}{}{scratch}",
                    r.arm.name(),
                    r.model_id,
                    100.0 * r.metrics.test_accuracy,
                    if r.activated { ", now active" } else { "" }
                );
            }
            JobEvent::Finished(r) => outcome = Some(r),
        }
    }
    job.join();
    let report = match outcome {
        Some(Ok(r)) => r,
        Some(Err(e)) => bail!(e),
        None => bail!("the training thread ended without a result"),
    };
    let mut out = std::io::stdout().lock();
    match a.format {
        OutputFormat::Json => {
            writeln!(out, "{}", serde_json::to_string_pretty(&to_json(&report))?)?
        }
        OutputFormat::Table => write!(out, "{}", table(&report))?,
    }
    Ok(())
}

fn arm_json(r: &ArmReport) -> serde_json::Value {
    let m = &r.metrics;
    json!({
        "arm": r.arm.name(),
        "scope": r.scope.name(),
        "model_id": r.model_id,
        "activated": r.activated,
        "previous_active": r.previous_active,
        "fine_tuned_from": r.fine_tuned_from,
        "classes": r.classes.iter().map(|g| g.name()).collect::<Vec<_>>(),
        "windows_per_class": r.windows_per_class,
        "sessions": r.sessions,
        "normalisation": { "scale_uv": r.normalisation.scale_uv, "source": r.normalisation.source },
        "test_accuracy": m.test_accuracy,
        "confusion": m.confusion,
        "train_loss": m.train_loss,
        "val_loss": m.val_loss,
        "best_epoch": m.best_epoch + 1,
        "train_windows": m.train_windows,
        "val_windows": m.val_windows,
        "test_windows": m.test_windows,
        "train_seconds": m.train_seconds,
    })
}

/// The report as JSON (`arms` in training order).
pub fn to_json(r: &DayReport) -> serde_json::Value {
    json!({
        "user": r.user,
        "day": r.date.to_string(),
        "arms": r.arms.iter().map(arm_json).collect::<Vec<_>>(),
    })
}

/// A confusion matrix with gesture names, rows = true class.
pub fn confusion_table(classes: &[crate::gesture::Gesture], m: &[Vec<u32>]) -> String {
    let w = classes
        .iter()
        .map(|g| g.name().len())
        .max()
        .unwrap_or(4)
        .max(16);
    let mut s = format!("{:>w$}  ", "true \\ predicted");
    let col = 8usize;
    for g in classes {
        let name: String = g.name().chars().take(col - 1).collect();
        s.push_str(&format!("{name:>col$}"));
    }
    s.push('\n');
    for (g, row) in classes.iter().zip(m) {
        s.push_str(&format!("{:>w$}  ", g.name()));
        for v in row {
            s.push_str(&format!("{v:>col$}"));
        }
        s.push('\n');
    }
    s
}

fn table(r: &DayReport) -> String {
    let mut s = format!("user {}, day {}\n", r.user, r.date);
    for a in &r.arms {
        let m = &a.metrics;
        s.push_str(&format!(
            "\n{} arm, {} data: model {}{}\n  held-out accuracy {:.1} % ({} windows); best epoch {} of {}; trained in {:.1} s\n  windows: {} training, {} validation\n  loss per epoch (train / validation): {}\n",
            a.arm.name(),
            a.scope.name(),
            a.model_id,
            if a.activated { " (active)" } else { "" },
            100.0 * m.test_accuracy,
            m.test_windows,
            m.best_epoch + 1,
            m.train_loss.len(),
            m.train_seconds,
            m.train_windows,
            m.val_windows,
            m.train_loss
                .iter()
                .zip(&m.val_loss)
                .map(|(t, v)| format!("{t:.3} / {v:.3}"))
                .collect::<Vec<_>>()
                .join(", "),
        ));
        s.push_str(&confusion_table(&a.classes, &m.confusion));
    }
    s
}
