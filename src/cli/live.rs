//! `myoteleop live`: one robot task trial with live gesture control. Headless, a scripted pilot
//! (the simulated participant, who knows the task's plan) attempts gestures; simulated EMG goes
//! through the real pipeline, the user's active CNNs, the decoder and the controller to the
//! simulated Stretch. Prints the task trial and stores it.

use std::sync::Arc;
use std::sync::mpsc;

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use serde::Serialize;

use super::args::OutputFormat;

use crate::autonomy::Condition;
use crate::clock::ManualClock;
use crate::control::{ContactReference, MotionSpeeds};
use crate::learn::{ClassifierChoice, build_classifiers};
use crate::live::{LiveRunner, LiveSetup, LiveUpdate, TimeBase};
use crate::paths::DataPaths;
use crate::robot::tasks::{Task, TaskId};
use crate::signal::acquisition::AcquisitionConfig;
use crate::store::{Store, TaskTrialRecord};
use crate::study::PilotConfig;

/// Who drives the robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PilotArg {
    /// The simulated participant following the task's plan.
    Scripted,
}

/// Options of `live`.
#[derive(Debug, Clone, Args)]
pub struct LiveArgs {
    /// The user in control.
    #[arg(long)]
    pub user: String,
    /// Task id (kebab case), e.g. `drink-from-cup`, `turn-off-light`; `--task list` lists them.
    #[arg(long)]
    pub task: String,
    /// Run without the terminal UI, as fast as the machine allows (session time is the
    /// stream's sample clock).
    #[arg(long)]
    pub headless: bool,
    /// Who drives the robot.
    #[arg(long, value_enum, default_value_t = PilotArg::Scripted)]
    pub pilot: PilotArg,
    /// Day whose models decode (default today), YYYY-MM-DD.
    #[arg(long, value_parser = super::parse_date, value_name = "YYYY-MM-DD")]
    pub day: Option<chrono::NaiveDate>,
    /// Seed of the simulated participant and sleeves (the collection's, for the same donning),
    /// and of the task's object placement.
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
    /// Give up after this long, seconds of session time.
    #[arg(long, default_value_t = 300.0)]
    pub time_limit_s: f64,
    /// Classifier per arm: `cnn` (the active models) or `centroid` (a baseline).
    #[arg(long, default_value = "cnn", value_parser = super::args::parse_classifier)]
    pub classifier: ClassifierChoice,
    /// Output: a summary for people or the trial as JSON.
    #[arg(long, value_enum, default_value_t = OutputFormat::Table)]
    pub format: OutputFormat,
    /// Mains frequency to notch.
    #[arg(long, default_value = "60", value_parser = super::parse_mains, value_name = "60|50")]
    pub mains: f64,
    /// Shared autonomy: teleop, align, room, align+room or auto-mode (the LiDAR collision
    /// monitor is always on). Default: auto-mode when the user's profile turns automatic mode
    /// switching on, else teleop.
    #[arg(long, value_parser = parse_condition)]
    pub autonomy: Option<Condition>,
}

fn parse_condition(s: &str) -> Result<Condition, String> {
    s.parse()
}

/// The task trial as the issue asks it printed.
#[derive(Debug, Serialize)]
struct TrialSummary<'a> {
    task: &'a str,
    autonomy: Condition,
    completed: bool,
    time_s: f64,
    mode_switches: u32,
    /// Of those, made by automatic mode switching.
    auto_mode_switches: usize,
    switching_time_s: f64,
    collisions: u32,
    /// Episodes in which the LiDAR collision monitor slowed or stopped the base.
    monitor_interventions: u32,
    monitor_stops: u32,
    commands: usize,
    /// Seconds each arm (left, right) was held at Rest for electrodes bad since the donning
    /// check.
    contact_rest_s: Option<[f64; 2]>,
    ended_by: Option<&'a str>,
}

fn task_list() -> String {
    TaskId::ALL
        .iter()
        .map(|t| format!("  {:<22} {}\n", t.name(), t.criterion()))
        .collect()
}

pub fn run(a: &LiveArgs, paths: &DataPaths) -> anyhow::Result<()> {
    if a.task == "list" {
        print!("{}", task_list());
        return Ok(());
    }
    let task_id = TaskId::parse(&a.task)?;
    if !a.headless {
        bail!(
            "the live screen is in the TUI (`myoteleop tui`, then `l` on the user's dashboard); \
             run this command with --headless for a scripted trial"
        );
    }
    if !(a.time_limit_s.is_finite() && a.time_limit_s > 0.0 && a.time_limit_s <= 3600.0) {
        bail!(
            "invalid --time-limit-s {}: must be more than 0 and at most 3600",
            a.time_limit_s
        );
    }
    let store = Store::open(&paths.db)?;
    let date = a.day.unwrap_or_else(|| chrono::Local::now().date_naive());
    let classifiers = build_classifiers(a.classifier, &store, &a.user, date)?;
    let autonomy = match (a.autonomy, store.user(&a.user)?) {
        (Some(c), _) => c,
        (None, Some(u)) if u.auto_mode_switching => Condition::AutoMode,
        _ => Condition::Teleop,
    };
    let (source, control) = crate::signal::sim::day_sleeves(a.seed, date, a.mains)?;
    let (tx, rx) = mpsc::channel();
    let runner = LiveRunner::start(
        LiveSetup {
            store,
            user: a.user.clone(),
            date,
            source,
            pilot: Some((
                control,
                PilotConfig {
                    seed: a.seed,
                    ..PilotConfig::default()
                },
            )),
            clock: Arc::new(ManualClock::new()),
            time: TimeBase::Lockstep,
            acquisition: AcquisitionConfig {
                mains_hz: Some(a.mains),
                drop_backlog: false,
                ..AcquisitionConfig::default()
            },
            classifiers,
            task: Task::new(task_id, a.seed),
            time_limit_s: a.time_limit_s,
            speeds: MotionSpeeds::default(),
            autonomy,
            maps_dir: Some(crate::autonomy::navigate::home_map_dir(&paths.data_dir)),
            snapshot_hz: 0.0,
            cameras: None,
        },
        move |u| match u {
            LiveUpdate::Started { .. } | LiveUpdate::Ended(..) | LiveUpdate::Failed(_) => {
                tx.send(u).is_ok()
            }
            _ => true,
        },
    )?;
    let mut outcome: anyhow::Result<Box<TaskTrialRecord>> =
        Err(anyhow::anyhow!("the live session ended without a trial"));
    // what the runner's contact gate compares with, for the summary's words
    let mut reference = None;
    for u in rx.iter() {
        match u {
            LiveUpdate::Started {
                contact_reference, ..
            } => reference = Some(contact_reference),
            LiveUpdate::Ended(r, _) => outcome = Ok(r),
            LiveUpdate::Failed(e) => outcome = Err(anyhow::anyhow!(e)),
            _ => {}
        }
    }
    runner.join();
    let r = outcome.context("the live session stopped")?;
    let auto = r
        .mode_changes
        .iter()
        .filter(|c| c.by == crate::control::SwitchSource::Auto)
        .count();
    let summary = TrialSummary {
        task: &r.task,
        autonomy: r.autonomy,
        completed: r.completed,
        time_s: r.time_s,
        mode_switches: r.mode_switches,
        auto_mode_switches: auto,
        switching_time_s: r.switching_time_s,
        collisions: r.collisions,
        monitor_interventions: r.assist.monitor_interventions,
        monitor_stops: r.assist.monitor_stops,
        commands: r.commands.len(),
        contact_rest_s: r.contact_rest_s,
        ended_by: r.ended_by.as_deref(),
    };
    let held: String = r
        .contact_rest_s
        .iter()
        .flat_map(|h| ["left", "right"].into_iter().zip(*h))
        .filter(|(_, s)| *s > 0.0)
        .map(|(arm, s)| {
            format!(
                ", {arm} arm held at rest {s:.1} s (electrodes {})",
                reference.map_or("bad", ContactReference::bad_electrodes)
            )
        })
        .collect();
    match a.format {
        OutputFormat::Json => println!("{}", serde_json::to_string_pretty(&summary)?),
        OutputFormat::Table => println!(
            "{} ({}): {} in {:.1} s, {} mode switches ({} automatic, {:.1} s switching), {} collisions, \
             collision monitor {} interventions ({} stops), {} commands{held}{}",
            r.task,
            r.autonomy,
            if r.completed {
                "completed"
            } else {
                "not completed"
            },
            r.time_s,
            r.mode_switches,
            auto,
            r.switching_time_s,
            r.collisions,
            r.assist.monitor_interventions,
            r.assist.monitor_stops,
            r.commands.len(),
            r.ended_by
                .as_deref()
                .map(|e| format!(" (ended: {e})"))
                .unwrap_or_default()
        ),
    }
    Ok(())
}
