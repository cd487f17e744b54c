//! Little-endian primitives and Qt `QString`s, as Intan's header stores them.
//!
//! Reading is bounded by the known input length, so a lying length field reports a truncated
//! header instead of allocating or reading past the end.

use std::io::Read;
use std::path::Path;

use crate::signal::SignalError;

/// `QString` length that marks a null string.
const QSTRING_NULL: u32 = 0xFFFF_FFFF;

/// A cursor over the header bytes that knows how many bytes the input holds.
pub(crate) struct WireReader<'a, R> {
    inner: &'a mut R,
    path: &'a Path,
    pos: u64,
    len: u64,
}

impl<'a, R: Read> WireReader<'a, R> {
    /// Reads from `inner`, whose total length is `len` bytes; errors name `path`.
    pub(crate) fn new(inner: &'a mut R, len: u64, path: &'a Path) -> Self {
        WireReader {
            inner,
            path,
            pos: 0,
            len,
        }
    }

    /// Bytes consumed so far (the header size once parsing is done).
    pub(crate) fn position(&self) -> u64 {
        self.pos
    }

    /// A malformed-content error on this input.
    pub(crate) fn malformed(&self, problem: impl Into<String>) -> SignalError {
        SignalError::malformed(self.path, problem)
    }

    fn bytes<const N: usize>(&mut self, what: &str) -> Result<[u8; N], SignalError> {
        let mut buf = [0u8; N];
        self.fill(&mut buf, what)?;
        Ok(buf)
    }

    fn fill(&mut self, buf: &mut [u8], what: &str) -> Result<(), SignalError> {
        let n = buf.len() as u64;
        if self.len.saturating_sub(self.pos) < n {
            return Err(self.malformed(format!(
                "truncated header: {what} needs {n} bytes at offset {} but the file has {} bytes",
                self.pos, self.len
            )));
        }
        self.inner.read_exact(buf).map_err(|e| {
            if e.kind() == std::io::ErrorKind::UnexpectedEof {
                self.malformed(format!("truncated header: file ended while reading {what}"))
            } else {
                SignalError::io(self.path, e)
            }
        })?;
        self.pos += n;
        Ok(())
    }

    pub(crate) fn u32(&mut self, what: &str) -> Result<u32, SignalError> {
        self.bytes(what).map(u32::from_le_bytes)
    }

    pub(crate) fn i16(&mut self, what: &str) -> Result<i16, SignalError> {
        self.bytes(what).map(i16::from_le_bytes)
    }

    pub(crate) fn f32(&mut self, what: &str) -> Result<f32, SignalError> {
        self.bytes(what).map(f32::from_le_bytes)
    }

    /// A Qt `QString`: u32 byte length (0xFFFFFFFF = null, read as "") then UTF-16LE.
    pub(crate) fn qstring(&mut self, what: &str) -> Result<String, SignalError> {
        let n_bytes = self.u32(what)?;
        if n_bytes == QSTRING_NULL {
            return Ok(String::new());
        }
        if n_bytes % 2 != 0 {
            return Err(self.malformed(format!(
                "{what}: string length {n_bytes} bytes is odd, not UTF-16"
            )));
        }
        let remaining = self.len.saturating_sub(self.pos);
        if u64::from(n_bytes) > remaining {
            return Err(self.malformed(format!(
                "truncated header: {what} claims {n_bytes} bytes but only {remaining} remain"
            )));
        }
        let mut raw = vec![0u8; n_bytes as usize];
        self.fill(&mut raw, what)?;
        let units: Vec<u16> = raw
            .chunks_exact(2)
            .map(|c| u16::from_le_bytes([c[0], c[1]]))
            .collect();
        Ok(String::from_utf16_lossy(&units))
    }
}

/// Appends little-endian fields and `QString`s to a byte buffer.
#[derive(Default)]
pub(crate) struct WireWriter {
    pub(crate) buf: Vec<u8>,
}

impl WireWriter {
    pub(crate) fn u32(&mut self, v: u32) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub(crate) fn i16(&mut self, v: i16) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub(crate) fn f32(&mut self, v: f32) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// A non-null `QString`; fails only if its UTF-16 form exceeds u32 bytes.
    pub(crate) fn qstring(&mut self, s: &str) -> Result<(), SignalError> {
        let units: Vec<u16> = s.encode_utf16().collect();
        let n_bytes = u32::try_from(units.len() * 2)
            .ok()
            .filter(|&n| n != QSTRING_NULL)
            .ok_or_else(|| {
                SignalError::invalid("string", units.len(), "too long for an Intan QString")
            })?;
        self.u32(n_bytes);
        for u in units {
            self.buf.extend_from_slice(&u.to_le_bytes());
        }
        Ok(())
    }

    /// A null `QString` (0xFFFFFFFF, no payload).
    #[cfg(test)]
    pub(crate) fn null_qstring(&mut self) {
        self.u32(QSTRING_NULL);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(bytes: &[u8]) -> Result<String, SignalError> {
        let mut slice = bytes;
        WireReader::new(&mut slice, bytes.len() as u64, Path::new("t.rhd")).qstring("note")
    }

    #[test]
    fn qstring_round_trips_non_ascii() {
        let mut w = WireWriter::default();
        w.qstring("µV A-000 ✓").unwrap();
        assert_eq!(parse(&w.buf).unwrap(), "µV A-000 ✓");
    }

    #[test]
    fn null_and_empty_qstrings_read_as_empty() {
        let mut w = WireWriter::default();
        w.null_qstring();
        assert_eq!(w.buf, [0xFF; 4]);
        assert_eq!(parse(&w.buf).unwrap(), "");
        assert_eq!(parse(&[0, 0, 0, 0]).unwrap(), "");
    }

    #[test]
    fn lying_or_odd_lengths_are_malformed() {
        let err = parse(&[200, 0, 0, 0, b'a', 0]).unwrap_err().to_string();
        assert!(err.contains("truncated header"), "{err}");
        let err = parse(&[3, 0, 0, 0, b'a', 0, 0]).unwrap_err().to_string();
        assert!(err.contains("odd"), "{err}");
        let err = parse(&[1, 0]).unwrap_err().to_string();
        assert!(
            err.contains("t.rhd") && err.contains("truncated header"),
            "{err}"
        );
    }
}
