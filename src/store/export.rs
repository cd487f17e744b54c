//! Export of one user's records to plain files (CSV + JSON) for analysis outside myoteleop.
//!
//! Files land in the output folder only when complete (written to a temporary name, synced,
//! then renamed), so a half-written export never looks finished. The trials and windows are
//! read from one list of committed trials, so the three CSVs agree even if a session is being
//! recorded meanwhile.
//!
//! `questionnaires.csv` holds one row per SUS / NASA-TLX answering with the scores computed
//! here, so an analysis outside needs neither the scoring rules nor a join with the trials.
//!
//! The records that are not tables — task trials with every command, mode change and stop,
//! Motion Tests with their per-gesture results, vocabulary decisions with their matrices,
//! trained models' metadata (not their weights) and donning checks — are JSON Lines, one
//! record per line as the store holds it (the same field names as `profile.json`), with the
//! record's `seq` within its day where other records refer to it (a questionnaire's
//! `task_trial_seq`).

use std::fmt::Write as _;
use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::Store;
use super::error::StoreError;
use super::models::ModelActivation;
use super::questionnaires::QuestionnaireRecord;
use super::records::{CollectionSession, Day, Heatmap, RecalibrationEvent, Trial, User};
use super::schema::{SCHEMA_VERSION, date_text};
use crate::gesture::Gesture;
use crate::signal::{Arm, CHANNELS_PER_ARM};

/// What [`export_user`] wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ExportSummary {
    pub dir: PathBuf,
    pub sessions: usize,
    pub trials: usize,
    pub windows: usize,
    pub questionnaires: usize,
    pub task_trials: usize,
    pub motion_tests: usize,
    /// Every file written, in writing order.
    pub files: Vec<PathBuf>,
}

/// Columns of `trials.csv`.
pub const TRIALS_HEADER: [&str; 23] = [
    "session_id",
    "date",
    "session_seq",
    "protocol",
    "kind",
    "effort_low_pct",
    "effort_high_pct",
    "trial_index",
    "set",
    "rep",
    "gesture",
    "label_left",
    "label_right",
    "effort_pct_mvc_left",
    "effort_pct_mvc_right",
    "in_band",
    "redo_of",
    "marked_for_redo",
    "cue_start_ms",
    "hold_start_ms",
    "hold_end_ms",
    "kept_start_ms",
    "kept_start_sample",
];

/// Columns of `sessions.csv`.
pub const SESSIONS_HEADER: [&str; 17] = [
    "session_id",
    "user",
    "date",
    "seq_in_day",
    "kind",
    "protocol",
    "status",
    "effort_low_pct",
    "effort_high_pct",
    "gestures",
    "planned_trials",
    "committed_trials",
    "started_utc",
    "ended_utc",
    "recording",
    "sample_rate_hz",
    "notes",
];

/// Columns of `questionnaires.csv`: where the answering sits (day, its seq, the task trial's
/// seq), what it was about, the ten SUS answers and score, the six TLX answers and median. A
/// skipped questionnaire leaves its columns empty.
pub const QUESTIONNAIRES_HEADER: [&str; 24] = [
    "date",
    "seq",
    "task_trial_seq",
    "task",
    "autonomy",
    "respondent",
    "sus_1",
    "sus_2",
    "sus_3",
    "sus_4",
    "sus_5",
    "sus_6",
    "sus_7",
    "sus_8",
    "sus_9",
    "sus_10",
    "sus_score",
    "tlx_mental",
    "tlx_physical",
    "tlx_temporal",
    "tlx_performance",
    "tlx_effort",
    "tlx_frustration",
    "tlx_median",
];

/// Columns of `windows.csv`: ids, the cued gesture, then `l0..l127`, `r0..r127` (RMS µV).
pub fn windows_header() -> Vec<String> {
    let mut h: Vec<String> = ["session_id", "trial_index", "window", "gesture"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    for prefix in ["l", "r"] {
        h.extend((0..CHANNELS_PER_ARM).map(|c| format!("{prefix}{c}")));
    }
    h
}

/// `profile.json`: the user, their days, recalibrations and model activation log.
#[derive(Serialize)]
struct ProfileExport<'a> {
    schema_version: u32,
    user: &'a User,
    days: &'a [Day],
    recalibrations: &'a [RecalibrationEvent],
    /// Which model each arm decoded with from which day (schema v6 on).
    model_activations: &'a [ModelActivation],
}

/// A record with its seq within its day, for JSON Lines.
#[derive(Serialize)]
struct WithSeq<'a, T: Serialize> {
    seq: u32,
    #[serde(flatten)]
    record: &'a T,
}

/// The record files, in writing order (JSON Lines; see the module docs).
pub const RECORD_FILES: [&str; 5] = [
    "task_trials.jsonl",
    "motion_tests.jsonl",
    "vocab_decisions.jsonl",
    "models.jsonl",
    "donnings.jsonl",
];

/// Writes `sessions.csv`, `trials.csv`, `windows.csv`, `questionnaires.csv`, `profile.json` and
/// the [`RECORD_FILES`] for `user` into `out_dir` (created if missing). An unknown user is an
/// error naming the id.
pub fn export_user(store: &Store, user: &str, out_dir: &Path) -> Result<ExportSummary, StoreError> {
    let u = store.user(user)?.ok_or_else(|| StoreError::UnknownUser {
        id: user.to_string(),
    })?;
    let days = store.days(user)?;
    let recalibrations = store.recalibrations(user, None)?;
    let model_activations = store.model_activations(user, None)?;
    let questionnaires = store.questionnaires_with_seq(user, None)?;
    let task_trials = store.task_trials_with_seq(user, None)?;
    let motion_tests = store.motion_tests(user, None)?;
    let vocab_decisions = store.vocab_decisions(user, None)?;
    let models = store.models(user, None)?;
    let donnings = store.donnings(user, None)?;
    let mut sessions: Vec<(CollectionSession, Vec<Trial>)> = Vec::new();
    for s in store.sessions(user, None)? {
        let trials = store.trials(s.id)?;
        sessions.push((s, trials));
    }
    create_dir(out_dir)?;
    let mut files = Vec::new();

    files.push(write_atomic(out_dir, "sessions.csv", |w| {
        let mut w = csv::Writer::from_writer(w);
        w.write_record(SESSIONS_HEADER)?;
        for (s, trials) in &sessions {
            let gestures: Vec<&str> = s.gestures.iter().map(|g| g.name()).collect();
            w.write_record([
                s.id.to_string(),
                s.user.clone(),
                date_text(s.date),
                s.seq_in_day.to_string(),
                s.kind.name().to_string(),
                s.protocol.clone(),
                s.status.name().to_string(),
                opt(s.effort_band.map(|b| b.low_pct)),
                opt(s.effort_band.map(|b| b.high_pct)),
                gestures.join(";"),
                s.planned_trials.to_string(),
                trials.len().to_string(),
                s.started_utc.clone(),
                s.ended_utc.clone().unwrap_or_default(),
                s.recording.clone().unwrap_or_default(),
                s.sample_rate_hz.to_string(),
                s.notes.clone(),
            ])?;
        }
        w.flush()
    })?);

    files.push(write_atomic(out_dir, "trials.csv", |w| {
        let mut w = csv::Writer::from_writer(w);
        w.write_record(TRIALS_HEADER)?;
        for (s, trials) in &sessions {
            for t in trials {
                let label = |a: Arm| {
                    t.labels
                        .get(&a)
                        .map(|g| g.name().to_string())
                        .unwrap_or_default()
                };
                let effort = |a: Arm| opt(t.effort_pct_mvc.get(&a).copied());
                w.write_record([
                    s.id.to_string(),
                    date_text(s.date),
                    s.seq_in_day.to_string(),
                    s.protocol.clone(),
                    s.kind.name().to_string(),
                    opt(s.effort_band.map(|b| b.low_pct)),
                    opt(s.effort_band.map(|b| b.high_pct)),
                    t.index.to_string(),
                    t.set.to_string(),
                    t.rep.to_string(),
                    t.gesture.name().to_string(),
                    label(Arm::Left),
                    label(Arm::Right),
                    effort(Arm::Left),
                    effort(Arm::Right),
                    t.in_band.to_string(),
                    opt(t.redo_of),
                    t.marked_for_redo.to_string(),
                    t.cue_start_ms.to_string(),
                    t.hold_start_ms.to_string(),
                    t.hold_end_ms.to_string(),
                    t.kept_start_ms.to_string(),
                    t.kept_start_sample.to_string(),
                ])?;
            }
        }
        w.flush()
    })?);

    let mut windows = 0usize;
    let mut read_error: Option<StoreError> = None;
    let windows_file = write_atomic(out_dir, "windows.csv", |w| {
        let mut w = csv::Writer::from_writer(w);
        w.write_record(windows_header())?;
        let mut buf = String::new();
        for (s, trials) in &sessions {
            for t in trials {
                let heatmaps = match store.trial_windows(s.id, t.index) {
                    Ok(h) => h,
                    Err(e) => {
                        read_error = Some(e);
                        return Err(io::Error::other("reading the windows failed"));
                    }
                };
                for (i, h) in heatmaps.iter().enumerate() {
                    write_window_row(&mut w, &mut buf, s.id, t.index, i, t.gesture, h)?;
                    windows += 1;
                }
            }
        }
        w.flush()
    });
    if let Some(e) = read_error {
        return Err(e);
    }
    files.push(windows_file?);

    files.push(write_atomic(out_dir, "questionnaires.csv", |w| {
        let mut w = csv::Writer::from_writer(w);
        w.write_record(QUESTIONNAIRES_HEADER)?;
        for (seq, q) in &questionnaires {
            w.write_record(questionnaire_row(*seq, q))?;
        }
        w.flush()
    })?);

    files.push(write_atomic(out_dir, "profile.json", |w| {
        let p = ProfileExport {
            schema_version: SCHEMA_VERSION,
            user: &u,
            days: &days,
            recalibrations: &recalibrations,
            model_activations: &model_activations,
        };
        serde_json::to_writer_pretty(&mut *w, &p)?;
        w.write_all(b"\n")
    })?);

    let [tt, mt, vd, md, dn] = RECORD_FILES;
    let with_seq: Vec<WithSeq<'_, _>> = task_trials
        .iter()
        .map(|(seq, record)| WithSeq { seq: *seq, record })
        .collect();
    files.push(write_json_lines(out_dir, tt, &with_seq)?);
    files.push(write_json_lines(out_dir, mt, &motion_tests)?);
    files.push(write_json_lines(out_dir, vd, &vocab_decisions)?);
    files.push(write_json_lines(out_dir, md, &models)?);
    files.push(write_json_lines(out_dir, dn, &donnings)?);

    Ok(ExportSummary {
        dir: out_dir.to_path_buf(),
        sessions: sessions.len(),
        trials: sessions.iter().map(|(_, t)| t.len()).sum(),
        windows,
        questionnaires: questionnaires.len(),
        task_trials: task_trials.len(),
        motion_tests: motion_tests.len(),
        files,
    })
}

/// `records` as JSON Lines into `dir/name`, atomically.
fn write_json_lines<T: Serialize>(
    dir: &Path,
    name: &str,
    records: &[T],
) -> Result<PathBuf, StoreError> {
    write_atomic(dir, name, |w| {
        for r in records {
            serde_json::to_writer(&mut *w, r)?;
            w.write_all(b"\n")?;
        }
        Ok(())
    })
}

/// One `questionnaires.csv` row, in [`QUESTIONNAIRES_HEADER`] order.
fn questionnaire_row(seq: u32, q: &QuestionnaireRecord) -> Vec<String> {
    let mut row = vec![
        date_text(q.date),
        seq.to_string(),
        opt(q.task_trial_seq),
        q.task.clone(),
        q.autonomy.name().to_string(),
        q.respondent.name().to_string(),
    ];
    match &q.sus {
        Some(s) => {
            row.extend(s.0.iter().map(u8::to_string));
            row.push(s.score().to_string());
        }
        None => row.extend(std::iter::repeat_n(String::new(), 11)),
    }
    match &q.tlx {
        Some(t) => {
            row.extend(t.values().iter().map(u8::to_string));
            row.push(t.median().to_string());
        }
        None => row.extend(std::iter::repeat_n(String::new(), 7)),
    }
    row
}

fn write_window_row<W: Write>(
    w: &mut csv::Writer<W>,
    buf: &mut String,
    session: u64,
    trial: u32,
    window: usize,
    gesture: Gesture,
    h: &Heatmap,
) -> io::Result<()> {
    let mut field = |w: &mut csv::Writer<W>, f: std::fmt::Arguments| -> io::Result<()> {
        buf.clear();
        let _ = buf.write_fmt(f);
        w.write_field(buf.as_bytes())?;
        Ok(())
    };
    field(w, format_args!("{session}"))?;
    field(w, format_args!("{trial}"))?;
    field(w, format_args!("{window}"))?;
    w.write_field(gesture.name())?;
    for v in &h.0 {
        // Display of f32 is the shortest text that parses back to the same value: lossless.
        field(w, format_args!("{v}"))?;
    }
    w.write_record(None::<&[u8]>)?;
    Ok(())
}

fn opt<T: ToString>(v: Option<T>) -> String {
    v.map(|v| v.to_string()).unwrap_or_default()
}

fn create_dir(dir: &Path) -> Result<(), StoreError> {
    crate::paths::create_private_dir(dir).map_err(|source| StoreError::Io {
        path: dir.to_path_buf(),
        source,
    })
}

/// Writes `dir/name` through a temporary file in `dir` (0600 on unix), synced then renamed:
/// a failed write never replaces or half-writes an existing file.
pub fn write_atomic(
    dir: &Path,
    name: &str,
    write: impl FnOnce(&mut dyn Write) -> io::Result<()>,
) -> Result<PathBuf, StoreError> {
    let target = dir.join(name);
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let result = (|| -> io::Result<()> {
        let mut o = std::fs::OpenOptions::new();
        o.write(true).create(true).truncate(true);
        #[cfg(unix)]
        std::os::unix::fs::OpenOptionsExt::mode(&mut o, 0o600);
        let mut out = BufWriter::new(o.open(&tmp)?);
        write(&mut out)?;
        let file: File = out.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        std::fs::rename(&tmp, &target)
    })();
    result.map_err(|source| {
        let _ = std::fs::remove_file(&tmp);
        StoreError::Io {
            path: target.clone(),
            source,
        }
    })?;
    Ok(target)
}
