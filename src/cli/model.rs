//! `myoteleop model list|activate|log`: the stored models of a user, rollback to an earlier
//! one, and the log of which model each arm decoded with from which day.

use anyhow::bail;
use clap::{Args, Subcommand};
use serde_json::json;

use super::args::{ArmArg, OutputFormat};
use crate::paths::DataPaths;
use crate::signal::Arm;
use crate::store::Store;

/// `model` subcommands.
#[derive(Debug, Subcommand)]
pub enum ModelCommand {
    /// Lists a user's models, oldest first, marking the active one per arm.
    List(ListArgs),
    /// Makes a stored model the one an arm decodes with (rollback = activate an earlier id).
    Activate(ActivateArgs),
    /// Every activation, by day: which model each arm decoded with from when (the review
    /// headlines a day with its last).
    Log(ListArgs),
}

#[derive(Debug, Args)]
pub struct ListArgs {
    #[arg(long)]
    pub user: String,
    #[arg(long, value_enum)]
    pub arm: Option<ArmArg>,
    #[arg(long, value_enum, default_value = "table")]
    pub format: OutputFormat,
}

#[derive(Debug, Args)]
pub struct ActivateArgs {
    #[arg(long)]
    pub user: String,
    #[arg(long, value_enum)]
    pub arm: ArmArg,
    /// Model id, as `model list` prints it.
    #[arg(long)]
    pub id: u64,
    /// The day the arm decodes with it from (default today), YYYY-MM-DD: the review headlines
    /// the model a day's last activation chose.
    #[arg(long, value_parser = super::parse_date, value_name = "YYYY-MM-DD")]
    pub day: Option<chrono::NaiveDate>,
    /// Why, kept in the activation log; required when `--day` is before today, since that
    /// changes which model an earlier day's review reports.
    #[arg(long)]
    pub reason: Option<String>,
}

pub fn run(c: &ModelCommand, paths: &DataPaths) -> anyhow::Result<()> {
    let store = Store::open(&paths.db)?;
    match c {
        ModelCommand::List(a) => {
            let Some(user) = store.user(&a.user)? else {
                bail!("no user '{}' in the database", a.user);
            };
            let models = store.models(&a.user, a.arm.map(Arm::from))?;
            let active = |arm: Arm, id: u64| user.active_model.get(&arm) == Some(&id);
            match a.format {
                OutputFormat::Json => {
                    let rows: Vec<_> = models
                        .iter()
                        .map(|m| {
                            json!({
                                "id": m.id, "arm": m.arm.name(), "day": m.date.to_string(),
                                "scope": m.scope.name(), "active": active(m.arm, m.id),
                                "classes": m.classes.iter().map(|g| g.name()).collect::<Vec<_>>(),
                                "test_accuracy": m.metrics.test_accuracy,
                                "created_utc": m.created_utc,
                            })
                        })
                        .collect();
                    println!("{}", serde_json::to_string_pretty(&rows)?);
                }
                OutputFormat::Table => {
                    if models.is_empty() {
                        println!("user '{}' has no models yet: run `myoteleop train`", a.user);
                    }
                    for m in &models {
                        println!(
                            "{:>4}  {:<5}  {}  {:<10}  {:>5.1} %  {}{}",
                            m.id,
                            m.arm.name(),
                            m.date,
                            m.scope.name(),
                            100.0 * m.metrics.test_accuracy,
                            m.classes
                                .iter()
                                .map(|g| g.name())
                                .collect::<Vec<_>>()
                                .join(","),
                            if active(m.arm, m.id) {
                                "  (active)"
                            } else {
                                ""
                            }
                        );
                    }
                }
            }
        }
        ModelCommand::Log(a) => {
            // an unknown user is the store's "no user '…' in the database"
            let log: Vec<_> = store
                .model_activations(&a.user, None)?
                .into_iter()
                .filter(|e| a.arm.is_none_or(|arm| Arm::from(arm) == e.arm))
                .collect();
            match a.format {
                OutputFormat::Json => println!("{}", serde_json::to_string_pretty(&log)?),
                OutputFormat::Table if log.is_empty() => println!(
                    "no model activations logged for '{}' (databases before schema v6 did not \
                     log them)",
                    a.user
                ),
                OutputFormat::Table => {
                    for e in &log {
                        let was = e
                            .previous
                            .map(|p| format!(" (was {p})"))
                            .unwrap_or_default();
                        let why = e
                            .reason
                            .as_ref()
                            .map(|r| format!("  because: {r}"))
                            .unwrap_or_default();
                        println!(
                            "{}  {:<5}  model {:>4}{was:<10}  at {}{why}",
                            e.date,
                            e.arm.name(),
                            e.model_id,
                            e.at_utc
                        );
                    }
                }
            }
        }
        ModelCommand::Activate(a) => {
            let today = chrono::Local::now().date_naive();
            let day = a.day.unwrap_or(today);
            if day < today && a.reason.is_none() {
                bail!(
                    "--day {day} is before today ({today}): activating a model for a past day \
                     changes which model that day's review reports; say why with --reason \
                     (kept in the activation log, see `model log`)"
                );
            }
            let prev =
                store.set_active_model(&a.user, a.arm.into(), a.id, day, a.reason.as_deref())?;
            let arm = Arm::from(a.arm).name();
            match prev {
                Some(p) => println!("{arm} arm decodes with model {} from {day} (was {p})", a.id),
                None => println!("{arm} arm decodes with model {} from {day}", a.id),
            }
        }
    }
    Ok(())
}
