//! Paper 000's evaluation (Tables I–III) on a set of demonstrations.
//!
//! Per user and task the demonstrations in index order are split: the first 60 % (6 of 10)
//! train, the rest (4) test.
//! - **Table I**: one model per user and task, tested on that user's test demos of the task.
//! - **Table II**: one model per user from both tasks' training demos (12), tested on both
//!   tasks' test demos (8).
//! - **Table III**: Table II's user-specific models tested on the *other* user's test set, and
//!   one user-generic model from both users' training sets (24) tested on each user's.
//!
//! Accuracy is the fraction of test samples whose predicted class is the user's mode.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::Serialize;

use super::demo::Demonstration;
use super::svm::{ModeSwitchModel, ModelError, SvmParams, dataset};

/// One cell: a model tested on a set of demonstrations.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Cell {
    /// Whose training data the model was fitted on (`user`, or `generic`).
    pub model: String,
    /// Whose test demonstrations (a user id).
    pub test_user: String,
    /// Tasks of the training and test demonstrations.
    pub tasks: Vec<String>,
    pub train_demos: usize,
    pub train_samples: usize,
    pub test_demos: usize,
    /// Test samples (the paper's "No. of Samples").
    pub samples: usize,
    pub accuracy: f64,
    pub support_vectors: usize,
    pub fit_s: f64,
}

/// The three tables.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Tables {
    pub table1: Vec<Cell>,
    pub table2: Vec<Cell>,
    pub table3: Vec<Cell>,
}

/// The training share of a user's demonstrations of one task: ⌈0.6·n⌉, at least one and
/// leaving at least one to test (6 of 10, as in the paper).
pub fn train_count(n: usize) -> usize {
    if n < 2 {
        return n;
    }
    (n * 6).div_ceil(10).clamp(1, n - 1)
}

struct Split<'a> {
    train: Vec<&'a Demonstration>,
    test: Vec<&'a Demonstration>,
}

fn owned(v: &[&Demonstration]) -> Vec<Demonstration> {
    v.iter().map(|d| (*d).clone()).collect()
}

fn fit(train: &[&Demonstration], params: SvmParams) -> Result<(ModeSwitchModel, f64), ModelError> {
    let (x, y) = dataset(&owned(train));
    let t = std::time::Instant::now();
    let m = ModeSwitchModel::fit_points(&x, &y, params)?;
    Ok((m, t.elapsed().as_secs_f64()))
}

fn cell(
    model: &ModeSwitchModel,
    fit_s: f64,
    model_name: &str,
    test_user: &str,
    train: &[&Demonstration],
    test: &[&Demonstration],
) -> Cell {
    let (x, y) = dataset(&owned(test));
    let mut tasks: Vec<String> = train.iter().chain(test).map(|d| d.task.clone()).collect();
    tasks.sort();
    tasks.dedup();
    Cell {
        model: model_name.to_string(),
        test_user: test_user.to_string(),
        tasks,
        train_demos: train.len(),
        train_samples: model.training_samples(),
        test_demos: test.len(),
        samples: x.len(),
        accuracy: model.accuracy(&x, &y),
        support_vectors: model.support_vectors(),
        fit_s,
    }
}

/// Evaluates Tables I–III. Needs at least two users with two demos per task.
pub fn evaluate(demos: &[Demonstration], params: SvmParams) -> Result<Tables, ModelError> {
    // user → task → demos in index order
    let mut by: BTreeMap<&str, BTreeMap<&str, Vec<&Demonstration>>> = BTreeMap::new();
    for d in demos {
        by.entry(&d.user)
            .or_default()
            .entry(&d.task)
            .or_default()
            .push(d);
    }
    let mut splits: BTreeMap<&str, BTreeMap<&str, Split>> = BTreeMap::new();
    for (user, tasks) in &mut by {
        for (task, ds) in tasks {
            ds.sort_by_key(|d| d.index);
            let k = train_count(ds.len());
            splits.entry(user).or_default().insert(
                task,
                Split {
                    train: ds[..k].to_vec(),
                    test: ds[k..].to_vec(),
                },
            );
        }
    }
    let mut table1 = Vec::new();
    for (user, tasks) in &splits {
        for s in tasks.values() {
            let (m, t) = fit(&s.train, params)?;
            table1.push(cell(&m, t, user, user, &s.train, &s.test));
        }
    }
    let mut table2 = Vec::new();
    let mut user_models = Vec::new();
    let mut all_train = Vec::new();
    for (user, tasks) in &splits {
        let train: Vec<_> = tasks.values().flat_map(|s| s.train.clone()).collect();
        let test: Vec<_> = tasks.values().flat_map(|s| s.test.clone()).collect();
        let (m, t) = fit(&train, params)?;
        table2.push(cell(&m, t, user, user, &train, &test));
        all_train.extend(train.iter().copied());
        user_models.push((*user, m, t, train, test));
    }
    let mut table3 = Vec::new();
    for (user, m, t, train, _) in &user_models {
        for (other, _, _, _, test) in &user_models {
            if other != user {
                table3.push(cell(m, *t, user, other, train, test));
            }
        }
    }
    if user_models.len() >= 2 {
        let (g, t) = fit(&all_train, params)?;
        for (user, _, _, _, test) in &user_models {
            table3.push(cell(&g, t, "generic", user, &all_train, test));
        }
    }
    Ok(Tables {
        table1,
        table2,
        table3,
    })
}

/// The tables as text, laid out like the paper's.
pub fn render(t: &Tables) -> String {
    let mut s = String::new();
    let row = |s: &mut String, title: &str, cells: &[Cell], head: &dyn Fn(&Cell) -> String| {
        let _ = writeln!(s, "{title}");
        let _ = write!(s, "  {:<22}", "");
        for c in cells {
            let _ = write!(s, "{:>24}", head(c));
        }
        let _ = write!(s, "\n  {:<22}", "No. of test samples");
        for c in cells {
            let _ = write!(s, "{:>24}", c.samples);
        }
        let _ = write!(s, "\n  {:<22}", "Accuracy");
        for c in cells {
            let _ = write!(s, "{:>23.2}%", 100.0 * c.accuracy);
        }
        let _ = write!(s, "\n  {:<22}", "train demos / samples");
        for c in cells {
            let _ = write!(
                s,
                "{:>24}",
                format!("{} / {}", c.train_demos, c.train_samples)
            );
        }
        let _ = writeln!(s, "\n");
    };
    row(
        &mut s,
        "Table I: control mode prediction (per user and task)",
        &t.table1,
        &|c| format!("{} {}", c.test_user, c.tasks.join("+")),
    );
    row(
        &mut s,
        "Table II: generalisation across tasks",
        &t.table2,
        &|c| c.test_user.clone(),
    );
    row(
        &mut s,
        "Table III: generalisation across users",
        &t.table3,
        &|c| {
            if c.model == "generic" {
                format!("generic → {}", c.test_user)
            } else {
                format!("{} → {}", c.model, c.test_user)
            }
        },
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::autonomy::modeswitch::demonstrator::simulated_set;

    #[test]
    fn the_split_is_six_of_ten() {
        assert_eq!(train_count(10), 6);
        assert_eq!(train_count(5), 3);
        assert_eq!(train_count(2), 1);
        assert_eq!(train_count(1), 1);
    }

    #[test]
    fn tables_have_the_papers_cells_and_beat_chance() {
        let demos = simulated_set(5, 3, 10.0);
        let t = evaluate(&demos, SvmParams::default()).unwrap();
        assert_eq!(t.table1.len(), 4);
        assert_eq!(t.table2.len(), 2);
        assert_eq!(t.table3.len(), 4);
        for c in t.table1.iter().chain(&t.table2) {
            assert!(c.accuracy > 0.6, "{c:?}");
            assert_eq!(c.test_user, c.model);
        }
        assert_eq!(t.table3[0].model, "sim-user1");
        assert_eq!(t.table3[0].test_user, "sim-user2");
        assert_eq!(t.table3[2].model, "generic");
        assert_eq!(t.table3[2].samples, t.table2[0].samples);
        assert!(render(&t).contains("Table III"));
    }
}
