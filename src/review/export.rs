//! The review's tables as CSV files, one per table, for analysis outside myoteleop. Every file
//! has its header even when the table is empty, so a script reading it needs no special case;
//! each is written under a temporary name and renamed when complete.

use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use chrono::NaiveDate;
use serde::Serialize;

use super::report::{Headline, ModelFate, Review, phase_name};
use crate::autonomy::Condition;
use crate::signal::Arm;
use crate::store::export::write_atomic;
use crate::store::{ModelId, StoreError, TrainingScope};

/// A file of the export could not be written.
#[derive(Debug, thiserror::Error)]
#[error("{}: {source}", path.display())]
pub struct ExportError {
    pub path: PathBuf,
    #[source]
    pub source: io::Error,
}

/// The files [`write_csv`] writes, in writing order.
pub const FILES: [&str; 11] = [
    "accuracy_by_day.csv",
    "accuracy_by_phase.csv",
    "models.csv",
    "confusion.csv",
    "task_trials.csv",
    "task_trends.csv",
    "autonomy_comparison.csv",
    "motion_tests.csv",
    "recalibrations.csv",
    "questionnaires.csv",
    "questionnaires_by_day.csv",
];

/// `accuracy_by_day.csv`: one row per day and arm.
#[derive(Debug, Serialize)]
pub struct AccuracyCsv {
    pub day: u32,
    pub date: NaiveDate,
    pub phase: &'static str,
    pub arm: Arm,
    pub model_id: Option<ModelId>,
    pub test_accuracy_pct: Option<f64>,
    pub vocabulary_size: Option<usize>,
    pub test_windows: Option<u32>,
    pub models_that_day: usize,
    pub recalibrations: usize,
    /// How the model was chosen (`activated`, `earlier-days-model`, `none-activated`,
    /// `last-trained`: see the review's `Headline`).
    pub headline: Headline,
}

/// `accuracy_by_phase.csv`.
#[derive(Debug, Serialize)]
pub struct PhaseCsv {
    pub phase: &'static str,
    pub arm: Arm,
    pub days: usize,
    pub n: usize,
    pub mean_accuracy_pct: Option<f64>,
    pub sd_accuracy_pct: Option<f64>,
}

/// `models.csv`: every model of every day; `reported` marks the day's headline.
#[derive(Debug, Serialize)]
pub struct ModelCsv {
    pub day: u32,
    pub date: NaiveDate,
    pub arm: Arm,
    pub model_id: ModelId,
    pub scope: TrainingScope,
    pub test_accuracy_pct: Option<f64>,
    pub classes: usize,
    pub test_windows: u32,
    pub created_utc: String,
    pub reported: bool,
    /// What became of it that day (`decoded`, `replaced`, `rolled-back`, `not-activated`);
    /// empty before schema v6 (not logged).
    pub fate: Option<ModelFate>,
}

/// `confusion.csv`: the reported models' matrices, long format.
#[derive(Debug, Serialize)]
pub struct ConfusionCsv {
    pub day: u32,
    pub date: NaiveDate,
    pub arm: Arm,
    pub model_id: ModelId,
    pub true_gesture: &'static str,
    pub predicted_gesture: &'static str,
    pub windows: u32,
}

/// `autonomy_comparison.csv`.
#[derive(Debug, Serialize)]
pub struct AutonomyCsv {
    pub task: String,
    pub condition: Condition,
    pub attempted: usize,
    pub completed: usize,
    pub mean_time_s: Option<f64>,
    pub sd_time_s: Option<f64>,
    pub vs_teleop_s: Option<f64>,
}

/// `questionnaires_by_day.csv`.
#[derive(Debug, Serialize)]
pub struct SurveyDayCsv {
    pub day: u32,
    pub date: NaiveDate,
    pub condition: Condition,
    pub n: usize,
    pub sus_mean: Option<f64>,
    pub sus_grade: Option<&'static str>,
    pub tlx_median: Option<f64>,
    /// `;`-separated.
    pub tasks: String,
}

/// Column names of each file, written first so that an empty table still has them (checked
/// against the row types' fields in the tests).
pub const HEADERS: [&[&str]; 11] = [
    &[
        "day",
        "date",
        "phase",
        "arm",
        "model_id",
        "test_accuracy_pct",
        "vocabulary_size",
        "test_windows",
        "models_that_day",
        "recalibrations",
        "headline",
    ],
    &[
        "phase",
        "arm",
        "days",
        "n",
        "mean_accuracy_pct",
        "sd_accuracy_pct",
    ],
    &[
        "day",
        "date",
        "arm",
        "model_id",
        "scope",
        "test_accuracy_pct",
        "classes",
        "test_windows",
        "created_utc",
        "reported",
        "fate",
    ],
    &[
        "day",
        "date",
        "arm",
        "model_id",
        "true_gesture",
        "predicted_gesture",
        "windows",
    ],
    &[
        "day",
        "date",
        "seq",
        "task",
        "condition",
        "pilot",
        "completed",
        "time_s",
        "mode_switches",
        "switching_time_s",
        "collisions",
        "monitor_interventions",
        "contact_rest_left_s",
        "contact_rest_right_s",
        "ended_by",
    ],
    &[
        "task",
        "condition",
        "n",
        "days",
        "slope_s_per_day",
        "intercept_s",
        "rho",
        "p",
        "first_day",
        "last_day",
    ],
    &[
        "task",
        "condition",
        "attempted",
        "completed",
        "mean_time_s",
        "sd_time_s",
        "vs_teleop_s",
    ],
    &[
        "day",
        "date",
        "at_utc",
        "tested",
        "completed",
        "completion_rate_pct",
        "mean_selection_time_ms",
        "mean_completion_time_ms",
        "mean_realtime_accuracy_pct",
        "left_resting_rest_pct",
        "right_resting_rest_pct",
        "contact_rest_left_s",
        "contact_rest_right_s",
        "test_s",
    ],
    &["day", "date", "at_utc", "reason", "note"],
    &[
        "day",
        "date",
        "at_utc",
        "task",
        "condition",
        "respondent",
        "task_trial_seq",
        "sus_score",
        "sus_grade",
        "tlx_median",
        "tlx_raw_mean",
    ],
    &[
        "day",
        "date",
        "condition",
        "n",
        "sus_mean",
        "sus_grade",
        "tlx_median",
        "tasks",
    ],
];

pub fn accuracy_rows(r: &Review) -> Vec<AccuracyCsv> {
    r.days
        .iter()
        .flat_map(|d| {
            d.arms.iter().map(move |a| AccuracyCsv {
                day: d.index,
                date: d.date,
                phase: phase_name(d.phase),
                arm: a.arm,
                model_id: a.model_id,
                test_accuracy_pct: a.test_accuracy_pct,
                vocabulary_size: a.vocabulary_size,
                test_windows: a
                    .models
                    .iter()
                    .find(|m| Some(m.id) == a.model_id)
                    .map(|m| m.test_windows),
                models_that_day: a.models.len(),
                recalibrations: d.recalibrations.len(),
                headline: a.headline,
            })
        })
        .collect()
}

pub fn phase_rows(r: &Review) -> Vec<PhaseCsv> {
    r.accuracy_by_phase
        .iter()
        .map(|p| PhaseCsv {
            phase: phase_name(Some(p.phase)),
            arm: p.arm,
            days: p.days,
            n: p.accuracy_pct.map_or(0, |m| m.n),
            mean_accuracy_pct: p.accuracy_pct.map(|m| m.mean),
            sd_accuracy_pct: p.accuracy_pct.and_then(|m| m.sd),
        })
        .collect()
}

pub fn model_rows(r: &Review) -> Vec<ModelCsv> {
    let mut out = Vec::new();
    for d in &r.days {
        for a in &d.arms {
            for m in &a.models {
                out.push(ModelCsv {
                    day: d.index,
                    date: d.date,
                    arm: a.arm,
                    model_id: m.id,
                    scope: m.scope,
                    test_accuracy_pct: m.test_accuracy_pct,
                    classes: m.classes,
                    test_windows: m.test_windows,
                    created_utc: m.created_utc.clone(),
                    reported: Some(m.id) == a.model_id,
                    fate: m.fate,
                });
            }
        }
    }
    out
}

/// Cells outside the classes (a matrix that does not match its model) are left out.
pub fn confusion_rows(r: &Review) -> Vec<ConfusionCsv> {
    let mut out = Vec::new();
    for d in &r.days {
        for a in &d.arms {
            let Some(id) = a.model_id else { continue };
            for (t, row) in a.classes.iter().zip(&a.confusion) {
                for (p, &n) in a.classes.iter().zip(row) {
                    out.push(ConfusionCsv {
                        day: d.index,
                        date: d.date,
                        arm: a.arm,
                        model_id: id,
                        true_gesture: t.name(),
                        predicted_gesture: p.name(),
                        windows: n,
                    });
                }
            }
        }
    }
    out
}

pub fn autonomy_rows(r: &Review) -> Vec<AutonomyCsv> {
    r.autonomy
        .iter()
        .map(|a| AutonomyCsv {
            task: a.task.clone(),
            condition: a.condition,
            attempted: a.attempted,
            completed: a.time_s.map_or(0, |m| m.n),
            mean_time_s: a.time_s.map(|m| m.mean),
            sd_time_s: a.time_s.and_then(|m| m.sd),
            vs_teleop_s: a.vs_teleop_s,
        })
        .collect()
}

pub fn survey_day_rows(r: &Review) -> Vec<SurveyDayCsv> {
    r.survey_days
        .iter()
        .map(|s| SurveyDayCsv {
            day: s.day,
            date: s.date,
            condition: s.condition,
            n: s.n,
            sus_mean: s.sus_mean,
            sus_grade: s.sus_grade,
            tlx_median: s.tlx_median,
            tasks: s.tasks.join(";"),
        })
        .collect()
}

/// Writes every table of `review` into `dir` (created if missing); returns the files.
pub fn write_csv(review: &Review, dir: &Path) -> Result<Vec<PathBuf>, ExportError> {
    fs::create_dir_all(dir).map_err(|source| ExportError {
        path: dir.to_path_buf(),
        source,
    })?;
    let motion: Vec<_> = review.days.iter().flat_map(|d| &d.motion_tests).collect();
    let recal: Vec<_> = review.days.iter().flat_map(|d| &d.recalibrations).collect();
    let mut files = Vec::new();
    let mut put = |i: usize, rows: &dyn Fn(&mut csv::Writer<&mut dyn Write>) -> io::Result<()>| {
        let path = dir.join(FILES[i]);
        write_one(&path, HEADERS[i], rows).map_err(|source| ExportError {
            path: path.clone(),
            source,
        })?;
        files.push(path);
        Ok::<(), ExportError>(())
    };
    put(0, &|w| rows_to(w, &accuracy_rows(review)))?;
    put(1, &|w| rows_to(w, &phase_rows(review)))?;
    put(2, &|w| rows_to(w, &model_rows(review)))?;
    put(3, &|w| rows_to(w, &confusion_rows(review)))?;
    put(4, &|w| rows_to(w, &review.trials))?;
    put(5, &|w| rows_to(w, &review.trends))?;
    put(6, &|w| rows_to(w, &autonomy_rows(review)))?;
    put(7, &|w| rows_to(w, &motion))?;
    put(8, &|w| rows_to(w, &recal))?;
    put(9, &|w| rows_to(w, &review.questionnaires))?;
    put(10, &|w| rows_to(w, &survey_day_rows(review)))?;
    Ok(files)
}

fn rows_to<T: Serialize>(w: &mut csv::Writer<&mut dyn Write>, rows: &[T]) -> io::Result<()> {
    for r in rows {
        w.serialize(r)?;
    }
    Ok(())
}

/// Header and rows through the store's atomic writer (temporary name, fsync, rename; the
/// temporary file removed when anything fails).
fn write_one(
    path: &Path,
    header: &[&str],
    rows: &dyn Fn(&mut csv::Writer<&mut dyn Write>) -> io::Result<()>,
) -> io::Result<()> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("table");
    write_atomic(dir, name, |out| {
        let mut w = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(out);
        w.write_record(header)?;
        rows(&mut w)?;
        w.flush()
    })
    .map(|_| ())
    .map_err(|e| match e {
        StoreError::Io { source, .. } => source,
        other => io::Error::other(other.to_string()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::review::report::Records;
    use crate::review::report::tests::records;

    /// The header csv infers from a row's fields.
    fn inferred<T: Serialize>(row: &T) -> Vec<String> {
        let mut w = csv::Writer::from_writer(Vec::new());
        w.serialize(row).unwrap();
        let text = String::from_utf8(w.into_inner().unwrap()).unwrap();
        let first = text.lines().next().unwrap().to_string();
        first.split(',').map(str::to_string).collect()
    }

    #[test]
    fn the_written_headers_are_the_row_types_fields() {
        let r = Review::from_records(records()).unwrap();
        let d = &r.days[2];
        let checks: [Vec<String>; 11] = [
            inferred(&accuracy_rows(&r)[0]),
            inferred(&phase_rows(&r)[0]),
            inferred(&model_rows(&r)[0]),
            inferred(&confusion_rows(&r)[0]),
            inferred(&r.trials[0]),
            inferred(&r.trends[0]),
            inferred(&autonomy_rows(&r)[0]),
            inferred(&d.motion_tests[0]),
            inferred(&r.days[1].recalibrations[0]),
            inferred(&r.questionnaires[0]),
            inferred(&survey_day_rows(&r)[0]),
        ];
        for (i, got) in checks.iter().enumerate() {
            assert_eq!(got, &HEADERS[i], "{}", FILES[i]);
        }
    }

    #[test]
    fn every_table_is_written_with_its_header_even_when_empty() {
        let dir = tempfile::tempdir().unwrap();
        let r = Review::from_records(records()).unwrap();
        let files = write_csv(&r, &dir.path().join("out")).unwrap();
        assert_eq!(files.len(), FILES.len());
        let read = |name: &str| std::fs::read_to_string(dir.path().join("out").join(name)).unwrap();
        let acc = read("accuracy_by_day.csv");
        // 5 days × 2 arms; a day without a model has empty cells
        assert_eq!(acc.lines().count(), 11);
        assert!(
            acc.contains("2026-01-06,exploratory,left,5,62.5,5,40,3,1"),
            "{acc}"
        );
        assert!(
            acc.contains("2026-01-06,exploratory,right,,,,,0,1"),
            "{acc}"
        );
        let conf = read("confusion.csv");
        // 7 reported matrices: 5 of 5 × 5 and 2 of 3 × 3
        assert_eq!(conf.lines().count(), 1 + 5 * 25 + 2 * 9);
        assert!(
            read("task_trends.csv").contains("drink-from-cup,teleop,4,4,-34.0,335.0,-1.0,0.0,1,4")
        );
        assert!(
            read("autonomy_comparison.csv").contains("energy-drink-kitchen,align+room,2,2,517.0,")
        );
        assert!(
            read("questionnaires_by_day.csv")
                .contains("4,2026-01-08,align,2,87.5,excellent,1.5,drink-from-cup")
        );
        // nothing recorded: headers only
        let bare = Review::from_records(Records {
            user: "p02".into(),
            arms: vec![Arm::Left],
            days: records().days,
            ..Records::default()
        })
        .unwrap();
        let empty = dir.path().join("empty");
        write_csv(&bare, &empty).unwrap();
        for (i, f) in FILES.iter().enumerate() {
            let text = std::fs::read_to_string(empty.join(f)).unwrap();
            assert_eq!(text.lines().next().unwrap(), HEADERS[i].join(","), "{f}");
        }
        assert!(!empty.join(".models.csv.tmp").exists());
    }
}
