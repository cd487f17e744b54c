//! Decoding the data blocks of an .rhd file into timestamps and amplifier microvolts.
//!
//! A block holds, in order (only enabled channels take space): timestamps, amplifier samples
//! (u16, channel-major), aux inputs (a quarter as many samples), supply voltage and temperature
//! (one per block), board ADC, then one u16 word per sample for digital in and for digital out.

use std::fs::File;
use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};

use super::header::{RhdHeader, parse_header};
use super::{AMPLIFIER_UV_PER_BIT, AMPLIFIER_ZERO_CODE};
use crate::signal::SignalError;

/// A whole .rhd recording in memory.
#[derive(Debug, Clone, PartialEq)]
pub struct RhdRecording {
    pub header: RhdHeader,
    /// Sample counter of each sample. Files before v1.2 store it unsigned; those bits are
    /// kept as-is (recover with `t as u32`).
    pub timestamps: Vec<i32>,
    /// Sample-major interleaved amplifier µV (n_samples × n_amplifier_channels).
    pub amplifier_uv: Vec<f32>,
    /// The other signals, undecoded.
    pub other: RhdOtherSignals,
}

impl RhdRecording {
    /// Samples per channel (always whole blocks).
    pub fn n_samples(&self) -> usize {
        self.timestamps.len()
    }

    /// Enabled amplifier channels.
    pub fn n_channels(&self) -> usize {
        self.header.amplifier_channels.len()
    }
}

/// Non-amplifier signals as stored (u16 codes), sample-major like `amplifier_uv`; converting
/// them is left to whoever needs them (scales below are Intan's).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RhdOtherSignals {
    /// Aux inputs, one frame per 4 amplifier samples; volts = 37.4e-6 × raw.
    pub aux_input_raw: Vec<u16>,
    /// Supply voltage, one frame per block; volts = 74.8e-6 × raw.
    pub supply_voltage_raw: Vec<u16>,
    /// Temperature sensors, one frame per block; °C = (raw as i16) / 100.
    pub temp_sensor_raw: Vec<u16>,
    /// Board ADC; the volt scale depends on `eval_board_mode` (see Intan's spec).
    pub board_adc_raw: Vec<u16>,
    /// Digital inputs, one word per sample; channel with native order k is bit k.
    pub board_dig_in_raw: Vec<u16>,
    /// Digital outputs, one word per sample; channel with native order k is bit k.
    pub board_dig_out_raw: Vec<u16>,
}

/// Reads the whole .rhd file at `path` (traditional format, header + data blocks).
pub fn read_rhd(path: &Path) -> Result<RhdRecording, SignalError> {
    let mut blocks = BlockReader::open(path)?;
    let mut other = RhdOtherSignals::default();
    let n_samples = blocks.n_blocks() as usize * blocks.header().samples_per_block();
    let mut timestamps = Vec::with_capacity(n_samples);
    let mut amplifier_uv = Vec::with_capacity(n_samples * blocks.header().amplifier_channels.len());
    while blocks.next_block(&mut timestamps, &mut amplifier_uv, Some(&mut other))? {}
    Ok(RhdRecording {
        header: blocks.header,
        timestamps,
        amplifier_uv,
        other,
    })
}

/// Amplifier code → µV: 0.195 × (raw − 32768).
pub(crate) fn code_to_uv(raw: u16) -> f32 {
    (AMPLIFIER_UV_PER_BIT * (f64::from(raw) - f64::from(AMPLIFIER_ZERO_CODE))) as f32
}

/// Walks the data blocks one at a time, so a file can be served without holding it all.
pub(crate) struct BlockReader<R> {
    input: R,
    path: PathBuf,
    pub(crate) header: RhdHeader,
    n_blocks: u64,
    blocks_read: u64,
    buf: Vec<u8>,
}

impl BlockReader<BufReader<File>> {
    /// Opens `path`, parses its header and checks the data is a whole number of blocks.
    pub(crate) fn open(path: &Path) -> Result<Self, SignalError> {
        let file = File::open(path).map_err(|e| SignalError::io(path, e))?;
        let len = file.metadata().map_err(|e| SignalError::io(path, e))?.len();
        BlockReader::new(BufReader::new(file), len, path)
    }
}

impl<R: Read> BlockReader<R> {
    /// Parses the header from `input` (total `len` bytes) and sizes the data section.
    pub(crate) fn new(mut input: R, len: u64, path: &Path) -> Result<Self, SignalError> {
        let header = parse_header(&mut input, len, path)?;
        let data_len = len - header.header_len_bytes;
        let block_len = header.bytes_per_block();
        let (n_blocks, left_over) = (data_len / block_len, data_len % block_len);
        if left_over != 0 {
            return Err(SignalError::malformed(
                path,
                format!(
                    "data section of {data_len} bytes is not a whole number of {block_len}-byte \
                     blocks: {n_blocks} whole blocks and {left_over} bytes left over \
                     (truncated final block?)"
                ),
            ));
        }
        let buf_len = usize::try_from(block_len)
            .map_err(|_| SignalError::malformed(path, "data block too large for memory"))?;
        Ok(BlockReader {
            input,
            path: path.to_path_buf(),
            header,
            n_blocks,
            blocks_read: 0,
            buf: if n_blocks > 0 {
                vec![0; buf_len]
            } else {
                Vec::new()
            },
        })
    }

    pub(crate) fn header(&self) -> &RhdHeader {
        &self.header
    }

    /// Whole data blocks in the file.
    pub(crate) fn n_blocks(&self) -> u64 {
        self.n_blocks
    }

    /// Decodes the next block, appending its timestamps and amplifier frames (and, if asked,
    /// the other signals); `Ok(false)` once every block has been read.
    pub(crate) fn next_block(
        &mut self,
        timestamps: &mut Vec<i32>,
        amplifier_uv: &mut Vec<f32>,
        other: Option<&mut RhdOtherSignals>,
    ) -> Result<bool, SignalError> {
        if self.blocks_read == self.n_blocks {
            return Ok(false);
        }
        self.input.read_exact(&mut self.buf).map_err(|e| {
            if e.kind() == std::io::ErrorKind::UnexpectedEof {
                let block = self.blocks_read;
                SignalError::malformed(&self.path, format!("file ended inside data block {block}"))
            } else {
                SignalError::io(&self.path, e)
            }
        })?;
        self.blocks_read += 1;
        decode_block(&self.header, &self.buf, timestamps, amplifier_uv, other);
        Ok(true)
    }
}

/// Splits `block` (exactly `bytes_per_block` long) into its parts.
fn decode_block(
    h: &RhdHeader,
    block: &[u8],
    timestamps: &mut Vec<i32>,
    amplifier_uv: &mut Vec<f32>,
    other: Option<&mut RhdOtherSignals>,
) {
    let spb = h.samples_per_block();
    let (ts_bytes, rest) = block.split_at(spb * 4);
    timestamps.extend(ts_bytes.chunks_exact(4).map(|b| {
        let b = [b[0], b[1], b[2], b[3]];
        // Before v1.2 the counter is u32; keep its bits.
        if h.timestamps_signed() {
            i32::from_le_bytes(b)
        } else {
            u32::from_le_bytes(b) as i32
        }
    }));
    let codes: Vec<u16> = rest
        .chunks_exact(2)
        .map(|b| u16::from_le_bytes([b[0], b[1]]))
        .collect();
    let n_amp = h.amplifier_channels.len();
    let (amp, rest) = codes.split_at(spb * n_amp);
    let base = amplifier_uv.len();
    amplifier_uv.resize(base + amp.len(), 0.0);
    transpose(amp, spb, n_amp, &mut amplifier_uv[base..], code_to_uv);
    let Some(o) = other else { return };
    let mut rest = rest;
    let mut part = |per_channel: usize, n: usize, out: &mut Vec<u16>| {
        let (chunk, tail) = rest.split_at(per_channel * n);
        rest = tail;
        let base = out.len();
        out.resize(base + chunk.len(), 0);
        transpose(chunk, per_channel, n, &mut out[base..], |c| c);
    };
    part(spb / 4, h.aux_input_channels.len(), &mut o.aux_input_raw);
    part(
        1,
        h.supply_voltage_channels.len(),
        &mut o.supply_voltage_raw,
    );
    part(1, h.num_temp_sensors, &mut o.temp_sensor_raw);
    part(spb, h.board_adc_channels.len(), &mut o.board_adc_raw);
    let dig_in_words = usize::from(!h.board_dig_in_channels.is_empty());
    part(spb, dig_in_words, &mut o.board_dig_in_raw);
    let dig_out_words = usize::from(!h.board_dig_out_channels.is_empty());
    part(spb, dig_out_words, &mut o.board_dig_out_raw);
}

/// Channel-major `src` (n_ch runs of n_s) → sample-major `dst` (n_s frames of n_ch).
fn transpose<T: Copy>(src: &[u16], n_s: usize, n_ch: usize, dst: &mut [T], f: impl Fn(u16) -> T) {
    for (ch, run) in src.chunks_exact(n_s.max(1)).enumerate().take(n_ch) {
        for (s, &code) in run.iter().enumerate() {
            dst[s * n_ch + ch] = f(code);
        }
    }
}
