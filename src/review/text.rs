//! The review's tables as aligned text, shared by `myoteleop review` and the TUI's review
//! screen so both show the same columns, units and "—" for missing values.

use std::fmt::Write as _;

use super::report::{ArmDay, Headline, Review, dash, phase_name, reason_name};
use super::statistics::MeanSd;

/// A titled table of text cells.
#[derive(Debug, Clone, PartialEq)]
pub struct TextTable {
    pub title: String,
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

impl TextTable {
    fn new(title: &str, header: &[&str], rows: Vec<Vec<String>>) -> TextTable {
        TextTable {
            title: title.into(),
            header: header.iter().map(|h| h.to_string()).collect(),
            rows,
        }
    }

    /// Header then rows, each column padded to its widest cell, two spaces apart.
    pub fn lines(&self) -> Vec<String> {
        let mut width: Vec<usize> = self.header.iter().map(|h| h.chars().count()).collect();
        for r in &self.rows {
            for (w, c) in width.iter_mut().zip(r) {
                *w = (*w).max(c.chars().count());
            }
        }
        let line = |cells: &[String]| {
            let mut s = String::new();
            for (c, w) in cells.iter().zip(&width) {
                s.push_str(c);
                s.push_str(&" ".repeat(w - c.chars().count() + 2));
            }
            s.trim_end().to_string()
        };
        std::iter::once(line(&self.header))
            .chain(self.rows.iter().map(|r| line(r)))
            .collect()
    }
}

/// `mean ± sd` (just the mean for one value), or "—".
pub fn mean_sd(m: Option<MeanSd>, decimals: usize) -> String {
    match m {
        Some(MeanSd {
            mean, sd: Some(sd), ..
        }) => format!("{mean:.decimals$} ± {sd:.decimals$}"),
        Some(m) => format!("{:.decimals$}", m.mean),
        None => "—".into(),
    }
}

/// A per-arm pair as "left / right" with one decimal ("—" where not counted).
fn left_right(left: Option<f64>, right: Option<f64>) -> String {
    format!("{} / {}", dash(left, 1), dash(right, 1))
}

/// An arm's accuracy on a day with its class count, or "—" with why when the day has none.
pub fn accuracy_cell(a: Option<&ArmDay>) -> String {
    let Some(a) = a else {
        return "—".into();
    };
    match (a.test_accuracy_pct, a.vocabulary_size) {
        (Some(acc), Some(k)) => format!("{acc:.1} ({k} classes)"),
        _ => match a.headline {
            Headline::EarlierDaysModel => "— (earlier day's model)".into(),
            Headline::NoneActivated if !a.models.is_empty() => "— (none activated)".into(),
            _ => "—".into(),
        },
    }
}

/// What the accuracy table's headline models are, from the rules its days used.
fn accuracy_title(r: &Review) -> String {
    let rules: Vec<Headline> = r
        .days
        .iter()
        .flat_map(|d| d.arms.iter().map(|a| a.headline))
        .collect();
    let old = rules
        .iter()
        .filter(|&&h| h == Headline::LastTrained)
        .count();
    let what = if old == 0 {
        "the model each day last activated"
    } else if old == rules.len() {
        "the day's last model trained on its own data: activations were not logged"
    } else {
        "the model each day last activated; before an arm's first logged activation, the \
         day's last model trained on its own data"
    };
    format!("Held-out accuracy per day, % ({what})")
}

pub fn accuracy(r: &Review) -> TextTable {
    let mut header = vec!["day", "date", "phase"];
    header.extend(r.arms.iter().map(|a| a.name()));
    header.extend(["recalibrations", "Motion Tests", "task trials"]);
    let rows = r
        .days
        .iter()
        .map(|d| {
            let mut row = vec![
                d.index.to_string(),
                d.date.to_string(),
                phase_name(d.phase).to_string(),
            ];
            row.extend(r.arms.iter().map(|&a| accuracy_cell(d.arm(a))));
            row.extend([
                d.recalibrations.len().to_string(),
                d.motion_tests.len().to_string(),
                d.task_trials.to_string(),
            ]);
            row
        })
        .collect();
    TextTable::new(&accuracy_title(r), &header, rows)
}

pub fn phases(r: &Review) -> TextTable {
    let rows = r
        .accuracy_by_phase
        .iter()
        .map(|p| {
            vec![
                phase_name(Some(p.phase)).to_string(),
                p.arm.name().to_string(),
                mean_sd(p.accuracy_pct, 1),
                format!("{} of {}", p.accuracy_pct.map_or(0, |m| m.n), p.days),
            ]
        })
        .collect();
    TextTable::new(
        "Accuracy per phase, % (mean ± sd over the phase's days with a model)",
        &["phase", "arm", "accuracy", "days"],
        rows,
    )
}

/// Days on which an arm has more than one model (retrained, or both scopes).
pub fn several_models(r: &Review) -> TextTable {
    let rows = r
        .days
        .iter()
        .flat_map(|d| d.arms.iter().map(move |a| (d, a)))
        .filter(|(_, a)| a.models.len() > 1)
        .map(|(d, a)| {
            let list: Vec<String> = a
                .models
                .iter()
                .map(|m| {
                    let mark = match (Some(m.id) == a.model_id, m.fate) {
                        (true, _) => " (reported)".to_string(),
                        (false, Some(f)) => format!(" ({})", f.name()),
                        (false, None) => String::new(),
                    };
                    format!(
                        "#{} {} {}{mark}",
                        m.id,
                        m.scope.name(),
                        dash(m.test_accuracy_pct, 1)
                    )
                })
                .collect();
            vec![
                d.index.to_string(),
                a.arm.name().to_string(),
                list.join(", "),
            ]
        })
        .collect();
    TextTable::new(
        "Days with several models",
        &["day", "arm", "models (id, scope, accuracy %)"],
        rows,
    )
}

pub fn vocabulary(r: &Review) -> TextTable {
    let rows = r
        .days
        .iter()
        .flat_map(|d| d.vocab_decisions.iter().map(move |v| (d, v)))
        .map(|(d, v)| {
            let chosen: Vec<&str> = v.chosen.iter().map(|g| g.name()).collect();
            vec![
                d.index.to_string(),
                v.arm.name().to_string(),
                v.size.to_string(),
                chosen.join(", "),
                v.override_reason.clone().unwrap_or_else(|| "—".into()),
            ]
        })
        .collect();
    TextTable::new(
        "Vocabulary decisions",
        &["day", "arm", "size", "gestures", "override reason"],
        rows,
    )
}

/// The matrix of one arm's reported model: short gesture names, rows true, columns
/// predicted; cells beyond the classes (a mismatched matrix) are not shown.
pub fn confusion(a: &ArmDay) -> Vec<String> {
    let mut out = Vec::new();
    let mut head = format!("{:>7}", "");
    for g in &a.classes {
        let _ = write!(head, "{:>7}", g.short_name());
    }
    out.push(head);
    for (g, row) in a.classes.iter().zip(&a.confusion) {
        let mut line = format!("{:>7}", g.short_name());
        for v in row.iter().take(a.classes.len()) {
            let _ = write!(line, "{v:>7}");
        }
        out.push(line);
    }
    out
}

pub fn recalibrations(r: &Review) -> TextTable {
    let rows = r
        .days
        .iter()
        .flat_map(|d| &d.recalibrations)
        .map(|e| {
            vec![
                e.day.to_string(),
                e.date.to_string(),
                e.at_utc.clone(),
                reason_name(e.reason).to_string(),
                e.note.clone(),
            ]
        })
        .collect();
    TextTable::new(
        "Recalibrations",
        &["day", "date", "at (UTC)", "reason", "note"],
        rows,
    )
}

pub fn motion_tests(r: &Review) -> TextTable {
    let rows = r
        .days
        .iter()
        .flat_map(|d| &d.motion_tests)
        .map(|m| {
            vec![
                m.day.to_string(),
                m.date.to_string(),
                format!("{} of {}", m.completed, m.tested),
                format!("{:.0}", m.completion_rate_pct),
                dash(m.mean_selection_time_ms, 0),
                dash(m.mean_completion_time_ms, 0),
                format!("{:.1}", m.mean_realtime_accuracy_pct),
                left_right(m.left_resting_rest_pct, m.right_resting_rest_pct),
                left_right(m.contact_rest_left_s, m.contact_rest_right_s),
            ]
        })
        .collect();
    TextTable::new(
        "Motion Tests",
        &[
            "day",
            "date",
            "completed",
            "rate %",
            "selection ms",
            "completion ms",
            "accuracy %",
            "idle arm rest L / R %",
            "held at rest L / R s",
        ],
        rows,
    )
}

pub fn trials(r: &Review) -> TextTable {
    let rows = r
        .trials
        .iter()
        .map(|t| {
            vec![
                t.day.to_string(),
                t.seq.to_string(),
                t.task.clone(),
                t.condition.to_string(),
                if t.completed { "yes" } else { "no" }.into(),
                format!("{:.1}", t.time_s),
                t.mode_switches.to_string(),
                t.collisions.to_string(),
                left_right(t.contact_rest_left_s, t.contact_rest_right_s),
                // last: the reason can be long, and the figures stay in view before it
                match (&t.ended_by, t.completed) {
                    (Some(e), _) => e.clone(),
                    (None, false) => "ended".into(),
                    (None, true) => String::new(),
                },
            ]
        })
        .collect();
    TextTable::new(
        "Task trials",
        &[
            "day",
            "#",
            "task",
            "condition",
            "completed",
            "time s",
            "switches",
            "collisions",
            "held at rest L / R s",
            "ended by",
        ],
        rows,
    )
}

pub fn trends(r: &Review) -> TextTable {
    let rows = r
        .trends
        .iter()
        .map(|t| {
            vec![
                t.task.clone(),
                t.condition.to_string(),
                t.n.to_string(),
                format!("{}–{}", t.first_day, t.last_day),
                dash(t.slope_s_per_day, 1),
                dash(t.rho, 2),
                dash(t.p, 3),
            ]
        })
        .collect();
    TextTable::new(
        "Task time trends (completed trials; least squares over the day index)",
        &["task", "condition", "n", "days", "s/day", "ρ", "p"],
        rows,
    )
}

pub fn autonomy(r: &Review) -> TextTable {
    let rows = r
        .autonomy
        .iter()
        .map(|a| {
            vec![
                a.task.clone(),
                a.condition.to_string(),
                mean_sd(a.time_s, 0),
                a.time_s.map_or(0, |m| m.n).to_string(),
                a.attempted.to_string(),
                a.vs_teleop_s
                    .map_or_else(|| "—".into(), |d| format!("{d:+.0}")),
            ]
        })
        .collect();
    TextTable::new(
        "Teleoperation vs shared autonomy (completed trials, s)",
        &["task", "condition", "mean ± sd", "n", "tried", "vs teleop"],
        rows,
    )
}

pub fn survey_days(r: &Review) -> TextTable {
    let rows = r
        .survey_days
        .iter()
        .map(|s| {
            vec![
                s.day.to_string(),
                s.condition.to_string(),
                s.n.to_string(),
                dash(s.sus_mean, 1),
                s.sus_grade.unwrap_or("—").to_string(),
                dash(s.tlx_median, 1),
                s.tasks.join(", "),
            ]
        })
        .collect();
    TextTable::new(
        "Questionnaires per day and condition (mean SUS 0–100, median NASA-TLX 1–7)",
        &["day", "condition", "n", "SUS", "grade", "TLX", "tasks"],
        rows,
    )
}

pub fn questionnaires(r: &Review) -> TextTable {
    let rows = r
        .questionnaires
        .iter()
        .map(|q| {
            vec![
                q.day.to_string(),
                q.task.clone(),
                q.condition.to_string(),
                dash(q.sus_score, 1),
                q.sus_grade.unwrap_or("—").to_string(),
                dash(q.tlx_median, 1),
            ]
        })
        .collect();
    TextTable::new(
        "Questionnaires",
        &["day", "task", "condition", "SUS", "grade", "TLX median"],
        rows,
    )
}

/// The whole review as readable sections, for `myoteleop review`.
pub fn render(r: &Review) -> String {
    let mut o = String::new();
    let span = match (r.days.first(), r.days.last()) {
        (Some(a), Some(b)) => format!("{} to {}", a.date, b.date),
        _ => String::new(),
    };
    let arms: Vec<&str> = r.arms.iter().map(|a| a.name()).collect();
    let _ = writeln!(
        o,
        "Review of {}: {} study days, {span}; arms {}",
        r.user,
        r.days.len(),
        arms.join(", ")
    );
    if let Some(b) = r.phase_boundary() {
        let _ = writeln!(o, "Standardized phase from day {b}.");
    }
    if !r.undeclared_dates.is_empty() {
        let dates: Vec<String> = r.undeclared_dates.iter().map(|d| d.to_string()).collect();
        let _ = writeln!(
            o,
            "Records on dates that are not study days (phase unknown): {}; declare them with `myoteleop day --user {} --date DATE --phase …`",
            dates.join(", "),
            r.user
        );
    }
    let section = |o: &mut String, t: TextTable, always: bool| {
        if t.rows.is_empty() && !always {
            return;
        }
        let _ = writeln!(o, "\n{}", t.title);
        if t.rows.is_empty() {
            o.push_str("  none\n");
        }
        for l in t.lines().iter().filter(|_| !t.rows.is_empty()) {
            let _ = writeln!(o, "  {l}");
        }
    };
    section(&mut o, accuracy(r), true);
    section(&mut o, phases(r), true);
    section(&mut o, several_models(r), false);
    section(&mut o, vocabulary(r), false);
    let _ = writeln!(
        o,
        "\nConfusion matrices of the reported models (rows true, columns predicted)"
    );
    let mut any = false;
    for d in &r.days {
        for a in d.arms.iter().filter(|a| a.model_id.is_some()) {
            any = true;
            let _ = writeln!(
                o,
                "  day {} {} arm, model {}",
                d.index,
                a.arm.name(),
                a.model_id.unwrap_or_default()
            );
            for l in confusion(a) {
                let _ = writeln!(o, "  {l}");
            }
        }
    }
    if !any {
        o.push_str("  none\n");
    }
    section(&mut o, recalibrations(r), true);
    section(&mut o, motion_tests(r), true);
    section(&mut o, trials(r), true);
    section(&mut o, trends(r), true);
    section(&mut o, autonomy(r), true);
    section(&mut o, survey_days(r), true);
    section(&mut o, questionnaires(r), true);
    o
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::review::report::tests::records;

    #[test]
    fn the_text_shows_days_dashes_and_the_tables() {
        let r = Review::from_records(records()).unwrap();
        let text = render(&r);
        for want in [
            "Review of p01: 5 study days, 2026-01-05 to 2026-01-09",
            "Standardized phase from day 3.",
            "not study days (phase unknown): 2026-01-09",
            "62.5 (5 classes)",
            "#3 today 87.5, #5 today 62.5 (reported), #6 cumulative 93.8",
            "sleeve-shift",
            "-34.0",
            "517 ± 62",
            "-221",
            "87.5  excellent",
            "held at rest L / R s",
            "ended by",
            "0.0 / 12.4",
            "0.0 / 7.5",
        ] {
            assert!(text.contains(want), "{want} missing:\n{text}");
        }
        // an unfinished trial: its figures, then why it ended, last
        let stopped = text.lines().find(|l| l.contains("0.0 / 12.4")).unwrap();
        assert!(stopped.trim_end().ends_with("time limit"), "{stopped}");
        assert!(stopped.contains(" no "), "{stopped}");
        // day 2 has no right model
        let day2 = text
            .lines()
            .find(|l| l.contains("2026-01-06  exploratory"))
            .unwrap();
        assert!(day2.contains('—'), "{day2}");
        let t = accuracy(&r);
        let lines = t.lines();
        // aligned: every row starts its date column where the header's starts
        let col = lines[0].find("date").unwrap();
        assert!(lines[1..].iter().all(|l| l[col..].starts_with("2026-")));
    }
}
