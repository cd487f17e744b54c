//! `myoteleop review`: a user's records over the study days — accuracy per day and hand,
//! confusion matrices, recalibrations, Motion Tests, task times with their trends, teleoperation
//! against shared autonomy, questionnaires — as readable tables, one JSON object, or one CSV
//! file per table; optionally the paper's figures as PNG and SVG.

use std::path::PathBuf;

use anyhow::bail;
use clap::{Args, ValueEnum};

use crate::paths::DataPaths;
use crate::review::export::write_csv;
use crate::review::figures::write_figures;
use crate::review::report::Review;
use crate::store::Store;

/// How `review` prints: tables for people, JSON for programs, CSV files for spreadsheets.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ValueEnum)]
pub enum ReviewFormat {
    #[default]
    Table,
    Json,
    Csv,
}

/// Options of `review`.
#[derive(Debug, Clone, Args)]
pub struct ReviewArgs {
    #[arg(long)]
    pub user: String,
    #[arg(long, value_enum, default_value = "table")]
    pub format: ReviewFormat,
    /// With `--format csv`: the folder each table is written into as its own file.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Also draw the figures (accuracy per day, task times, autonomy, questionnaires) as PNG
    /// and SVG into this folder.
    #[arg(long, value_name = "DIR")]
    pub figures: Option<PathBuf>,
}

pub fn run(a: &ReviewArgs, paths: &DataPaths) -> anyhow::Result<()> {
    match (a.format, &a.out) {
        (ReviewFormat::Csv, None) => {
            bail!("--format csv writes one file per table: name their folder with --out DIR")
        }
        (ReviewFormat::Table | ReviewFormat::Json, Some(_)) => {
            bail!("--out DIR is for --format csv; table and json print to stdout")
        }
        _ => {}
    }
    if let Some(dir) = &a.out {
        super::args::check_out_dir("--out", dir)?;
    }
    if let Some(dir) = &a.figures {
        super::args::check_out_dir("--figures", dir)?;
    }
    let review = {
        let store = Store::open(&paths.db)?;
        Review::load(&store, &a.user)?
    };
    // json keeps stdout to the one object; notes go to stderr
    let mut notes: Vec<String> = Vec::new();
    match (a.format, &a.out) {
        (ReviewFormat::Json, _) => println!("{}", serde_json::to_string_pretty(&review)?),
        (ReviewFormat::Csv, Some(dir)) => {
            for f in write_csv(&review, dir)? {
                notes.push(format!("wrote {}", f.display()));
            }
        }
        _ => print!("{}", crate::review::text::render(&review)),
    }
    if let Some(dir) = &a.figures {
        let done = write_figures(&review, dir)?;
        for f in &done.files {
            notes.push(format!("wrote {}", f.display()));
        }
        for (kind, why) in &done.skipped {
            notes.push(format!("figure {} not drawn: {why}", kind.stem()));
        }
    }
    for n in notes {
        if a.format == ReviewFormat::Json {
            eprintln!("{n}");
        } else {
            println!("{n}");
        }
    }
    Ok(())
}
