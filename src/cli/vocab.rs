//! `myoteleop vocab`: the cosine-similarity matrix of a screening day's average heatmaps on one
//! arm, the most separable vocabulary of a size, a clinician's override, and storing/applying
//! the decision.

use anyhow::{Context, anyhow, bail};
use chrono::NaiveDate;
use clap::Args;

use super::args::{ArmArg, OutputFormat};
use serde_json::json;

use crate::gesture::Gesture;
use crate::learn::vocabulary::{Analysis, Choice, DecisionContext, evaluate_override};
use crate::paths::DataPaths;
use crate::profile::ProfileTemplate;
use crate::signal::Arm;
use crate::store::{Store, StoreError};

/// Options of `vocab`.
#[derive(Debug, Clone, Args)]
pub struct VocabArgs {
    #[arg(long)]
    pub user: String,
    #[arg(long, value_enum)]
    pub arm: ArmArg,
    /// Vocabulary size, rest included.
    #[arg(long, value_name = "K")]
    pub size: usize,
    /// Screening day, YYYY-MM-DD (default: the latest day with screening data).
    #[arg(long, value_parser = super::parse_date, value_name = "YYYY-MM-DD")]
    pub day: Option<NaiveDate>,
    #[arg(long, value_enum, default_value = "table")]
    pub format: OutputFormat,
    /// Override the automatic choice: comma-separated gestures, rest among them.
    #[arg(long, value_name = "G1,G2,..", value_delimiter = ',')]
    pub choose: Option<Vec<String>>,
    /// Why the override (required with a --choose that differs from the automatic choice).
    #[arg(long, value_name = "TEXT")]
    pub reason: Option<String>,
    /// Store the decision and make the chosen set the user's vocabulary of this arm.
    #[arg(long)]
    pub apply: bool,
    /// With --apply: take the mode mapping from this profile template (a file or a built-in
    /// name), for a vocabulary the user's mapping was not made for.
    #[arg(long, value_name = "TEMPLATE", requires = "apply")]
    pub mapping_from: Option<String>,
}

pub fn run(a: &VocabArgs, paths: &DataPaths) -> anyhow::Result<()> {
    let arm: Arm = a.arm.into();
    if a.reason.is_some() && a.choose.is_none() {
        bail!("--reason explains an override; pass it with --choose");
    }
    let store = Store::open(&paths.db)?;
    let user = match store.user(&a.user) {
        Ok(Some(u)) => u,
        Ok(None) => bail!("--user {}: no such user in the database", a.user),
        Err(e @ StoreError::InvalidUserId { .. }) => bail!("--user: {e}"),
        Err(e) => return Err(e.into()),
    };
    let date = match a.day {
        Some(d) => d,
        None => *store.screening_days(&user.id)?.last().ok_or_else(|| {
            anyhow!(
                "user {} has no screening data; run `myoteleop collect --user {} --protocol sessions/screening.toml --headless` first",
                user.id,
                user.id
            )
        })?,
    };
    let data = store.screening_windows(&user.id, date)?;
    if data.trials.is_empty() {
        bail!(
            "--day {date}: user {} has no screening data that day{}",
            user.id,
            match store.screening_days(&user.id)?.as_slice() {
                [] => String::new(),
                days => format!(
                    " (days with screening data: {})",
                    days.iter()
                        .map(|d| d.to_string())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            }
        );
    }
    let analysis = Analysis::new(data.pairs(arm), a.size).map_err(|e| match e {
        crate::learn::vocabulary::VocabError::SizeTooSmall { .. }
        | crate::learn::vocabulary::VocabError::SizeTooLarge { .. } => {
            anyhow!("--size {}: {e}", a.size)
        }
        crate::learn::vocabulary::VocabError::NoData => anyhow!(
            "--arm {}: user {} has no screening windows of this arm on {date}",
            arm.name(),
            user.id
        ),
        other => anyhow!("{} arm, {date}: {other}", arm.name()),
    })?;
    let chosen: Choice = match &a.choose {
        None => analysis.choice.clone(),
        Some(names) => {
            let mut gestures = Vec::new();
            for n in names.iter().filter(|n| !n.trim().is_empty()) {
                gestures.push(n.parse::<Gesture>().context("--choose")?);
            }
            evaluate_override(&analysis.means.gestures, &analysis.similarity, &gestures)
                .map_err(|e| anyhow!("--choose: {e}"))?
        }
    };
    let overridden = chosen.gestures != analysis.choice.gestures;
    let reason = a.reason.as_ref().map(|r| r.trim().to_string());
    if overridden && reason.as_deref().is_none_or(str::is_empty) {
        bail!("--choose differs from the automatic choice: give the reason with --reason TEXT");
    }
    let decision = analysis.decision(
        DecisionContext {
            user: user.id.clone(),
            date,
            arm,
            sessions: data.sessions.clone(),
            at_utc: chrono::Utc::now().to_rfc3339_opts(chrono::SecondsFormat::Secs, true),
        },
        &chosen,
        reason,
    );
    if a.apply {
        if !user.arms.contains(&arm) {
            bail!(
                "--apply: user {} does not use the {} arm",
                user.id,
                arm.name()
            );
        }
        let mapping = match &a.mapping_from {
            Some(t) => Some(super::user::load_template(t)?.mapping),
            None => None,
        };
        store.add_vocab_decision(&decision)?;
        store
            .apply_vocab_decision(&decision, mapping.as_ref())
            .map_err(|e| match &a.mapping_from {
                None => {
                    let mut after = user.vocabulary.clone();
                    after.insert(arm, chosen.gestures.clone());
                    match ProfileTemplate::builtins_for(&after).first() {
                        Some(t) => anyhow!(
                            "{e}: built-in template {} is made for it: pass --mapping-from {}",
                            t.name,
                            t.name
                        ),
                        None => anyhow!(
                            "{e}: pass --mapping-from TEMPLATE with a template made for it \
                             (no built-in one is)"
                        ),
                    }
                }
                Some(t) => anyhow!("{e}: the mapping of template {t} does not fit either"),
            })?;
    }
    match a.format {
        OutputFormat::Json => {
            let choice = |c: &Choice| {
                json!({
                    "gestures": c.gestures,
                    "max_similarity": c.max_similarity,
                    "mean_similarity": c.mean_similarity,
                })
            };
            let out = json!({
                "user": user.id,
                "arm": arm.name(),
                "day": date.to_string(),
                "size": a.size,
                "method": analysis.choice.method,
                "candidates": analysis.means.gestures,
                "windows": analysis.means.windows,
                "similarity": analysis.similarity,
                "mean_heatmaps_uv": analysis.means.means_uv,
                "automatic": choice(&analysis.choice),
                "chosen": choice(&chosen),
                "overridden": decision.overridden,
                "override_reason": decision.override_reason,
                "source_sessions": data.sessions,
                "applied": a.apply,
            });
            println!("{}", serde_json::to_string_pretty(&out)?);
        }
        OutputFormat::Table => {
            print!("{}", table(&analysis));
            let names = |c: &Choice| Gesture::list(&c.gestures);
            println!(
                "screening of {} on {date}, {} arm: {} windows from session(s) {}",
                user.id,
                arm.name(),
                analysis.means.windows.iter().sum::<usize>(),
                data.sessions
                    .iter()
                    .map(|s| s.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            );
            println!(
                "most separable {} (largest similarity {:.2}, mean {:.2}): {}",
                a.size,
                analysis.choice.max_similarity,
                analysis.choice.mean_similarity,
                names(&analysis.choice)
            );
            if overridden {
                println!(
                    "chosen instead (largest {:.2}, mean {:.2}): {}",
                    chosen.max_similarity,
                    chosen.mean_similarity,
                    names(&chosen)
                );
            }
            if a.apply {
                println!(
                    "stored; the {} arm's vocabulary is now: {}",
                    arm.name(),
                    names(&chosen)
                );
            }
        }
    }
    Ok(())
}

/// The matrix with gesture names as row and column heads, two decimals.
fn table(a: &Analysis) -> String {
    let names: Vec<&str> = a.means.gestures.iter().map(|g| g.name()).collect();
    let w = names.iter().map(|n| n.len()).max().unwrap_or(4).max(4);
    let mut s = format!("{:w$}", "");
    for n in &names {
        s.push_str(&format!(" {n:>w$}"));
    }
    s.push('\n');
    for (n, row) in names.iter().zip(&a.similarity) {
        s.push_str(&format!("{n:w$}"));
        for v in row {
            s.push_str(&format!(" {v:>w$.2}"));
        }
        s.push('\n');
    }
    s
}
