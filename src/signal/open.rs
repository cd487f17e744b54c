//! Opening a recording file as a [`SignalSource`], with its format taken from the extension
//! unless the user says otherwise.

use std::path::{Path, PathBuf};

use super::intan::RhdSource;
use super::raw::RawF32Source;
use super::{SignalError, SignalSource};

/// File formats the pipeline reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FileFormat {
    /// Intan RHD2000 traditional format.
    Rhd,
    /// Little-endian f32 µV, sample-major interleaved; needs channels and rate.
    F32,
}

/// A recording to open.
#[derive(Debug, Clone, PartialEq)]
pub struct FileSpec {
    pub path: PathBuf,
    /// `None`: from the extension (`.rhd`, or `.f32`/`.raw`/`.bin`).
    pub format: Option<FileFormat>,
    /// Channels per frame (raw files only).
    pub channels: Option<usize>,
    /// Sample rate, Hz (raw files only; .rhd files carry their own).
    pub rate_hz: Option<f64>,
}

/// The format `path`'s extension implies.
pub fn infer_format(path: &Path) -> Option<FileFormat> {
    match path
        .extension()?
        .to_string_lossy()
        .to_ascii_lowercase()
        .as_str()
    {
        "rhd" => Some(FileFormat::Rhd),
        "f32" | "raw" | "bin" => Some(FileFormat::F32),
        _ => None,
    }
}

/// Opens the file as a source, or says exactly which option is missing or wrong.
pub fn open_file(spec: &FileSpec) -> Result<Box<dyn SignalSource>, SignalError> {
    let format = spec
        .format
        .or_else(|| infer_format(&spec.path))
        .ok_or_else(|| {
            SignalError::malformed(
                &spec.path,
                "cannot tell the format from the file name; pass --format rhd or --format f32",
            )
        })?;
    match format {
        FileFormat::Rhd => {
            let source = RhdSource::open(&spec.path)?;
            check_rhd_shape(spec, source.info())?;
            Ok(Box::new(source))
        }
        FileFormat::F32 => {
            let channels = spec.channels.ok_or_else(|| {
                SignalError::invalid(
                    "--channels",
                    "(missing)",
                    format!(
                        "raw f32 file {} carries no channel count; pass --channels N",
                        spec.path.display()
                    ),
                )
            })?;
            let rate = spec.rate_hz.ok_or_else(|| {
                SignalError::invalid(
                    "--rate",
                    "(missing)",
                    format!(
                        "raw f32 file {} carries no sample rate; pass --rate HZ",
                        spec.path.display()
                    ),
                )
            })?;
            Ok(Box::new(RawF32Source::open(&spec.path, channels, rate)?))
        }
    }
}

/// An .rhd file carries its own channel count and rate: `--channels`/`--rate` given with one
/// must agree with its header, so a user who thinks they are overriding it is told they are not.
fn check_rhd_shape(spec: &FileSpec, info: &super::StreamInfo) -> Result<(), SignalError> {
    if let Some(c) = spec.channels.filter(|&c| c != info.n_channels) {
        return Err(SignalError::invalid(
            "--channels",
            c.to_string(),
            format!(
                "{} is an .rhd file, whose header gives {} channels; --channels is for raw f32 files",
                spec.path.display(),
                info.n_channels
            ),
        ));
    }
    if let Some(r) = spec.rate_hz.filter(|&r| r != info.sample_rate_hz) {
        return Err(SignalError::invalid(
            "--rate",
            r.to_string(),
            format!(
                "{} is an .rhd file, whose header gives {} Hz; --rate is for raw f32 files",
                spec.path.display(),
                info.sample_rate_hz
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_come_from_extensions_and_raw_files_need_their_shape() {
        assert_eq!(infer_format(Path::new("a/b.RHD")), Some(FileFormat::Rhd));
        assert_eq!(infer_format(Path::new("b.f32")), Some(FileFormat::F32));
        assert_eq!(infer_format(Path::new("b.csv")), None);
        let spec = |p: &str| FileSpec {
            path: PathBuf::from(p),
            format: None,
            channels: None,
            rate_hz: None,
        };
        let e = open_file(&spec("x.csv")).err().unwrap().to_string();
        assert!(e.contains("x.csv") && e.contains("--format"), "{e}");
        let e = open_file(&spec("x.f32")).err().unwrap().to_string();
        assert!(e.contains("--channels"), "{e}");
    }
}
