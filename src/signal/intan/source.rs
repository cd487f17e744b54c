//! An .rhd file as a [`SignalSource`]: amplifier channels, decoded a block at a time, so a
//! long recording is replayed without holding it in memory.

use std::fs::File;
use std::io::BufReader;
use std::path::Path;

use super::read::BlockReader;
use crate::signal::{SignalError, SignalSource, StreamInfo};

/// Replays the amplifier channels of an .rhd file; ends (`Ok(0)`) after the last block.
pub struct RhdSource {
    blocks: BlockReader<BufReader<File>>,
    info: StreamInfo,
    /// Decoded frames of the current block and how many of its values were served.
    block_uv: Vec<f32>,
    served: usize,
    timestamps: Vec<i32>,
}

impl RhdSource {
    /// Opens `path` and checks its header and size (whole blocks, ≥ 1 amplifier channel).
    pub fn open(path: &Path) -> Result<Self, SignalError> {
        let blocks = BlockReader::open(path)?;
        let h = blocks.header();
        if h.amplifier_channels.is_empty() {
            return Err(SignalError::malformed(
                path,
                "no enabled amplifier channels",
            ));
        }
        let name = path
            .file_name()
            .unwrap_or(path.as_os_str())
            .to_string_lossy();
        let info = StreamInfo {
            sample_rate_hz: h.sample_rate_hz,
            n_channels: h.amplifier_channels.len(),
            label: format!("{name} (Intan RHD {}.{})", h.version.0, h.version.1),
        };
        Ok(RhdSource {
            blocks,
            info,
            block_uv: Vec::new(),
            served: 0,
            timestamps: Vec::new(),
        })
    }
}

impl SignalSource for RhdSource {
    fn info(&self) -> &StreamInfo {
        &self.info
    }

    fn read_frames(&mut self, out: &mut Vec<f32>, max_frames: usize) -> Result<usize, SignalError> {
        let n_ch = self.info.n_channels;
        let mut frames = 0;
        while frames < max_frames {
            if self.served == self.block_uv.len() {
                self.block_uv.clear();
                self.timestamps.clear();
                self.served = 0;
                if !self
                    .blocks
                    .next_block(&mut self.timestamps, &mut self.block_uv, None)?
                {
                    break;
                }
            }
            let available = (self.block_uv.len() - self.served) / n_ch;
            let take = available.min(max_frames - frames);
            let end = self.served + take * n_ch;
            out.extend_from_slice(&self.block_uv[self.served..end]);
            self.served = end;
            frames += take;
        }
        Ok(frames)
    }
}
