//! `myoteleop questionnaire`: the SUS and 7-point NASA-TLX answers a participant gave after a
//! task trial, entered from the paper forms (respondent: the participant), or the stored ones
//! listed with their scores.

use anyhow::bail;
use chrono::NaiveDate;
use clap::Args;
use serde::Serialize;

use super::args::OutputFormat;
use crate::paths::DataPaths;
use crate::review::questionnaire::{SUS_ITEMS, SusAnswers, TLX_ITEMS, TlxAnswers, sus_grade};
use crate::store::{QuestionnaireRecord, Respondent, Store};

/// Options of `questionnaire`.
#[derive(Debug, Clone, Args)]
pub struct QuestionnaireArgs {
    /// The participant who answered.
    #[arg(long)]
    pub user: String,
    /// Day of the task trial (default today), YYYY-MM-DD; with --list, only that day.
    #[arg(long, value_parser = super::parse_date, value_name = "YYYY-MM-DD")]
    pub day: Option<NaiveDate>,
    /// The task trial answered about: its number in the day's trials (1 = the day's first), as
    /// `myoteleop live` stored them.
    #[arg(long, required_unless_present = "list")]
    pub trial: Option<u32>,
    /// The ten SUS answers in item order, each 1 (strongly disagree) to 5 (strongly agree),
    /// comma separated, e.g. 4,2,4,2,4,2,4,2,4,2.
    #[arg(long, value_name = "A1,…,A10")]
    pub sus: Option<String>,
    /// The six NASA-TLX answers (mental, physical, temporal, performance, effort, frustration),
    /// each 1–7, comma separated, e.g. 3,2,2,2,3,1.
    #[arg(long, value_name = "A1,…,A6")]
    pub tlx: Option<String>,
    /// List the user's stored questionnaires with their scores instead of storing one.
    #[arg(long, conflicts_with_all = ["trial", "sus", "tlx"])]
    pub list: bool,
    /// Output: a table for people or JSON for programs.
    #[arg(long, value_enum, default_value_t = OutputFormat::Table)]
    pub format: OutputFormat,
}

/// Parses `--sus`: exactly ten answers, each 1–5.
pub fn parse_sus(text: &str) -> Result<SusAnswers, String> {
    let a = parse_answers::<10>("--sus", text, 5, |i| format!("item {i}"))?;
    // every answer is 1–5 already; the constructor is the one rule of what a SUS form is
    SusAnswers::new(a).map_err(|e| format!("--sus: {e}"))
}

/// Parses `--tlx`: exactly six answers in [`TLX_ITEMS`] order, each 1–7.
pub fn parse_tlx(text: &str) -> Result<TlxAnswers, String> {
    let a = parse_answers::<6>("--tlx", text, 7, |i| {
        format!("item {i} ({})", TLX_ITEMS[i - 1].0)
    })?;
    TlxAnswers::new(a).map_err(|e| format!("--tlx: {e}"))
}

/// `N` comma-separated answers `1..=max`; errors name the option, the item (1-based, through
/// `item`) and the value given.
fn parse_answers<const N: usize>(
    flag: &str,
    text: &str,
    max: u8,
    item: impl Fn(usize) -> String,
) -> Result<[u8; N], String> {
    let parts: Vec<&str> = if text.trim().is_empty() {
        Vec::new()
    } else {
        text.split(',').map(str::trim).collect()
    };
    if parts.len() != N {
        let n = parts.len();
        let s = if n == 1 { "" } else { "s" };
        return Err(format!("{flag}: {n} answer{s} given, {N} expected"));
    }
    let mut out = [0u8; N];
    for (i, (slot, p)) in out.iter_mut().zip(&parts).enumerate() {
        let what = item(i + 1);
        if p.is_empty() {
            return Err(format!("{flag} {what}: no answer given (1–{max})"));
        }
        *slot = match p.parse::<u64>() {
            Ok(v) if (1..=u64::from(max)).contains(&v) => v as u8,
            Ok(v) => return Err(format!("{flag} {what}: {v} is not 1–{max}")),
            // digits too many for a u64: a number, just far out of range
            Err(_) if p.bytes().all(|b| b.is_ascii_digit()) => {
                return Err(format!("{flag} {what}: {p} is not 1–{max}"));
            }
            Err(_) => return Err(format!("{flag} {what}: '{p}' is not a number 1–{max}")),
        };
    }
    Ok(out)
}

/// A stored questionnaire with its scores, as printed.
#[derive(Debug, Serialize)]
struct Scored<'a> {
    seq: u32,
    #[serde(flatten)]
    record: &'a QuestionnaireRecord,
    sus_score: Option<f64>,
    sus_grade: Option<&'static str>,
    tlx_median: Option<f64>,
}

impl<'a> Scored<'a> {
    fn new(seq: u32, record: &'a QuestionnaireRecord) -> Self {
        let sus_score = record.sus.map(|s| s.score());
        Scored {
            seq,
            record,
            sus_score,
            sus_grade: sus_score.map(sus_grade),
            tlx_median: record.tlx.map(|t| t.median()),
        }
    }

    fn sus_text(&self) -> String {
        match (self.sus_score, self.sus_grade) {
            (Some(s), Some(g)) => format!("{s:.1} ({g})"),
            _ => "skipped".into(),
        }
    }

    fn tlx_text(&self) -> String {
        self.tlx_median
            .map_or("skipped".into(), |m| format!("{m:.1}"))
    }
}

pub fn run(a: &QuestionnaireArgs, paths: &DataPaths) -> anyhow::Result<()> {
    if a.list {
        return list(a, paths);
    }
    let Some(trial) = a.trial else {
        bail!("--trial: which task trial was answered about is required (1 = the day's first)");
    };
    // the answers are checked before the database is opened: a typo costs nothing
    let sus = a
        .sus
        .as_deref()
        .map(parse_sus)
        .transpose()
        .map_err(anyhow::Error::msg)?;
    let tlx = a
        .tlx
        .as_deref()
        .map(parse_tlx)
        .transpose()
        .map_err(anyhow::Error::msg)?;
    if sus.is_none() && tlx.is_none() {
        bail!(
            "no answers: give --sus (the {} SUS answers), --tlx (the {} NASA-TLX answers) or both",
            SUS_ITEMS.len(),
            TLX_ITEMS.len()
        );
    }
    let store = Store::open(&paths.db)?;
    let date = a.day.unwrap_or_else(|| chrono::Local::now().date_naive());
    let trials = store.task_trials(&a.user, Some(date))?;
    let Some(t) = (trial as usize).checked_sub(1).and_then(|i| trials.get(i)) else {
        bail!(
            "trial {trial} does not exist on {date} (the day has {}{})",
            trials.len(),
            if trial == 0 {
                "; trials count from 1"
            } else {
                ""
            }
        );
    };
    let record = QuestionnaireRecord {
        user: a.user.clone(),
        date,
        at_utc: chrono::Utc::now().to_rfc3339_opts(chrono::SecondsFormat::Secs, true),
        task_trial_seq: Some(trial),
        task: t.task.clone(),
        autonomy: t.autonomy,
        respondent: Respondent::Participant,
        sus,
        tlx,
    };
    let seq = store.add_questionnaire(&record)?;
    let s = Scored::new(seq, &record);
    match a.format {
        OutputFormat::Json => println!("{}", serde_json::to_string_pretty(&s)?),
        OutputFormat::Table => println!(
            "questionnaire {seq} stored for {} on {date} after trial {trial} ({}, {}): SUS {}, NASA-TLX median {}",
            a.user,
            record.task,
            record.autonomy,
            s.sus_text(),
            s.tlx_text()
        ),
    }
    Ok(())
}

fn list(a: &QuestionnaireArgs, paths: &DataPaths) -> anyhow::Result<()> {
    let store = Store::open(&paths.db)?;
    let stored = store.questionnaires_with_seq(&a.user, a.day)?;
    let rows: Vec<Scored> = stored.iter().map(|(seq, q)| Scored::new(*seq, q)).collect();
    match a.format {
        OutputFormat::Json => println!("{}", serde_json::to_string_pretty(&rows)?),
        OutputFormat::Table => {
            if rows.is_empty() {
                println!(
                    "no questionnaires stored for {}{}; enter one with: myoteleop questionnaire --user {} --trial N --sus … --tlx …",
                    a.user,
                    a.day.map(|d| format!(" on {d}")).unwrap_or_default(),
                    a.user
                );
                return Ok(());
            }
            println!(
                "{:<10}  {:>3}  {:>5}  {:<22}  {:<10}  {:<11}  {:<16}  TLX median",
                "date", "seq", "trial", "task", "autonomy", "respondent", "SUS"
            );
            for r in &rows {
                let q = r.record;
                println!(
                    "{:<10}  {:>3}  {:>5}  {:<22}  {:<10}  {:<11}  {:<16}  {}",
                    q.date,
                    r.seq,
                    q.task_trial_seq.map_or("-".into(), |s| s.to_string()),
                    q.task,
                    q.autonomy.name(),
                    q.respondent.name(),
                    r.sus_text(),
                    r.tlx_text()
                );
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sus_answers_parse_and_bad_ones_name_the_item_and_value() {
        assert_eq!(parse_sus("4,2,4,2,4,2,4,2,4,2").unwrap().score(), 75.0);
        assert_eq!(parse_sus(" 3, 3,3 ,3,3,3,3,3,3,3").unwrap().0, [3; 10]);
        assert_eq!(
            parse_sus("4,2,4,2,4,2,4,2,4,2,4").unwrap_err(),
            "--sus: 11 answers given, 10 expected"
        );
        assert_eq!(
            parse_sus("4,2").unwrap_err(),
            "--sus: 2 answers given, 10 expected"
        );
        assert_eq!(
            parse_sus("4,2,9,2,4,2,4,2,4,2").unwrap_err(),
            "--sus item 3: 9 is not 1–5"
        );
        assert_eq!(
            parse_sus("0,2,4,2,4,2,4,2,4,2").unwrap_err(),
            "--sus item 1: 0 is not 1–5"
        );
        assert_eq!(
            parse_sus("4,x,4,2,4,2,4,2,4,2").unwrap_err(),
            "--sus item 2: 'x' is not a number 1–5"
        );
        assert_eq!(
            parse_sus("4,-1,4,2,4,2,4,2,4,2").unwrap_err(),
            "--sus item 2: '-1' is not a number 1–5"
        );
        assert_eq!(
            parse_sus("4,,4,2,4,2,4,2,4,2").unwrap_err(),
            "--sus item 2: no answer given (1–5)"
        );
        // a huge number is out of range, not an overflow
        assert_eq!(
            parse_sus("4,2,4,2,4,2,4,2,4,99999999999999999999").unwrap_err(),
            "--sus item 10: 99999999999999999999 is not 1–5"
        );
        assert_eq!(
            parse_sus(" ").unwrap_err(),
            "--sus: 0 answers given, 10 expected"
        );
        assert_eq!(
            parse_sus("4").unwrap_err(),
            "--sus: 1 answer given, 10 expected"
        );
    }

    #[test]
    fn tlx_answers_parse_in_subscale_order_and_errors_name_the_subscale() {
        let t = parse_tlx("3,2,2,2,3,1").unwrap();
        assert_eq!(t.values(), [3, 2, 2, 2, 3, 1]);
        assert_eq!((t.mental, t.frustration), (3, 1));
        assert_eq!(t.median(), 2.0);
        assert_eq!(
            parse_tlx("3,2,9,2,3,1").unwrap_err(),
            "--tlx item 3 (temporal): 9 is not 1–7"
        );
        assert_eq!(
            parse_tlx("3,2,2,2,3").unwrap_err(),
            "--tlx: 5 answers given, 6 expected"
        );
        assert_eq!(
            parse_tlx("3,2,2,2,3,seven").unwrap_err(),
            "--tlx item 6 (frustration): 'seven' is not a number 1–7"
        );
        // 7 is the top of the TLX scale, though not of the SUS one
        assert!(parse_tlx("7,7,7,7,7,7").is_ok());
    }
}
