//! Intan RHD2000 traditional-format files (.rhd): reading (versions 1.x–3.x, every signal
//! type) and writing (version 3.0, amplifier channels), so recordings from Intan hardware can
//! be replayed and sessions recorded here open in Intan's own tools.
//!
//! Amplifier samples are u16 codes; µV = 0.195 × (code − 32768). Everything that can go
//! wrong in a file is a [`SignalError::Malformed`](crate::signal::SignalError) naming the file
//! and the problem; nothing panics on bad input.

mod emit;
mod header;
mod read;
mod source;
mod wire;
mod write;

pub use emit::{CHANNELS_PER_PORT, MAX_WRITE_CHANNELS, WRITE_VERSION};
pub use header::{RhdChannel, RhdHeader, RhdSignalType, RhdSpikeTrigger, read_rhd_header};
pub use read::{RhdOtherSignals, RhdRecording, read_rhd};
pub use source::RhdSource;
pub use write::{RhdWriter, write_rhd};

/// First four bytes (little-endian u32) of every .rhd file.
pub const MAGIC: u32 = 0xC691_2702;
/// Amplifier scale: µV per code step.
pub const AMPLIFIER_UV_PER_BIT: f64 = crate::signal::amplifier::UV_PER_BIT;
/// Amplifier code of 0 µV.
pub const AMPLIFIER_ZERO_CODE: u16 = 32768;

#[cfg(test)]
mod tests;
