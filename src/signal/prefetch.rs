//! Running a generating source (the simulator) on its own thread, one chunk ahead of the
//! consumer, so that synthesis and processing overlap on two cores.
//!
//! The look-ahead is a single chunk (40 ms at the 160-frame default): commands given to a
//! simulated participant take effect at most one chunk later than without the thread — the
//! latency of a small device buffer — and never seconds later.

use std::sync::mpsc::{self, Receiver, SyncSender};
use std::thread::JoinHandle;

use super::{SignalError, SignalSource, StreamInfo};

/// A source whose frames are produced on a background thread.
pub struct Prefetched {
    info: StreamInfo,
    rx: Receiver<Result<Vec<f32>, SignalError>>,
    pending: Vec<f32>,
    at: usize,
    ended: bool,
    stop: Option<SyncSender<()>>,
    handle: Option<JoinHandle<()>>,
}

impl Prefetched {
    /// Moves `source` to a thread that reads `chunk_frames` at a time, one chunk ahead.
    pub fn new(
        mut source: Box<dyn SignalSource>,
        chunk_frames: usize,
    ) -> Result<Self, SignalError> {
        let info = source.info().clone();
        let (tx, rx) = mpsc::sync_channel(1);
        let (stop_tx, stop_rx) = mpsc::sync_channel::<()>(1);
        let chunk = chunk_frames.max(1);
        let handle = std::thread::Builder::new()
            .name("simulation".into())
            .spawn(move || {
                loop {
                    if stop_rx.try_recv().is_ok() {
                        return;
                    }
                    let mut buf = Vec::with_capacity(chunk * source.info().n_channels);
                    let r = source.read_frames(&mut buf, chunk);
                    let done = !matches!(r, Ok(n) if n > 0);
                    if tx.send(r.map(|_| buf)).is_err() || done {
                        return;
                    }
                }
            })
            .map_err(|e| SignalError::io("simulation thread", e))?;
        Ok(Prefetched {
            info,
            rx,
            pending: Vec::new(),
            at: 0,
            ended: false,
            stop: Some(stop_tx),
            handle: Some(handle),
        })
    }
}

impl SignalSource for Prefetched {
    fn info(&self) -> &StreamInfo {
        &self.info
    }

    fn read_frames(&mut self, out: &mut Vec<f32>, max_frames: usize) -> Result<usize, SignalError> {
        let c = self.info.n_channels;
        let mut done = 0;
        while done < max_frames {
            if self.at == self.pending.len() {
                if self.ended {
                    break;
                }
                match self.rx.recv() {
                    Ok(Ok(buf)) if !buf.is_empty() => {
                        self.pending = buf;
                        self.at = 0;
                    }
                    Ok(Ok(_)) | Err(_) => {
                        self.ended = true;
                        break;
                    }
                    Ok(Err(e)) => {
                        self.ended = true;
                        return Err(e);
                    }
                }
            }
            let take = ((self.pending.len() - self.at) / c).min(max_frames - done);
            out.extend_from_slice(&self.pending[self.at..self.at + take * c]);
            self.at += take * c;
            done += take;
        }
        Ok(done)
    }
}

impl Drop for Prefetched {
    fn drop(&mut self) {
        if let Some(s) = self.stop.take() {
            let _ = s.try_send(());
        }
        // unblock a producer waiting to send, then wait for it
        while self.rx.try_recv().is_ok() {}
        if let Some(h) = self.handle.take() {
            drop(std::mem::replace(&mut self.rx, mpsc::sync_channel(1).1));
            let _ = h.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::signal::sim::{SimulatedSleeves, SleevesConfig};

    #[test]
    fn prefetching_changes_no_sample_and_ends_with_the_source() {
        let direct = {
            let mut s = SimulatedSleeves::new(SleevesConfig::demo(4)).unwrap();
            let mut v = Vec::new();
            s.read_frames(&mut v, 1000).unwrap();
            v
        };
        let mut p = Prefetched::new(
            Box::new(SimulatedSleeves::new(SleevesConfig::demo(4)).unwrap()),
            160,
        )
        .unwrap();
        let mut v = Vec::new();
        for n in [7, 300, 693] {
            assert_eq!(p.read_frames(&mut v, n).unwrap(), n);
        }
        assert_eq!(v, direct);
        drop(p); // joins the thread without hanging

        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("x.f32");
        crate::signal::raw::write_raw_f32(&f, &[1.0; 30]).unwrap();
        let raw = crate::signal::raw::RawF32Source::open(&f, 3, 100.0).unwrap();
        let mut p = Prefetched::new(Box::new(raw), 4).unwrap();
        let mut v = Vec::new();
        assert_eq!(p.read_frames(&mut v, 100).unwrap(), 10);
        assert_eq!(p.read_frames(&mut v, 100).unwrap(), 0);
    }
}
