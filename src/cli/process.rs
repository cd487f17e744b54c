//! `myoteleop process`: a recording through the pipeline into a windows CSV.

use std::io::{BufWriter, IsTerminal, Write};
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, bail};
use clap::Args;

use crate::signal::SignalError;
use crate::signal::open::open_file;
use crate::signal::pipeline::{Pipeline, PipelineConfig};
use crate::signal::window::RmsWindow;

/// Options of `process`.
#[derive(Debug, Clone, Args)]
pub struct ProcessArgs {
    /// Recording to process (.rhd, or raw little-endian f32 µV with --channels and --rate).
    #[arg(long, value_name = "FILE")]
    pub input: PathBuf,
    #[command(flatten)]
    pub file: super::FileShape,
    /// Mains frequency to notch.
    #[arg(long, default_value = "60", value_parser = super::parse_mains, value_name = "60|50")]
    pub mains: f64,
    /// Output CSV: `window,start_sample,ch0,…` with one row per window, RMS in µV.
    #[arg(long, value_name = "windows.csv")]
    pub out: PathBuf,
    /// Replace `--out` if it exists.
    #[arg(long)]
    pub force: bool,
}

/// Frames read per chunk (1 s at 4 kHz): bounded memory for any file length.
const CHUNK_FRAMES: usize = 4000;

pub fn run(a: &ProcessArgs) -> anyhow::Result<()> {
    let started = Instant::now();
    super::args::check_output(&a.out, &[&a.input], a.force)?;
    let mut source = open_file(&a.file.spec(a.input.clone()))?;
    let info = source.info().clone();
    let mut pipeline = Pipeline::new(PipelineConfig {
        sample_rate_hz: info.sample_rate_hz,
        n_channels: info.n_channels,
        mains_hz: Some(a.mains),
    })
    .with_context(|| format!("{}", a.input.display()))?;

    // Write beside the target and rename at the end: a failed run never leaves half a CSV
    // in place of a good one.
    let tmp = a.out.with_extension("csv.partial");
    let file =
        std::fs::File::create(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
    let mut out = BufWriter::new(file);
    let result = (|| -> anyhow::Result<(u64, u64)> {
        write!(out, "window,start_sample")?;
        for c in 0..info.n_channels {
            write!(out, ",ch{c}")?;
        }
        writeln!(out)?;
        let progress = std::io::stderr().is_terminal();
        let mut frames = Vec::with_capacity(CHUNK_FRAMES * info.n_channels);
        let mut n_samples = 0u64;
        let mut n_windows = 0u64;
        let mut io_error: Option<std::io::Error> = None;
        loop {
            frames.clear();
            let n = source.read_frames(&mut frames, CHUNK_FRAMES)?;
            if n == 0 {
                break;
            }
            if let Some(i) = frames.iter().position(|v| !v.is_finite()) {
                let (s, c) = (
                    n_samples + (i / info.n_channels) as u64,
                    i % info.n_channels,
                );
                return Err(SignalError::malformed(
                    &a.input,
                    format!(
                        "sample {s} of channel {c} is {} (not a finite number)",
                        frames[i]
                    ),
                )
                .into());
            }
            pipeline.push(&frames, |w| {
                if io_error.is_none()
                    && let Err(e) = write_row(&mut out, &w)
                {
                    io_error = Some(e);
                }
                n_windows += 1;
            });
            if let Some(e) = io_error.take() {
                return Err(e).with_context(|| format!("writing {}", tmp.display()));
            }
            n_samples += n as u64;
            if progress && n_samples.is_multiple_of(CHUNK_FRAMES as u64 * 30) {
                eprint!(
                    "\r{:.0} s processed",
                    n_samples as f64 / info.sample_rate_hz
                );
            }
        }
        if progress {
            eprint!("\r");
        }
        out.flush()?;
        Ok((n_samples, n_windows))
    })();
    let (n_samples, n_windows) = match result {
        Ok(v) => v,
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            return Err(e);
        }
    };
    if n_windows == 0 {
        let _ = std::fs::remove_file(&tmp);
        bail!(
            "{}: {} samples are shorter than one {} ms window; nothing written",
            a.input.display(),
            n_samples,
            (pipeline.window_spec().length as f64 / info.sample_rate_hz * 1000.0).round()
        );
    }
    std::fs::rename(&tmp, &a.out)
        .with_context(|| format!("cannot move {} to {}", tmp.display(), a.out.display()))?;
    eprintln!(
        "{}: {} channels x {} samples at {} Hz ({:.2} s) -> {} windows in {} in {:.0} ms",
        a.input.display(),
        info.n_channels,
        n_samples,
        info.sample_rate_hz,
        n_samples as f64 / info.sample_rate_hz,
        n_windows,
        a.out.display(),
        started.elapsed().as_secs_f64() * 1e3
    );
    Ok(())
}

fn write_row(out: &mut impl Write, w: &RmsWindow) -> std::io::Result<()> {
    write!(out, "{},{}", w.index, w.start_sample)?;
    for v in &w.rms_uv {
        write!(out, ",{v}")?;
    }
    writeln!(out)
}
