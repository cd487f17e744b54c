//! `myoteleop model list|activate`: the stored models of a user and rollback to an earlier one.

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
    #[arg(long)]
    pub day: Option<chrono::NaiveDate>,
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
        ModelCommand::Activate(a) => {
            let day = a.day.unwrap_or_else(|| chrono::Local::now().date_naive());
            let prev = store.set_active_model(&a.user, a.arm.into(), a.id, day)?;
            let arm = Arm::from(a.arm).name();
            match prev {
                Some(p) => println!("{arm} arm now decodes with model {} (was {p})", a.id),
                None => println!("{arm} arm now decodes with model {}", a.id),
            }
        }
    }
    Ok(())
}
