//! `myoteleop day` (a study day's phase and notes) and `myoteleop recalibrate` (log why the
//! sleeves were re-calibrated mid-day).

use anyhow::bail;
use clap::{Args, ValueEnum};

use crate::paths::DataPaths;
use crate::store::{Day, Phase, RecalibrationEvent, RecalibrationReason, Store};

/// Phase of a study day.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PhaseArg {
    Exploratory,
    Standardized,
}

/// Why a recalibration happened.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ReasonArg {
    SleeveShift,
    Impedance,
    Fatigue,
    Other,
}

/// Options of `day`.
#[derive(Debug, Clone, Args)]
pub struct DayArgs {
    #[arg(long)]
    pub user: String,
    /// The day (default today), YYYY-MM-DD.
    #[arg(long, value_parser = super::parse_date, value_name = "YYYY-MM-DD")]
    pub date: Option<chrono::NaiveDate>,
    /// Set the day's study phase.
    #[arg(long, value_enum)]
    pub phase: Option<PhaseArg>,
    /// Set the day's notes.
    #[arg(long)]
    pub notes: Option<String>,
}

/// Options of `recalibrate`.
#[derive(Debug, Clone, Args)]
pub struct RecalibrateArgs {
    #[arg(long)]
    pub user: String,
    #[arg(long, value_enum)]
    pub reason: ReasonArg,
    /// Free text, e.g. which channels or what was seen.
    #[arg(long, default_value = "")]
    pub note: String,
    /// The day (default today), YYYY-MM-DD.
    #[arg(long, value_parser = super::parse_date, value_name = "YYYY-MM-DD")]
    pub date: Option<chrono::NaiveDate>,
}

fn today() -> chrono::NaiveDate {
    chrono::Local::now().date_naive()
}

pub fn day(a: &DayArgs, paths: &DataPaths) -> anyhow::Result<()> {
    let store = Store::open(&paths.db)?;
    let date = a.date.unwrap_or_else(today);
    if a.phase.is_some() || a.notes.is_some() {
        let mut d = store.day(&a.user, date)?.unwrap_or(Day {
            date,
            phase: Phase::Exploratory,
            notes: String::new(),
        });
        if let Some(p) = a.phase {
            d.phase = match p {
                PhaseArg::Exploratory => Phase::Exploratory,
                PhaseArg::Standardized => Phase::Standardized,
            };
        }
        if let Some(n) = &a.notes {
            d.notes = n.clone();
        }
        store.put_day(&a.user, &d)?;
    }
    let days = store.days(&a.user)?;
    if days.is_empty() {
        println!(
            "no study days recorded for {} yet; set one with --phase",
            a.user
        );
    }
    for d in days {
        let recal = store.recalibrations(&a.user, Some(d.date))?.len();
        let sessions = store.sessions(&a.user, Some(d.date))?.len();
        println!(
            "{}  {:<12} {sessions} sessions, {recal} recalibrations  {}",
            d.date,
            format!("{:?}", d.phase).to_lowercase(),
            d.notes
        );
    }
    Ok(())
}

pub fn recalibrate(a: &RecalibrateArgs, paths: &DataPaths) -> anyhow::Result<()> {
    let store = Store::open(&paths.db)?;
    if store.user(&a.user)?.is_none() {
        bail!("no user '{}' in the database", a.user);
    }
    let date = a.date.unwrap_or_else(today);
    let reason = match a.reason {
        ReasonArg::SleeveShift => RecalibrationReason::SleeveShift,
        ReasonArg::Impedance => RecalibrationReason::Impedance,
        ReasonArg::Fatigue => RecalibrationReason::Fatigue,
        ReasonArg::Other => RecalibrationReason::Other,
    };
    store.add_recalibration(&RecalibrationEvent {
        user: a.user.clone(),
        date,
        at_utc: chrono::Utc::now().to_rfc3339_opts(chrono::SecondsFormat::Secs, true),
        reason,
        note: a.note.clone(),
    })?;
    let n = store.recalibrations(&a.user, Some(date))?.len();
    println!(
        "recalibration logged for {} on {date} ({n} that day); for extra data of the worst gestures run sessions/targeted-recollection.toml, then `train --fine-tune --epochs 1`",
        a.user
    );
    Ok(())
}
