//! The command line: a thin layer that parses arguments (clap), opens what they name through the
//! library, and prints results. `myoteleop` alone opens the TUI.

mod args;
mod bench;
mod collect;
mod day;
mod live;
mod logging;
mod map;
mod model;
mod modeswitch;
mod motion_test;
mod process;
mod questionnaire;
mod review;
mod simulate;
mod study;
pub mod train;
mod user;
mod vocab;

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

use crate::paths::DataPaths;
use crate::signal::open::{FileFormat, FileSpec};

pub use logging::init_logging;

/// Command-line interface of myoteleop.
#[derive(Debug, Parser)]
#[command(
    name = "myoteleop",
    version,
    about = "HD-EMG sleeve calibration and supervised gesture control of an assistive robot",
    long_about = "HD-EMG sleeve calibration and supervised gesture control of an assistive mobile \
manipulator, for clinicians. Without a subcommand it opens the terminal interface on the built-in \
demo: simulated sleeves on a simulated participant."
)]
pub struct Cli {
    /// Database path [default: the platform data dir, e.g. ~/.local/share/myoteleop/myoteleop.db].
    /// Logs and recordings are kept beside it.
    #[arg(long, global = true, env = "MYOTELEOP_DB", value_name = "PATH")]
    pub db: Option<PathBuf>,

    #[command(subcommand)]
    pub command: Option<Command>,
}

/// What to do.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Open the terminal interface (the default).
    Tui(TuiArgs),
    /// Filter a recording and write per-channel RMS of every 80 ms window (40 ms stride) as CSV.
    Process(process::ProcessArgs),
    /// Write a simulated two-arm recording (256 channels, 4 kHz) as an Intan .rhd file.
    Simulate(simulate::SimulateArgs),
    /// Users: create one from a profile template, or list them.
    #[command(subcommand)]
    User(user::UserCommand),
    /// Run a calibration session (MVC, collection, targeted re-collection).
    Collect(collect::CollectArgs),
    /// Motion Test: cue every gesture with the live decoder running; selection and completion
    /// time, completion rate and real-time accuracy per gesture, stored for the day.
    MotionTest(motion_test::MotionTestArgs),
    /// Live gesture control of the simulated robot for one task trial (headless: a scripted
    /// pilot); prints and stores the trial (time, completion, mode switches, collisions).
    Live(live::LiveArgs),
    /// Write a user's records as CSV and JSON.
    Export(user::ExportArgs),
    /// Show a user's study days, or set a day's phase and notes.
    Day(day::DayArgs),
    /// Log a recalibration and its reason (sleeve shift, impedance, fatigue, other).
    Recalibrate(day::RecalibrateArgs),
    /// Choose an arm's gesture vocabulary from screening data: similarity matrix, most
    /// separable set, override, store and apply.
    Vocab(vocab::VocabArgs),
    /// Trains the day's per-arm gesture CNNs and prints accuracy and confusion matrices.
    Train(train::TrainArgs),
    /// Lists a user's stored models; activates one (rollback); shows which decoded on which day.
    #[command(subcommand)]
    Model(model::ModelCommand),
    /// Learned automatic mode switching (RBF SVM on distance and alignment to the goal):
    /// Tables I–III on simulated demonstrations, train/eval on feature CSVs.
    #[command(subcommand)]
    Modeswitch(modeswitch::ModeswitchCommand),
    /// Benchmark the gesture CNN: training throughput or inference latency.
    #[command(subcommand)]
    Bench(bench::BenchCommand),
    /// Store the SUS and NASA-TLX answers given after a task trial of the day, or list the
    /// stored ones with their scores.
    Questionnaire(questionnaire::QuestionnaireArgs),
    /// A user's records over the study days: held-out accuracy per day and hand, confusion
    /// matrices, recalibrations, Motion Tests, task times with their trends, teleoperation vs
    /// shared autonomy, questionnaires; as tables, JSON or CSV files, with the figures.
    Review(review::ReviewArgs),
    /// Build the home's occupancy map from the simulation, save it (ROS map_server format)
    /// with the room goals, and print the grid and rooms.
    Map(map::MapArgs),
    /// The twelve-day deployment in silico: a simulated participant goes through the paper's
    /// days (calibration, training, Motion Tests, task trials, recalibrations, questionnaires)
    /// with the real program; everything is stored as a real user's data would be.
    Study(study::StudyArgs),
}

/// Mains frequency: 60 Hz (Americas) or 50 Hz (most other countries).
pub(crate) fn parse_mains(s: &str) -> Result<f64, String> {
    match s.trim() {
        "60" => Ok(60.0),
        "50" => Ok(50.0),
        other => Err(format!("'{other}' is not a mains frequency; use 60 or 50")),
    }
}

/// A session date, `YYYY-MM-DD`, in the years 2000–2099: a date outside them is a typo
/// (0226 for 2026) that would file a day's data where no review finds it.
pub(crate) fn parse_date(s: &str) -> Result<chrono::NaiveDate, String> {
    let d = chrono::NaiveDate::parse_from_str(s.trim(), "%Y-%m-%d")
        .map_err(|e| format!("'{s}' is not a date YYYY-MM-DD ({e})"))?;
    if !(2000..=2099).contains(&chrono::Datelike::year(&d)) {
        return Err(format!(
            "'{s}': the year must be 2000-2099 (a typo would file the day where no review finds it)"
        ));
    }
    Ok(d)
}

/// Options of the terminal interface.
#[derive(Debug, Clone, Args)]
pub struct TuiArgs {
    /// Signal source: `sim` (simulated sleeves) or a recording (.rhd, or raw f32 with --channels and --rate),
    /// replayed in real time.
    #[arg(long, default_value = "sim", value_name = "sim|FILE")]
    pub source: String,
    /// Seed of the simulated participant and sleeves.
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
    /// Simulate sleeves without the demo's faulty contacts (one dead, saturated, noisy and
    /// mains-contaminated electrode per arm).
    #[arg(long)]
    pub no_faults: bool,
    /// Mains frequency to notch.
    #[arg(long, default_value = "60", value_parser = parse_mains, value_name = "60|50")]
    pub mains: f64,
    #[command(flatten)]
    pub file: FileShape,
}

/// How to read a recording, for the commands that take one.
#[derive(Debug, Clone, Default, Args)]
pub struct FileShape {
    /// File format (default: from the extension: .rhd, or .f32/.raw/.bin).
    #[arg(long, value_enum)]
    pub format: Option<FileFormat>,
    /// Channels per frame (raw f32 only).
    #[arg(long)]
    pub channels: Option<usize>,
    /// Sample rate in Hz (raw f32 only; .rhd files carry theirs).
    #[arg(long)]
    pub rate: Option<f64>,
}

impl FileShape {
    /// The file `path` read with these options.
    pub fn spec(&self, path: PathBuf) -> FileSpec {
        FileSpec {
            path,
            format: self.format,
            channels: self.channels,
            rate_hz: self.rate,
        }
    }
}

impl Default for TuiArgs {
    fn default() -> Self {
        TuiArgs {
            source: "sim".into(),
            seed: 7,
            no_faults: false,
            mains: 60.0,
            file: FileShape::default(),
        }
    }
}

/// Runs the parsed command line.
pub fn run(cli: Cli, paths: &DataPaths) -> anyhow::Result<()> {
    match cli.command {
        None => run_tui(TuiArgs::default(), paths),
        Some(Command::Tui(a)) => run_tui(a, paths),
        Some(Command::Process(a)) => process::run(&a),
        Some(Command::Simulate(a)) => simulate::run(&a),
        Some(Command::User(c)) => user::run(&c, paths),
        Some(Command::Collect(a)) => collect::run(&a, paths),
        Some(Command::MotionTest(a)) => motion_test::run(&a, paths),
        Some(Command::Live(a)) => live::run(&a, paths),
        Some(Command::Export(a)) => user::export(&a, paths),
        Some(Command::Day(a)) => day::day(&a, paths),
        Some(Command::Recalibrate(a)) => day::recalibrate(&a, paths),
        Some(Command::Vocab(a)) => vocab::run(&a, paths),
        Some(Command::Train(a)) => train::run(&a, paths),
        Some(Command::Model(c)) => model::run(&c, paths),
        Some(Command::Modeswitch(c)) => modeswitch::run(&c, paths),
        Some(Command::Bench(c)) => bench::run(&c),
        Some(Command::Map(a)) => map::run(&a, paths),
        Some(Command::Study(a)) => study::run(&a, paths),
        Some(Command::Questionnaire(a)) => questionnaire::run(&a, paths),
        Some(Command::Review(a)) => review::run(&a, paths),
    }
}

fn run_tui(a: TuiArgs, paths: &DataPaths) -> anyhow::Result<()> {
    tracing::info!(db = %paths.db.display(), source = %a.source, "opening the TUI");
    let spec = if a.source == "sim" {
        crate::tui::SourceSpec::Sim {
            seed: a.seed,
            faults: !a.no_faults,
            mains_hz: a.mains,
        }
    } else {
        crate::tui::SourceSpec::File(a.file.spec(PathBuf::from(&a.source)))
    };
    // the monitor's stream; the donning check and sessions open fresh ones from `spec`
    let today = chrono::Local::now().date_naive();
    let (source, sim) = spec.open(today)?;
    crate::tui::run(crate::tui::TuiOptions {
        source,
        sim,
        sim_seed: a.seed,
        sim_faults: !a.no_faults,
        mains_hz: Some(a.mains),
        user: "demo".into(),
        day: today.format("%Y-%m-%d").to_string(),
        source_spec: Some(spec),
        db: Some(paths.db.clone()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn dates_are_iso_and_in_this_century() {
        assert_eq!(
            parse_date("2026-12-14"),
            Ok(chrono::NaiveDate::from_ymd_opt(2026, 12, 14).unwrap())
        );
        let e = parse_date("0226-12-14").unwrap_err();
        assert!(e.contains("'0226-12-14'") && e.contains("2000-2099"), "{e}");
        let e = parse_date("14/12/2026").unwrap_err();
        assert!(e.contains("YYYY-MM-DD"), "{e}");
        assert!(parse_date("2026-02-30").is_err());
    }

    #[test]
    fn the_command_line_is_well_formed_and_mains_is_60_or_50() {
        Cli::command().debug_assert();
        assert_eq!(parse_mains("50"), Ok(50.0));
        assert!(parse_mains("55").unwrap_err().contains("use 60 or 50"));
    }
}
