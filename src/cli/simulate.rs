//! `myoteleop simulate`: a simulated two-arm recording written as Intan .rhd.

use std::path::PathBuf;

use anyhow::{Context, bail};
use clap::Args;

use crate::gesture::Gesture;
use crate::signal::SignalSource;
use crate::signal::intan::RhdWriter;
use crate::signal::layout::two_sleeve_channel_names;
use crate::signal::sim::{ArmCommand, Donning, SimulatedSleeves, SleevesConfig};

/// Options of `simulate`.
#[derive(Debug, Clone, Args)]
pub struct SimulateArgs {
    /// Duration, seconds (up to one hour).
    #[arg(long)]
    pub seconds: f64,
    /// Gesture both arms attempt (e.g. rest, wrist-flexion, wrist-extension, pronation, supination,
    /// hand-open, fist, pinch, radial-deviation, ulnar-deviation).
    #[arg(long, default_value = "rest")]
    pub gesture: Gesture,
    /// Effort, % of the gesture's maximum voluntary contraction (0–100).
    #[arg(long, default_value_t = 30.0)]
    pub effort: f64,
    /// Seed of the participant, the donning and the noise.
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
    /// Mains frequency of the simulated room.
    #[arg(long, default_value = "60", value_parser = super::parse_mains, value_name = "60|50")]
    pub mains: f64,
    /// Add the demo's faulty contacts (one dead, saturated, noisy, mains electrode per arm).
    #[arg(long)]
    pub faults: bool,
    /// Output .rhd file.
    #[arg(long, value_name = "FILE.rhd")]
    pub out: PathBuf,
    /// Replace `--out` if it exists.
    #[arg(long)]
    pub force: bool,
}

/// Most seconds one call may simulate.
const MAX_SECONDS: f64 = 3600.0;

pub fn run(a: &SimulateArgs) -> anyhow::Result<()> {
    if !(a.seconds.is_finite() && a.seconds > 0.0 && a.seconds <= MAX_SECONDS) {
        bail!(
            "invalid --seconds {}: must be more than 0 and at most {MAX_SECONDS}",
            a.seconds
        );
    }
    if !(a.effort.is_finite() && (0.0..=100.0).contains(&a.effort)) {
        bail!(
            "invalid --effort {}: must be a percentage of MVC from 0 to 100",
            a.effort
        );
    }
    if !a
        .out
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("rhd"))
    {
        bail!("{}: --out must name an .rhd file", a.out.display());
    }
    super::args::check_output(&a.out, &[], a.force)?;
    let mut cfg = SleevesConfig::demo(a.seed);
    cfg.mains_hz = a.mains;
    if a.faults {
        cfg.donning = Donning::random(a.seed).with_demo_faults(a.seed);
    }
    let fs = cfg.sample_rate_hz;
    let mut sleeves = SimulatedSleeves::new(cfg)?;
    sleeves.control().set_both(ArmCommand {
        gesture: a.gesture,
        effort_pct: a.effort,
    });
    let total = (a.seconds * fs).round() as usize;
    if total == 0 {
        bail!(
            "invalid --seconds {}: that is no whole sample at {fs} Hz (at least {} s)",
            a.seconds,
            0.5 / fs
        );
    }
    let tmp = a.out.with_extension("rhd.partial");
    let mut writer = RhdWriter::create(&tmp, fs, &two_sleeve_channel_names())?;
    let mut frames = Vec::new();
    let mut done = 0;
    let result = (|| -> anyhow::Result<()> {
        while done < total {
            frames.clear();
            let n = sleeves.read_frames(&mut frames, (total - done).min(4000))?;
            writer.write_frames(&frames)?;
            done += n;
        }
        writer.finish()?;
        Ok(())
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    std::fs::rename(&tmp, &a.out)
        .with_context(|| format!("cannot move {} to {}", tmp.display(), a.out.display()))?;
    eprintln!(
        "{}: 256 channels x {total} samples at {fs} Hz ({:.2} s), {} at {}% MVC, seed {}",
        a.out.display(),
        total as f64 / fs,
        a.gesture,
        a.effort,
        a.seed
    );
    Ok(())
}
