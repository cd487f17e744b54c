//! A named background thread that takes commands through a channel and, if it is dropped before
//! its work ended, is sent its stop command and joined — so a session, a Motion Test or a live
//! trial never outlives the screen or command that started it.

use std::sync::mpsc::{self, Receiver, Sender};
use std::thread::JoinHandle;

/// The thread and its command channel.
pub struct Worker<C: Send + Clone + 'static> {
    commands: Sender<C>,
    handle: Option<JoinHandle<()>>,
    stop: C,
}

impl<C: Send + Clone + 'static> Worker<C> {
    /// Starts `body` on a thread called `name`; `stop` is what a drop sends before joining.
    pub fn spawn(
        name: &str,
        stop: C,
        body: impl FnOnce(Receiver<C>) + Send + 'static,
    ) -> Result<Worker<C>, String> {
        let (tx, rx) = mpsc::channel();
        let handle = std::thread::Builder::new()
            .name(name.into())
            .spawn(move || body(rx))
            .map_err(|e| format!("cannot start the {name} thread: {e}"))?;
        Ok(Worker {
            commands: tx,
            handle: Some(handle),
            stop,
        })
    }

    /// Sends a command; ignored once the thread has ended.
    pub fn send(&self, c: C) {
        let _ = self.commands.send(c);
    }

    /// Waits for the thread to end.
    pub fn join(mut self) {
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

impl<C: Send + Clone + 'static> Drop for Worker<C> {
    fn drop(&mut self) {
        if let Some(h) = self.handle.take() {
            let _ = self.commands.send(self.stop.clone());
            let _ = h.join();
        }
    }
}
