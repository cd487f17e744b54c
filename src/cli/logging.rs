//! Logging goes to a file in the data directory, never to the terminal (the TUI owns the screen).

use tracing_appender::non_blocking::WorkerGuard;
use tracing_subscriber::EnvFilter;

use crate::paths::DataPaths;

/// Starts file logging to `<data dir>/logs/myoteleop.log` (level from `MYOTELEOP_LOG`, default
/// `info`). Returns the guard that flushes the log on drop, or `None` with a reason when the log
/// folder cannot be created — the program then runs without a log rather than not at all.
pub fn init_logging(paths: &DataPaths) -> Result<WorkerGuard, String> {
    let dir = paths.log_dir();
    // the log names users and tasks: the owner's only, like the database
    crate::paths::create_private_dir(&dir)
        .map_err(|e| format!("cannot create log folder {}: {e}", dir.display()))?;
    let appender = tracing_appender::rolling::never(&dir, "myoteleop.log");
    let (writer, guard) = tracing_appender::non_blocking(appender);
    let filter =
        EnvFilter::try_from_env("MYOTELEOP_LOG").unwrap_or_else(|_| EnvFilter::new("info"));
    tracing_subscriber::fmt()
        .with_writer(writer)
        .with_ansi(false)
        .with_env_filter(filter)
        .try_init()
        .map_err(|e| format!("cannot start logging: {e}"))?;
    Ok(guard)
}
