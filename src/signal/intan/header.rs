//! The .rhd header: what it holds and how it is parsed (versions 1.x, 2.x, 3.x).
//!
//! Field order follows Intan's "RHD2000 data file formats" and their reader
//! `load_intan_rhd_format.py`: version-dependent fields are temperature-sensor count (v1.1+),
//! eval board mode (v1.3+) and reference channel (v2.0+). Version 3.x (Intan RHX) adds no
//! header field; it changes meaning only: a notch filter is already applied to saved data.

use std::fs::File;
use std::io::{BufReader, Read};
use std::path::Path;

use super::MAGIC;
use super::wire::WireReader;
use crate::signal::SignalError;

/// What a channel measures; the on-disk `signal_type` code.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RhdSignalType {
    /// Electrode amplifier (code 0): the EMG we want.
    Amplifier,
    /// Headstage auxiliary input (code 1), sampled at a quarter of the rate.
    AuxInput,
    /// Headstage supply voltage (code 2), one sample per block.
    SupplyVoltage,
    /// Interface-board analog input (code 3).
    BoardAdc,
    /// Interface-board digital input (code 4), packed as bits of one u16 per sample.
    BoardDigitalIn,
    /// Interface-board digital output (code 5), packed as bits of one u16 per sample.
    BoardDigitalOut,
}

impl RhdSignalType {
    /// Parses the on-disk code; `None` for codes Intan does not define.
    pub fn from_code(code: i16) -> Option<Self> {
        Some(match code {
            0 => Self::Amplifier,
            1 => Self::AuxInput,
            2 => Self::SupplyVoltage,
            3 => Self::BoardAdc,
            4 => Self::BoardDigitalIn,
            5 => Self::BoardDigitalOut,
            _ => return None,
        })
    }

    /// The on-disk code.
    pub fn code(self) -> i16 {
        self as i16
    }
}

/// Spike-scope trigger settings stored with every channel (kept for completeness).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RhdSpikeTrigger {
    /// 0 = digital trigger, 1 = voltage threshold.
    pub voltage_trigger_mode: i16,
    pub voltage_threshold_uv: i16,
    pub digital_trigger_channel: i16,
    /// 0 = falling edge, 1 = rising edge.
    pub digital_edge_polarity: i16,
}

/// One enabled channel of the header's signal groups.
#[derive(Debug, Clone, PartialEq)]
pub struct RhdChannel {
    /// Name Intan gives the channel, e.g. "A-000".
    pub native_name: String,
    /// Name the user gave it (often equal to `native_name`); what this crate shows.
    pub custom_name: String,
    /// Signal group name, e.g. "Port A".
    pub port_name: String,
    /// Signal group prefix, e.g. "A".
    pub port_prefix: String,
    /// 1-based index of the signal group in the header.
    pub port_number: i16,
    pub native_order: i16,
    pub custom_order: i16,
    pub signal_type: RhdSignalType,
    /// Channel number on its RHD2000 chip.
    pub chip_channel: i16,
    /// USB board data stream the chip is on.
    pub board_stream: i16,
    pub spike_trigger: RhdSpikeTrigger,
    /// Last measured electrode impedance (0 if never measured).
    pub impedance_magnitude_ohm: f32,
    pub impedance_phase_deg: f32,
}

/// Everything the header of an .rhd file says.
#[derive(Debug, Clone, PartialEq)]
pub struct RhdHeader {
    /// (major, minor) file-format version.
    pub version: (i16, i16),
    /// Amplifier sample rate (stored as f32 on disk).
    pub sample_rate_hz: f64,
    pub dsp_enabled: bool,
    pub actual_dsp_cutoff_hz: f64,
    pub actual_lower_bandwidth_hz: f64,
    pub actual_upper_bandwidth_hz: f64,
    pub desired_dsp_cutoff_hz: f64,
    pub desired_lower_bandwidth_hz: f64,
    pub desired_upper_bandwidth_hz: f64,
    /// 0 = none, 1 = 50 Hz, 2 = 60 Hz (see [`RhdHeader::notch_filter_hz`]).
    pub notch_filter_mode: i16,
    pub desired_impedance_test_hz: f64,
    pub actual_impedance_test_hz: f64,
    /// The three free-text notes ("" when null).
    pub notes: [String; 3],
    /// Temperature sensors saved per block (0 before v1.1).
    pub num_temp_sensors: usize,
    /// Interface board mode (0 before v1.3); sets the board ADC scale.
    pub eval_board_mode: i16,
    /// Name of the digital reference channel ("" before v2.0).
    pub reference_channel: String,
    /// Enabled amplifier channels, in file order (= order of samples in a block).
    pub amplifier_channels: Vec<RhdChannel>,
    pub aux_input_channels: Vec<RhdChannel>,
    pub supply_voltage_channels: Vec<RhdChannel>,
    pub board_adc_channels: Vec<RhdChannel>,
    pub board_dig_in_channels: Vec<RhdChannel>,
    pub board_dig_out_channels: Vec<RhdChannel>,
    /// Size of the header on disk; data blocks start here.
    pub header_len_bytes: u64,
}

impl RhdHeader {
    /// Samples per data block: 60 for version 1.x, 128 from 2.0.
    pub fn samples_per_block(&self) -> usize {
        if self.version.0 == 1 { 60 } else { 128 }
    }

    /// Timestamps are i32 from v1.2, u32 before.
    pub fn timestamps_signed(&self) -> bool {
        self.version >= (1, 2)
    }

    /// Bytes of one data block, counting only enabled channels (Intan's layout).
    pub fn bytes_per_block(&self) -> u64 {
        let spb = self.samples_per_block() as u64;
        let n = |v: &Vec<RhdChannel>| v.len() as u64;
        let mut bytes = spb * 4; // timestamps
        bytes += spb * 2 * n(&self.amplifier_channels);
        bytes += (spb / 4) * 2 * n(&self.aux_input_channels);
        bytes += 2 * n(&self.supply_voltage_channels);
        bytes += 2 * self.num_temp_sensors as u64;
        bytes += spb * 2 * n(&self.board_adc_channels);
        if !self.board_dig_in_channels.is_empty() {
            bytes += spb * 2;
        }
        if !self.board_dig_out_channels.is_empty() {
            bytes += spb * 2;
        }
        bytes
    }

    /// Mains notch the acquisition software had selected, if any.
    pub fn notch_filter_hz(&self) -> Option<f64> {
        match self.notch_filter_mode {
            1 => Some(50.0),
            2 => Some(60.0),
            _ => None,
        }
    }

    /// Whether saved amplifier data already passed that notch (RHX, v3.0+). Before 3.0 the
    /// mode was only a request to post-process; this crate never applies it.
    pub fn notch_applied_to_data(&self) -> bool {
        self.notch_filter_hz().is_some() && self.version.0 >= 3
    }

    /// Custom names of the amplifier channels, in sample order.
    pub fn amplifier_names(&self) -> Vec<String> {
        self.amplifier_channels
            .iter()
            .map(|c| c.custom_name.clone())
            .collect()
    }
}

/// Reads and parses only the header of the .rhd file at `path`.
pub fn read_rhd_header(path: &Path) -> Result<RhdHeader, SignalError> {
    let file = File::open(path).map_err(|e| SignalError::io(path, e))?;
    let len = file.metadata().map_err(|e| SignalError::io(path, e))?.len();
    parse_header(&mut BufReader::new(file), len, path)
}

/// Parses a header from `input` (total length `len` bytes), leaving it at the first block.
pub(crate) fn parse_header<R: Read>(
    input: &mut R,
    len: u64,
    path: &Path,
) -> Result<RhdHeader, SignalError> {
    let mut r = WireReader::new(input, len, path);
    let magic = r.u32("magic number")?;
    if magic != MAGIC {
        return Err(r.malformed(format!(
            "bad magic number {magic:#010x}: not an Intan RHD2000 file (expected {MAGIC:#010x})"
        )));
    }
    let version = (r.i16("major version")?, r.i16("minor version")?);
    if !(1..=3).contains(&version.0) || version.1 < 0 {
        return Err(r.malformed(format!(
            "unsupported RHD file version {}.{} (this reader knows 1.x, 2.x and 3.x)",
            version.0, version.1
        )));
    }
    let sample_rate_hz = f64::from(r.f32("sample rate")?);
    if !(sample_rate_hz.is_finite() && sample_rate_hz > 0.0) {
        return Err(r.malformed(format!("sample rate {sample_rate_hz} Hz is not positive")));
    }
    let dsp_enabled = r.i16("DSP enabled")? != 0;
    let mut f = |what: &str| r.f32(what).map(f64::from);
    let (actual_dsp_cutoff_hz, actual_lower_bandwidth_hz, actual_upper_bandwidth_hz) = (
        f("actual DSP cutoff")?,
        f("actual lower bandwidth")?,
        f("actual upper bandwidth")?,
    );
    let (desired_dsp_cutoff_hz, desired_lower_bandwidth_hz, desired_upper_bandwidth_hz) = (
        f("desired DSP cutoff")?,
        f("desired lower bandwidth")?,
        f("desired upper bandwidth")?,
    );
    let notch_filter_mode = r.i16("notch filter mode")?;
    let desired_impedance_test_hz = f64::from(r.f32("desired impedance test frequency")?);
    let actual_impedance_test_hz = f64::from(r.f32("actual impedance test frequency")?);
    let notes = [
        r.qstring("note 1")?,
        r.qstring("note 2")?,
        r.qstring("note 3")?,
    ];
    let num_temp_sensors = if version >= (1, 1) {
        let n = r.i16("temperature sensor count")?;
        usize::try_from(n)
            .map_err(|_| r.malformed(format!("negative temperature sensor count {n}")))?
    } else {
        0
    };
    let eval_board_mode = if version >= (1, 3) {
        r.i16("eval board mode")?
    } else {
        0
    };
    let reference_channel = if version.0 >= 2 {
        r.qstring("reference channel")?
    } else {
        String::new()
    };
    let mut header = RhdHeader {
        version,
        sample_rate_hz,
        dsp_enabled,
        actual_dsp_cutoff_hz,
        actual_lower_bandwidth_hz,
        actual_upper_bandwidth_hz,
        desired_dsp_cutoff_hz,
        desired_lower_bandwidth_hz,
        desired_upper_bandwidth_hz,
        notch_filter_mode,
        desired_impedance_test_hz,
        actual_impedance_test_hz,
        notes,
        num_temp_sensors,
        eval_board_mode,
        reference_channel,
        amplifier_channels: Vec::new(),
        aux_input_channels: Vec::new(),
        supply_voltage_channels: Vec::new(),
        board_adc_channels: Vec::new(),
        board_dig_in_channels: Vec::new(),
        board_dig_out_channels: Vec::new(),
        header_len_bytes: 0,
    };
    parse_signal_groups(&mut r, &mut header)?;
    header.header_len_bytes = r.position();
    Ok(header)
}

/// Signal groups; only enabled groups list their channels, only enabled channels take space.
fn parse_signal_groups<R: Read>(
    r: &mut WireReader<'_, R>,
    h: &mut RhdHeader,
) -> Result<(), SignalError> {
    let n_groups = r.i16("signal group count")?;
    if n_groups < 0 {
        return Err(r.malformed(format!("negative signal group count {n_groups}")));
    }
    for port_number in 1..=n_groups {
        let port_name = r.qstring("signal group name")?;
        let port_prefix = r.qstring("signal group prefix")?;
        let enabled = r.i16("signal group enabled flag")? != 0;
        let n_channels = r.i16("signal group channel count")?;
        let _n_amplifier = r.i16("signal group amplifier count")?;
        if n_channels < 0 {
            return Err(r.malformed(format!(
                "signal group {port_number} ({port_name}) has negative channel count {n_channels}"
            )));
        }
        if !enabled {
            continue;
        }
        for _ in 0..n_channels {
            let native_name = r.qstring("channel native name")?;
            let custom_name = r.qstring("channel custom name")?;
            let native_order = r.i16("channel native order")?;
            let custom_order = r.i16("channel custom order")?;
            let code = r.i16("channel signal type")?;
            let channel_enabled = r.i16("channel enabled flag")? != 0;
            let chip_channel = r.i16("chip channel")?;
            let board_stream = r.i16("board stream")?;
            let spike_trigger = RhdSpikeTrigger {
                voltage_trigger_mode: r.i16("voltage trigger mode")?,
                voltage_threshold_uv: r.i16("voltage threshold")?,
                digital_trigger_channel: r.i16("digital trigger channel")?,
                digital_edge_polarity: r.i16("digital edge polarity")?,
            };
            let impedance_magnitude_ohm = r.f32("impedance magnitude")?;
            let impedance_phase_deg = r.f32("impedance phase")?;
            let signal_type = RhdSignalType::from_code(code).ok_or_else(|| {
                r.malformed(format!(
                    "channel {native_name} has unknown signal type {code} (RHD defines 0-5)"
                ))
            })?;
            if !channel_enabled {
                continue;
            }
            let channel = RhdChannel {
                native_name,
                custom_name,
                port_name: port_name.clone(),
                port_prefix: port_prefix.clone(),
                port_number,
                native_order,
                custom_order,
                signal_type,
                chip_channel,
                board_stream,
                spike_trigger,
                impedance_magnitude_ohm,
                impedance_phase_deg,
            };
            let list = match signal_type {
                RhdSignalType::Amplifier => &mut h.amplifier_channels,
                RhdSignalType::AuxInput => &mut h.aux_input_channels,
                RhdSignalType::SupplyVoltage => &mut h.supply_voltage_channels,
                RhdSignalType::BoardAdc => &mut h.board_adc_channels,
                RhdSignalType::BoardDigitalIn => &mut h.board_dig_in_channels,
                RhdSignalType::BoardDigitalOut => &mut h.board_dig_out_channels,
            };
            list.push(channel);
        }
    }
    Ok(())
}
