//! Helpers shared by the integration tests that run real collection sessions.

use std::path::{Path, PathBuf};

/// A path inside the repository.
pub fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

/// The shipped protocol `sessions/{name}` with short phases (cue 0.5 s, hold 1.5 s keeping
/// 1 s, rest 0.5 s) and `sets` sets of `reps` repetitions, written into `dir`: a session of
/// seconds, with the shipped plan's gestures and order.
pub fn quick_protocol(dir: &Path, name: &str, sets: u32, reps: u32) -> PathBuf {
    let text = std::fs::read_to_string(repo(&format!("sessions/{name}"))).unwrap();
    let text: String = text
        .lines()
        .map(|line| match line.split_once(" = ") {
            Some(("cue_s", _)) => "cue_s = 0.5".to_string(),
            Some(("hold_s", _)) => "hold_s = 1.5".to_string(),
            Some(("keep_s", _)) => "keep_s = 1.0".to_string(),
            Some(("rest_s", _)) => "rest_s = 0.5".to_string(),
            Some(("sets", _)) => format!("sets = {sets}"),
            Some(("repetitions", _)) => format!("repetitions = {reps}"),
            _ => line.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n");
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}
