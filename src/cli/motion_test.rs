//! `myoteleop motion-test`: the Motion Test run without the terminal UI on the simulated
//! sleeves; prints each gesture's selection time, completion time, completion and real-time
//! accuracy, and the totals, and stores the record.

use std::sync::Arc;
use std::sync::mpsc;

use anyhow::{Context, bail};
use clap::Args;

use super::args::OutputFormat;

use crate::clock::{Clock, ScaledClock, SystemClock};
use crate::control::ContactReference;
use crate::learn::motion_test::{describe_contact_rest, describe_resting};
use crate::learn::{ClassifierChoice, MotionTestConfig, build_classifiers};
use crate::paths::DataPaths;
use crate::protocol::motion_runner::{MotionRunner, MotionSetup, MotionUpdate};
use crate::signal::acquisition::AcquisitionConfig;
use crate::store::{MotionTestRecord, Store};
use crate::study::FollowerConfig;

/// Options of `motion-test`.
#[derive(Debug, Clone, Args)]
pub struct MotionTestArgs {
    /// The user to test.
    #[arg(long)]
    pub user: String,
    /// Day of the test and of the collection data the classifier is built from (default today),
    /// YYYY-MM-DD.
    #[arg(long, value_parser = super::parse_date, value_name = "YYYY-MM-DD")]
    pub day: Option<chrono::NaiveDate>,
    /// Run the simulated sleeves this many times faster than real time.
    #[arg(long)]
    pub speed: Option<f64>,
    /// Seed of the simulated participant and sleeves (the collection's, for the same donning).
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
    /// Longest motion period per gesture, seconds.
    #[arg(long, default_value_t = 10.0)]
    pub timeout_s: f64,
    /// Relax period before each gesture, seconds.
    #[arg(long, default_value_t = 3.0)]
    pub prepare_s: f64,
    /// Classifier per arm: `cnn` (the arm's active trained model) or `centroid` (a baseline
    /// fitted on the day's collection windows).
    #[arg(long, default_value = "cnn", value_parser = super::args::parse_classifier)]
    pub classifier: ClassifierChoice,
    /// Output: a table for people or the stored record as JSON.
    #[arg(long, value_enum, default_value_t = OutputFormat::Table)]
    pub format: OutputFormat,
    /// Mains frequency to notch.
    #[arg(long, default_value = "60", value_parser = super::parse_mains, value_name = "60|50")]
    pub mains: f64,
    /// Move both simulated sleeves this far around the forearm from the day's donning, mm (the
    /// electrode pitch is 15 mm): how far a sleeve may shift before the day's models fail.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub shift_around_mm: f64,
    /// Move both simulated sleeves this far along the forearm from the day's donning, mm.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub shift_along_mm: f64,
    /// Multiply every contact impedance of both simulated sleeves by this factor from the day's
    /// donning (1 = as donned): how far contacts may change (sweat drying, a loosened sleeve)
    /// before the day's models read rest as a motion.
    #[arg(long, default_value_t = 1.0)]
    pub impedance_factor: f64,
}

/// Largest sleeve shift `motion-test` simulates around the forearm: half its circumference.
const MAX_SHIFT_AROUND_MM: f64 = 120.0;
/// Largest shift along the forearm: half the grid's length.
const MAX_SHIFT_ALONG_MM: f64 = 60.0;
/// Range of `--impedance-factor`: from a freshly wetted contact to a nearly lifted one.
const IMPEDANCE_FACTOR_RANGE: std::ops::RangeInclusive<f64> = 0.25..=8.0;

pub fn run(a: &MotionTestArgs, paths: &DataPaths) -> anyhow::Result<()> {
    if let Some(s) = a.speed
        && !(s.is_finite() && s > 0.0 && s <= 1000.0)
    {
        bail!("invalid --speed {s}: must be more than 0 and at most 1000");
    }
    if !(a.timeout_s.is_finite() && a.timeout_s > 0.0 && a.timeout_s <= 600.0) {
        bail!(
            "invalid --timeout-s {}: must be more than 0 and at most 600",
            a.timeout_s
        );
    }
    if !(a.prepare_s.is_finite() && (0.0..=60.0).contains(&a.prepare_s)) {
        bail!("invalid --prepare-s {}: must be 0 to 60", a.prepare_s);
    }
    for (flag, mm, max) in [
        ("--shift-around-mm", a.shift_around_mm, MAX_SHIFT_AROUND_MM),
        ("--shift-along-mm", a.shift_along_mm, MAX_SHIFT_ALONG_MM),
    ] {
        if !(mm.is_finite() && mm.abs() <= max) {
            bail!("invalid {flag} {mm}: must be -{max} to {max} mm");
        }
    }
    let f = a.impedance_factor;
    if !(f.is_finite() && IMPEDANCE_FACTOR_RANGE.contains(&f)) {
        bail!(
            "invalid --impedance-factor {f}: must be {} to {}",
            IMPEDANCE_FACTOR_RANGE.start(),
            IMPEDANCE_FACTOR_RANGE.end()
        );
    }
    let store = Store::open(&paths.db)?;
    let date = a.day.unwrap_or_else(|| chrono::Local::now().date_naive());
    let classifiers = build_classifiers(a.classifier, &store, &a.user, date)?;
    let mut sleeves = crate::signal::sim::day_config(a.seed, date, a.mains);
    sleeves.donning = sleeves
        .donning
        .shifted(a.shift_around_mm, a.shift_along_mm)
        .with_impedance_factor(f);
    let (source, control) = crate::signal::sim::prefetched_sleeves(sleeves)?;
    let clock: Arc<dyn Clock> = match a.speed {
        Some(s) => Arc::new(ScaledClock::new(s)),
        None => Arc::new(SystemClock::new()),
    };
    let (tx, rx) = mpsc::channel();
    let runner = MotionRunner::start(
        MotionSetup {
            store,
            user: a.user.clone(),
            date,
            source,
            sim: Some((
                control,
                FollowerConfig {
                    seed: a.seed,
                    ..FollowerConfig::default()
                },
            )),
            clock,
            acquisition: AcquisitionConfig {
                mains_hz: Some(a.mains),
                drop_backlog: false,
                ..AcquisitionConfig::default()
            },
            classifiers,
            config: MotionTestConfig {
                prepare_ms: a.prepare_s * 1000.0,
                timeout_ms: a.timeout_s * 1000.0,
                ..MotionTestConfig::default()
            },
        },
        move |u| match u {
            MotionUpdate::Live { .. } => true,
            other => tx.send(other).is_ok(),
        },
    )?;
    let mut outcome = Err(anyhow::anyhow!("the motion test ended without a result"));
    // what the runner's contact gate compares with, for the table's words
    let mut reference = None;
    for u in rx.iter() {
        match u {
            MotionUpdate::Started {
                contact_reference, ..
            } => reference = Some(contact_reference),
            MotionUpdate::Ended { record } => outcome = Ok(record),
            MotionUpdate::Failed(e) => outcome = Err(anyhow::anyhow!(e)),
            MotionUpdate::Cancelled { .. } => {
                outcome = Err(anyhow::anyhow!(
                    "the motion test was cancelled; nothing stored"
                ))
            }
            MotionUpdate::Engine { .. } | MotionUpdate::Live { .. } => {}
        }
    }
    runner.join();
    let record = outcome.context("the motion test stopped")?;
    match a.format {
        OutputFormat::Json => println!("{}", serde_json::to_string_pretty(&record)?),
        OutputFormat::Table => {
            if a.shift_around_mm != 0.0 || a.shift_along_mm != 0.0 {
                println!(
                    "both sleeves shifted {} mm around and {} mm along the forearm from the day's donning",
                    a.shift_around_mm, a.shift_along_mm
                );
            }
            if a.impedance_factor != 1.0 {
                println!(
                    "every contact impedance of both sleeves x{} from the day's donning",
                    a.impedance_factor
                );
            }
            print!("{}", table(&record, reference))
        }
    }
    Ok(())
}

fn secs(ms: Option<f64>) -> String {
    ms.map_or("-".into(), |v| format!("{:.2} s", v / 1000.0))
}

/// The record as a table with totals.
pub fn table(r: &MotionTestRecord, reference: Option<ContactReference>) -> String {
    let mut s = format!(
        "motion test of {} on {}: timeout {:.1} s, {} correct decisions complete a gesture\n",
        r.user,
        r.date,
        r.timeout_ms / 1000.0,
        r.correct_to_complete
    );
    for (arm, c) in &r.classifier {
        s.push_str(&format!("classifier {}: {c}\n", arm.name()));
    }
    s.push_str(&format!(
        "{:<6} {:<18} {:>10} {:>11} {:>10} {:>9} {:>10}\n",
        "arm", "gesture", "selection", "completion", "completed", "accuracy", "decisions"
    ));
    for g in &r.results {
        s.push_str(&format!(
            "{:<6} {:<18} {:>10} {:>11} {:>10} {:>7.1} % {:>10}\n",
            g.arm.name(),
            g.gesture.name(),
            secs(g.selection_time_ms),
            secs(g.completion_time_ms),
            if g.completed { "yes" } else { "no" },
            100.0 * g.realtime_accuracy,
            g.decisions
        ));
    }
    let t = &r.totals;
    s.push_str(&format!(
        "totals: {}/{} completed ({:.0} %), mean selection {}, mean completion {}, mean real-time accuracy {:.1} %\n",
        t.completed,
        t.tested,
        100.0 * t.completion_rate,
        secs(t.mean_selection_time_ms),
        secs(t.mean_completion_time_ms),
        100.0 * t.mean_realtime_accuracy
    ));
    let lines = [
        describe_resting(&r.resting_accuracy()),
        r.contact_rest
            .as_ref()
            .and_then(|c| describe_contact_rest(c, reference)),
    ];
    for line in lines.into_iter().flatten() {
        s.push_str(&line);
        s.push('\n');
    }
    s
}
