//! `myoteleop study`: the twelve-day deployment in silico (`study::deployment`), progress on
//! stderr, the per-day table or JSON on stdout; everything stored under the study's user.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use chrono::NaiveDate;
use clap::Args;

use super::args::OutputFormat;
use crate::paths::DataPaths;
use crate::protocol::Protocol;
use crate::store::Store;
use crate::study::{StudyConfig, StudyEvent, StudyOutcome, StudyProtocols, run_study};

/// Options of `study`.
#[derive(Debug, Clone, Args)]
pub struct StudyArgs {
    /// Study days (the paper: 12; days 1–5 exploratory, then standardized).
    #[arg(long, default_value_t = 12, value_parser = clap::value_parser!(u32).range(1..=60))]
    pub days: u32,
    /// The simulated participant and every random draw.
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
    /// The participant's id in the database (must not exist yet).
    #[arg(long, default_value = "sim-p01")]
    pub user: String,
    /// Study day 1, YYYY-MM-DD (default: so that the last day is today). Each day's donning
    /// is drawn from the seed and the date: the same --seed and --start repeat a run on the
    /// same kind of CPU (AVX-512 and AVX2 kernels round differently, and the days diverge).
    #[arg(long, value_parser = super::parse_date, value_name = "YYYY-MM-DD")]
    pub start: Option<NaiveDate>,
    /// Daily collection sessions before each day's first training (the paper: 2–6 a day
    /// with re-collections).
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u32).range(1..=6))]
    pub sessions: u32,
    /// Cores for training (1 or 2).
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u8).range(1..=2))]
    pub threads: u8,
    /// A folder with the calibration protocols to run instead of the shipped ones:
    /// `mvc.toml`, `daily-calibration.toml`, `targeted-recollection.toml` (each optional).
    #[arg(long, value_name = "DIR")]
    pub protocols: Option<PathBuf>,
    #[arg(long, value_enum, default_value = "table")]
    pub format: OutputFormat,
}

/// The shipped protocols, each replaced by its file in `dir` when there is one.
fn protocols(dir: Option<&Path>) -> anyhow::Result<StudyProtocols> {
    let mut p = StudyProtocols::default();
    let Some(dir) = dir else { return Ok(p) };
    if !dir.is_dir() {
        anyhow::bail!("--protocols {}: not a folder", dir.display());
    }
    for (name, slot) in [
        ("mvc.toml", &mut p.mvc),
        ("daily-calibration.toml", &mut p.collection),
        ("targeted-recollection.toml", &mut p.targeted),
    ] {
        let file = dir.join(name);
        if file.exists() {
            *slot = Protocol::load(&file)?;
        }
    }
    Ok(p)
}

pub fn run(a: &StudyArgs, paths: &DataPaths) -> anyhow::Result<()> {
    crate::store::validate_user_id(&a.user).map_err(|e| anyhow::anyhow!("--user: {e}"))?;
    let protocols = protocols(a.protocols.as_deref())?;
    let store = Store::open(&paths.db)?;
    let start = a.start.unwrap_or_else(|| {
        chrono::Local::now().date_naive() - chrono::Days::new(a.days as u64 - 1)
    });
    let mut cfg = StudyConfig::paper(&a.user, a.seed, start);
    cfg.days = a.days;
    cfg.collection_sessions = a.sessions;
    cfg.train_threads = a.threads as usize;
    cfg.protocols = protocols;
    let tty = std::io::stderr().is_terminal();
    let started = Instant::now();
    let mut err = std::io::stderr();
    let mut on = |e: StudyEvent| {
        let t = started.elapsed().as_secs_f64();
        let line = match e {
            StudyEvent::Day { day, days, date } => {
                Some(format!("[{t:>6.0} s] day {day}/{days} ({date})"))
            }
            StudyEvent::Step { day, what } => Some(format!("[{t:>6.0} s]   day {day}: {what}")),
            StudyEvent::Training { day, arm, fraction } => tty.then(|| {
                format!(
                    "[{t:>6.0} s]   day {day}: training {} {:>3.0} %",
                    arm.name(),
                    100.0 * fraction
                )
            }),
            StudyEvent::DayDone(d) => Some(format!(
                "[{t:>6.0} s] day {} done in {:.0} s: accuracy left {} right {}, {} recalibrations, {} tasks",
                d.day,
                d.timing.total_s,
                pct(d.left_test_accuracy),
                pct(d.right_test_accuracy),
                d.recalibrations,
                d.tasks.len()
            )),
        };
        if let Some(l) = line {
            let _ = writeln!(err, "{l}");
        }
    };
    let outcome = run_study(&store, paths, &cfg, &mut on).context("the study stopped")?;
    match a.format {
        OutputFormat::Json => println!("{}", serde_json::to_string_pretty(&outcome)?),
        OutputFormat::Table => print!("{}", table(&outcome)),
    }
    Ok(())
}

fn pct(v: Option<f64>) -> String {
    v.map_or("—".into(), |v| format!("{:.1} %", 100.0 * v))
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("—".into(), |v| format!("{v:.digits$}"))
}

/// The per-day table and the summary.
pub fn table(o: &StudyOutcome) -> String {
    let (user, seed, start, n) = (&o.user, o.seed, o.start, o.days.len());
    let days = if n == 1 { "day" } else { "days" };
    let mut s = format!(
        "simulated study of {user} (seed {seed}), {n} {days} from {start} \
         (--seed {seed} --start {start} repeats it)\n\n"
    );
    s.push_str("day  phase         left acc  right acc (k)  recal  tasks (time s, ✗ = not completed, switches)\n");
    for d in &o.days {
        let tasks: Vec<String> = d
            .tasks
            .iter()
            .map(|t| {
                format!(
                    "{} [{}] {:.0}{} {}sw",
                    t.name,
                    t.condition,
                    t.time_s,
                    if t.completed { "" } else { "✗" },
                    t.mode_switches
                )
            })
            .collect();
        s.push_str(&format!(
            "{:>3}  {:<12}  {:>8}  {:>9} ({})  {:>5}  {}\n",
            d.day,
            format!("{:?}", d.phase).to_lowercase(),
            pct(d.left_test_accuracy),
            pct(d.right_test_accuracy),
            d.right_vocabulary_size,
            d.recalibrations,
            tasks.join("; ")
        ));
    }
    let m = &o.summary;
    s.push_str("\nsummary\n");
    for (c, slope) in &m.cup_trend_s_per_day {
        s.push_str(&format!(
            "  cup task trend ({c}): {} s/day\n",
            opt(*slope, 1)
        ));
    }
    let rank = |name: &str, r: &crate::study::outcome::Rank| {
        format!(
            "  Spearman {name}: rho {}, p {}, n {}\n",
            opt(r.rho, 2),
            opt(r.p, 3),
            r.n
        )
    };
    s.push_str(&rank(
        "day vs cup time (teleop)",
        &m.spearman_day_vs_cup_time,
    ));
    s.push_str(&rank(
        "left accuracy vs cup time",
        &m.spearman_accuracy_vs_cup_time,
    ));
    for (c, t) in &m.energy_drink_kitchen {
        let n = m.energy_drink_kitchen_trials.get(c).copied().unwrap_or(0);
        s.push_str(&format!(
            "  Energy Drink Kitchen ({c}): {} of {n} trials completed, {}\n",
            t.map_or(0, |t| t.n),
            t.map_or("—".into(), |t| format!(
                "{:.0} ± {} s",
                t.mean,
                opt(t.sd, 0)
            ))
        ));
    }
    for (hand, a) in [("left", &m.accuracy_left), ("right", &m.accuracy_right)] {
        let f = |v: Option<crate::review::statistics::MeanSd>| {
            v.map_or("—".into(), |v| {
                format!(
                    "{:.1} ± {} %",
                    100.0 * v.mean,
                    v.sd.map_or("—".into(), |sd| format!("{:.1}", 100.0 * sd))
                )
            })
        };
        s.push_str(&format!(
            "  accuracy {hand}: exploratory {}, standardized {}\n",
            f(a.exploratory),
            f(a.standardized)
        ));
    }
    s.push_str(&format!(
        "  recalibrations: median {} a day{}\n",
        opt(m.median_recalibrations_per_day, 1),
        m.recalibration_reasons
            .iter()
            .map(|(r, n)| format!("{r} {n}"))
            .reduce(|a, b| format!("{a}, {b}"))
            .map_or(String::new(), |r| format!("; {r}"))
    ));
    let rejected: u32 = o.days.iter().map(|d| d.rejected_retrainings).sum();
    if rejected > 0 {
        s.push_str(&format!(
            "  retrained models not accepted (held-out accuracy far below the model before): {rejected}\n"
        ));
    }
    let t = &m.timing;
    s.push_str(&format!(
        "  time: {:.0} s in all — collection {:.0} s, training {:.0} s, Motion Tests {:.0} s, tasks {:.0} s\n",
        t.total_s, t.collection_s, t.training_s, t.motion_tests_s, t.tasks_s
    ));
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::Summary;

    #[test]
    fn the_table_names_the_start_date_that_repeats_the_run() {
        let o = StudyOutcome {
            user: "sim-p01".into(),
            seed: 11,
            start: NaiveDate::from_ymd_opt(2026, 12, 10).unwrap(),
            days: Vec::new(),
            summary: Summary::of(&[]),
        };
        let head = table(&o);
        let head = head.lines().next().unwrap();
        assert!(head.contains("from 2026-12-10"), "{head}");
        assert!(head.contains("--seed 11 --start 2026-12-10"), "{head}");
    }
}
