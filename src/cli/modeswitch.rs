//! `myoteleop modeswitch`: learned mode switching (paper 000) — Tables I–III on simulated
//! demonstrations, training and evaluating on researchers' feature CSVs, exporting features.

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, Subcommand};
use serde::Serialize;

use super::args::OutputFormat;
use crate::autonomy::modeswitch::csv::{read_features, write_features};
use crate::autonomy::modeswitch::demonstrator::{DEFAULT_RATE_HZ, SIM_USERS, simulated_set};
use crate::autonomy::modeswitch::tables::{evaluate, render};
use crate::autonomy::modeswitch::{Demonstration, ModeSwitchModel, SvmParams};
use crate::paths::DataPaths;
use crate::store::Store;

/// What to do.
#[derive(Debug, Clone, Subcommand)]
pub enum ModeswitchCommand {
    /// Tables I–III of the paper: simulated demonstrations (generated into the database when
    /// absent), RBF SVM C = 1, γ = 10, accuracy on held-out demonstrations.
    Tables(TablesArgs),
    /// Train the SVM on a feature CSV (header distance,alignment,mode) and save it as JSON.
    Train(TrainArgs),
    /// Accuracy of a saved model on a feature CSV.
    Eval(EvalArgs),
    /// Write a user's stored demonstrations as a feature CSV.
    Demos(DemosArgs),
}

/// Options of `modeswitch tables`.
#[derive(Debug, Clone, Args)]
pub struct TablesArgs {
    /// Seed of the simulated demonstrations (used only when they are generated).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Demonstrations per user and task when generating (the paper: 10; 6 train, 4 test).
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(2..=100))]
    pub demos: u32,
    /// Sample rate of generated demonstrations (Hz).
    #[arg(long, default_value_t = DEFAULT_RATE_HZ)]
    pub rate_hz: f64,
    #[arg(long, value_enum, default_value_t = OutputFormat::Table)]
    pub format: OutputFormat,
}

/// Options of `modeswitch train`.
#[derive(Debug, Clone, Args)]
pub struct TrainArgs {
    /// Feature CSV: distance,alignment,mode.
    #[arg(long, value_name = "FILE.csv")]
    pub demos: PathBuf,
    /// Where to write the model (JSON).
    #[arg(long, value_name = "MODEL.json")]
    pub out: PathBuf,
    /// Replace `--out` if it exists.
    #[arg(long)]
    pub force: bool,
    #[arg(long, default_value_t = crate::autonomy::modeswitch::svm::PAPER_C)]
    pub c: f64,
    #[arg(long, default_value_t = crate::autonomy::modeswitch::svm::PAPER_GAMMA)]
    pub gamma: f64,
}

/// Options of `modeswitch eval`.
#[derive(Debug, Clone, Args)]
pub struct EvalArgs {
    #[arg(long, value_name = "MODEL.json")]
    pub model: PathBuf,
    /// Feature CSV: distance,alignment,mode.
    #[arg(long, value_name = "FILE.csv")]
    pub demos: PathBuf,
    #[arg(long, value_enum, default_value_t = OutputFormat::Table)]
    pub format: OutputFormat,
}

/// Options of `modeswitch demos`.
#[derive(Debug, Clone, Args)]
pub struct DemosArgs {
    #[arg(long)]
    pub user: String,
    /// Only this task's demonstrations.
    #[arg(long)]
    pub task: Option<String>,
    #[arg(long, value_name = "FILE.csv")]
    pub out: PathBuf,
    /// Replace `--out` if it exists.
    #[arg(long)]
    pub force: bool,
}

#[derive(Serialize)]
struct EvalResult {
    accuracy: f64,
    samples: usize,
}

/// Runs a `modeswitch` subcommand.
pub fn run(c: &ModeswitchCommand, paths: &DataPaths) -> anyhow::Result<()> {
    match c {
        ModeswitchCommand::Tables(a) => tables(a, paths),
        ModeswitchCommand::Train(a) => {
            super::args::check_output(&a.out, &[&a.demos], a.force)?;
            for (flag, v) in [("--c", a.c), ("--gamma", a.gamma)] {
                if !(v.is_finite() && v > 0.0 && v <= 1e6) {
                    anyhow::bail!("{flag} {v} must be a number above 0 and at most 1e6");
                }
            }
            let set = read_features(&a.demos)?;
            let params = SvmParams {
                c: a.c,
                gamma: a.gamma,
                ..SvmParams::default()
            };
            let t = std::time::Instant::now();
            let m = ModeSwitchModel::fit_points(&set.x, &set.y, params)
                .with_context(|| format!("training on {}", a.demos.display()))?;
            let fit_s = t.elapsed().as_secs_f64();
            m.save(&a.out)?;
            println!(
                "trained on {} samples in {fit_s:.2} s: {} support vectors, training accuracy {:.2}%; saved {}",
                set.x.len(),
                m.support_vectors(),
                100.0 * m.accuracy(&set.x, &set.y),
                a.out.display()
            );
            Ok(())
        }
        ModeswitchCommand::Eval(a) => {
            let m = ModeSwitchModel::load(&a.model)?;
            let set = read_features(&a.demos)?;
            if set.x.is_empty() {
                anyhow::bail!("{}: no samples to evaluate on", a.demos.display());
            }
            let r = EvalResult {
                accuracy: m.accuracy(&set.x, &set.y),
                samples: set.x.len(),
            };
            match a.format {
                OutputFormat::Json => println!("{}", serde_json::to_string(&r)?),
                OutputFormat::Table => println!(
                    "accuracy {:.2}% on {} samples",
                    100.0 * r.accuracy,
                    r.samples
                ),
            }
            Ok(())
        }
        ModeswitchCommand::Demos(a) => {
            super::args::check_output(&a.out, &[], a.force)?;
            let store = Store::open(&paths.db)?;
            let demos = store.demonstrations(&a.user, a.task.as_deref())?;
            // `modeswitch tables` stores its simulated users' demonstrations without a user
            if demos.is_empty() && store.user(&a.user)?.is_none() {
                anyhow::bail!(
                    "no user '{}' in {}, and no demonstrations under that id",
                    a.user,
                    paths.db.display()
                );
            }
            if demos.is_empty() {
                anyhow::bail!(
                    "no demonstrations of '{}' in {}",
                    a.user,
                    paths.db.display()
                );
            }
            let n = write_features(&a.out, &demos)?;
            println!(
                "wrote {n} samples of {} demonstrations to {}",
                demos.len(),
                a.out.display()
            );
            Ok(())
        }
    }
}

fn tables(a: &TablesArgs, paths: &DataPaths) -> anyhow::Result<()> {
    if !(a.rate_hz.is_finite() && (1.0..=1000.0).contains(&a.rate_hz)) {
        anyhow::bail!("--rate-hz {} must be between 1 and 1000", a.rate_hz);
    }
    let store = Store::open(&paths.db)?;
    let mut demos: Vec<Demonstration> = Vec::new();
    let mut generated = false;
    for (user, _) in SIM_USERS {
        demos.extend(store.demonstrations(user, None)?);
    }
    if demos.is_empty() {
        demos = simulated_set(a.seed, a.demos, a.rate_hz);
        for d in &demos {
            store.add_demonstration(d)?;
        }
        generated = true;
    }
    let t = evaluate(&demos, SvmParams::default())?;
    match a.format {
        OutputFormat::Json => println!("{}", serde_json::to_string_pretty(&t)?),
        OutputFormat::Table => {
            println!(
                "{} simulated demonstrations ({}), RBF SVM C = 1, γ = 10 (libsvm-rs)\n",
                demos.len(),
                if generated {
                    format!("generated with seed {} and stored", a.seed)
                } else {
                    "read from the database".to_string()
                }
            );
            print!("{}", render(&t));
        }
    }
    Ok(())
}
