//! The `myoteleop` binary: parse the command line, start logging, run, and turn any error into
//! one line on stderr and a non-zero exit code.

use std::process::ExitCode;

use clap::Parser;
use myoteleop::cli::{Cli, init_logging, run};
use myoteleop::paths::DataPaths;

fn main() -> ExitCode {
    // a closed pipe (`myoteleop … | head`) ends the process quietly, as for any Unix tool,
    // instead of a panic in println!
    #[cfg(unix)]
    // SAFETY: setting a signal's disposition to the default before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    let paths = match DataPaths::resolve(cli.db.as_deref()) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("myoteleop: {e:#}");
            return ExitCode::FAILURE;
        }
    };
    let _log_guard = match init_logging(&paths) {
        Ok(g) => Some(g),
        Err(reason) => {
            eprintln!("myoteleop: warning: {reason}; continuing without a log file");
            None
        }
    };
    match run(cli, &paths) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let reason = one_line(&e);
            tracing::error!(error = %reason, "command failed");
            eprintln!("myoteleop: {reason}");
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes on one line, leaving out a cause whose text an outer message
/// already quotes (typed errors here name their cause in their own message).
fn one_line(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if out.contains(&text) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&text);
    }
    out
}
