//! Raw recordings: little-endian f32 microvolts, sample-major interleaved (s0c0, s0c1, …), with
//! the channel count and rate given by the user since the file carries neither.

use std::fs::File;
use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};

use super::{SignalError, SignalSource, StreamInfo};

/// Bytes per sample value.
const BYTES_PER_VALUE: u64 = 4;

/// A [`SignalSource`] reading a raw f32 file in chunks.
#[derive(Debug)]
pub struct RawF32Source {
    info: StreamInfo,
    path: PathBuf,
    reader: BufReader<File>,
    frames_left: u64,
    bytes: Vec<u8>,
}

impl RawF32Source {
    /// Opens `path`; its size must be a whole number of frames of `n_channels` values.
    pub fn open(path: &Path, n_channels: usize, sample_rate_hz: f64) -> Result<Self, SignalError> {
        if n_channels == 0 {
            return Err(SignalError::invalid("--channels", 0, "must be at least 1"));
        }
        if !(sample_rate_hz.is_finite() && sample_rate_hz > 0.0) {
            return Err(SignalError::invalid(
                "--rate",
                sample_rate_hz,
                "must be a positive number of hertz",
            ));
        }
        let file = File::open(path).map_err(|e| SignalError::io(path, e))?;
        let len = file.metadata().map_err(|e| SignalError::io(path, e))?.len();
        let frame_bytes = n_channels as u64 * BYTES_PER_VALUE;
        if len % frame_bytes != 0 {
            return Err(SignalError::malformed(
                path,
                format!(
                    "size {len} bytes is not a whole number of frames of {n_channels} channels x 4 bytes \
                     ({} bytes left over); check --channels",
                    len % frame_bytes
                ),
            ));
        }
        Ok(RawF32Source {
            info: StreamInfo {
                sample_rate_hz,
                n_channels,
                label: path
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default(),
            },
            path: path.to_path_buf(),
            reader: BufReader::new(file),
            frames_left: len / frame_bytes,
            bytes: Vec::new(),
        })
    }

    /// Frames in the file not yet read.
    pub fn frames_left(&self) -> u64 {
        self.frames_left
    }
}

impl SignalSource for RawF32Source {
    fn info(&self) -> &StreamInfo {
        &self.info
    }

    fn read_frames(&mut self, out: &mut Vec<f32>, max_frames: usize) -> Result<usize, SignalError> {
        let n = (max_frames as u64).min(self.frames_left) as usize;
        let c = self.info.n_channels;
        self.bytes.resize(n * c * BYTES_PER_VALUE as usize, 0);
        self.reader
            .read_exact(&mut self.bytes)
            .map_err(|e| SignalError::io(&self.path, e))?;
        out.extend(
            self.bytes
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        );
        self.frames_left -= n as u64;
        Ok(n)
    }
}

/// A source with no frames, to stand in where a source has been handed to a thread.
#[derive(Debug)]
pub struct NoSource;

impl SignalSource for NoSource {
    fn info(&self) -> &StreamInfo {
        static INFO: std::sync::OnceLock<StreamInfo> = std::sync::OnceLock::new();
        INFO.get_or_init(|| StreamInfo {
            sample_rate_hz: 1.0,
            n_channels: 1,
            label: "none".into(),
        })
    }
    fn read_frames(&mut self, _out: &mut Vec<f32>, _max: usize) -> Result<usize, SignalError> {
        Ok(0)
    }
}

/// Writes frames as a raw f32 file (the inverse of [`RawF32Source`]).
pub fn write_raw_f32(path: &Path, frames: &[f32]) -> Result<(), SignalError> {
    let bytes: Vec<u8> = frames.iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(path, bytes).map_err(|e| SignalError::io(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_back_what_was_written_and_rejects_ragged_files() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("x.f32");
        let frames: Vec<f32> = (0..30).map(|i| i as f32 * 0.5).collect();
        write_raw_f32(&p, &frames).unwrap();
        let mut src = RawF32Source::open(&p, 3, 1000.0).unwrap();
        let mut out = vec![];
        assert_eq!(src.read_frames(&mut out, 4).unwrap(), 4);
        assert_eq!(src.read_frames(&mut out, 100).unwrap(), 6);
        assert_eq!(src.read_frames(&mut out, 100).unwrap(), 0);
        assert_eq!(out, frames);
        let e = RawF32Source::open(&p, 4, 1000.0).unwrap_err().to_string();
        assert!(
            e.contains("x.f32") && e.contains("not a whole number of frames"),
            "{e}"
        );
        assert!(RawF32Source::open(&p, 3, 0.0).is_err());
        assert!(RawF32Source::open(&p, 0, 10.0).is_err());
    }
}
