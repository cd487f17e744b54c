//! Which classifier decodes each arm, chosen by name (`--classifier`), and building it from the
//! user's stored data: the active trained CNN of each arm, or the centroid baseline.

use std::collections::BTreeMap;
use std::fmt;
use std::str::FromStr;

use chrono::NaiveDate;

use super::centroid::{CentroidClassifier, CentroidError};
use super::classifier::GestureClassifier;
use super::dataset::training_trials;
use super::trained::{LoadModelError, TrainedModel};
use crate::gesture::Gesture;
use crate::signal::Arm;
use crate::store::{Store, StoreError, TrainingScope, User};

/// The classifiers a live loop can run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ClassifierChoice {
    /// Each arm's active trained CNN ([`TrainedModel`]): what live control decodes with.
    Cnn,
    /// [`CentroidClassifier`], fitted on the day's collection windows.
    Centroid,
}

impl ClassifierChoice {
    pub const ALL: [ClassifierChoice; 2] = [ClassifierChoice::Cnn, ClassifierChoice::Centroid];

    pub fn name(self) -> &'static str {
        match self {
            ClassifierChoice::Cnn => "cnn",
            ClassifierChoice::Centroid => "centroid",
        }
    }
}

impl fmt::Display for ClassifierChoice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for ClassifierChoice {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        ClassifierChoice::ALL
            .into_iter()
            .find(|c| c.name() == s.trim())
            .ok_or_else(|| {
                let names: Vec<&str> = ClassifierChoice::ALL.iter().map(|c| c.name()).collect();
                format!(
                    "unknown classifier '{s}'; choose one of: {}",
                    names.join(", ")
                )
            })
    }
}

/// Why no classifier could be built.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    #[error("no user '{0}' in the database; create one with `myoteleop user create`")]
    NoUser(String),
    #[error(
        "user {user} has no collection data on {date}; run `myoteleop collect --user {user} --protocol sessions/daily-calibration.toml` that day first"
    )]
    NoCollection { user: String, date: NaiveDate },
    #[error("cannot fit the {choice} classifier: {source}")]
    Fit {
        choice: ClassifierChoice,
        source: CentroidError,
    },
    #[error(
        "user {user} has no active {} arm model; train one with `myoteleop train --user {user}` (or use --classifier centroid)",
        arm.name()
    )]
    NoModel { user: String, arm: Arm },
    /// The arm's active model was trained for other gestures than the arm's vocabulary (the
    /// vocabulary changed since, or an older model was activated): it would decode gestures
    /// the mapping does not expect and miss ones it does.
    #[error(
        "the {} arm's active model {model_id} decodes {model_classes}, but {user}'s {} arm \
         vocabulary is {vocabulary}: train models for this vocabulary (`myoteleop train --user \
         {user}`) or activate one trained for it (`myoteleop model list --user {user}`)",
        arm.name(),
        arm.name()
    )]
    VocabularyMismatch {
        user: String,
        arm: Arm,
        model_id: u64,
        model_classes: String,
        vocabulary: String,
    },
    #[error(transparent)]
    Load(#[from] LoadModelError),
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// One classifier per arm of the user, and what each is (for the stored record).
pub struct BuiltClassifiers {
    pub per_arm: BTreeMap<Arm, Box<dyn GestureClassifier>>,
    pub description: BTreeMap<Arm, String>,
}

impl fmt::Debug for BuiltClassifiers {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("BuiltClassifiers")
            .field("description", &self.description)
            .finish_non_exhaustive()
    }
}

/// Labelled windows of each arm: what the arm did, and its 128 RMS values in µV.
pub type ArmWindows = BTreeMap<Arm, Vec<(Gesture, Vec<f32>)>>;

/// Every kept window of the user's collection and targeted re-collection sessions of `date`,
/// per arm, labelled with what that arm did in the trial.
pub fn collection_windows(
    store: &Store,
    user: &User,
    date: NaiveDate,
) -> Result<ArmWindows, StoreError> {
    let mut out = ArmWindows::new();
    for st in training_trials(store, &user.id, date, TrainingScope::Today)? {
        for (arm, g) in &st.trial.labels {
            let list = out.entry(*arm).or_default();
            for w in &st.windows {
                if let Some(v) = w.0.get(arm.channels()) {
                    list.push((*g, v.to_vec()));
                }
            }
        }
    }
    Ok(out)
}

/// Builds `choice` for every arm of `user` from the data of `date`.
pub fn build_classifiers(
    choice: ClassifierChoice,
    store: &Store,
    user_id: &str,
    date: NaiveDate,
) -> Result<BuiltClassifiers, BuildError> {
    let user = store
        .user(user_id)?
        .ok_or_else(|| BuildError::NoUser(user_id.to_string()))?;
    match choice {
        ClassifierChoice::Cnn => {
            let mut models = store.active_models(&user.id)?;
            let mut per_arm: BTreeMap<Arm, Box<dyn GestureClassifier>> = BTreeMap::new();
            let mut description = BTreeMap::new();
            for arm in user.vocabulary.keys() {
                let (record, weights) = models.remove(arm).ok_or_else(|| BuildError::NoModel {
                    user: user.id.clone(),
                    arm: *arm,
                })?;
                let vocabulary = &user.vocabulary[arm];
                let same = record.classes.len() == vocabulary.len()
                    && record.classes.iter().all(|g| vocabulary.contains(g));
                if !same {
                    return Err(BuildError::VocabularyMismatch {
                        user: user.id.clone(),
                        arm: *arm,
                        model_id: record.id,
                        model_classes: Gesture::list(&record.classes),
                        vocabulary: Gesture::list(vocabulary),
                    });
                }
                let m = TrainedModel::from_stored(&record, &weights)?;
                description.insert(
                    *arm,
                    format!(
                        "cnn model {} ({}, {:.1} % held-out)",
                        record.id,
                        record.date,
                        100.0 * record.metrics.test_accuracy
                    ),
                );
                per_arm.insert(*arm, Box::new(m));
            }
            Ok(BuiltClassifiers {
                per_arm,
                description,
            })
        }
        ClassifierChoice::Centroid => {
            let windows = collection_windows(store, &user, date)?;
            if windows.values().all(|w| w.is_empty()) {
                return Err(BuildError::NoCollection {
                    user: user.id.clone(),
                    date,
                });
            }
            let mut per_arm: BTreeMap<Arm, Box<dyn GestureClassifier>> = BTreeMap::new();
            let mut description = BTreeMap::new();
            for (arm, classes) in &user.vocabulary {
                let data = windows.get(arm).map(Vec::as_slice).unwrap_or_default();
                let c = CentroidClassifier::fit(
                    *arm,
                    classes,
                    data.iter().map(|(g, w)| (*g, w.as_slice())),
                )
                .map_err(|source| BuildError::Fit { choice, source })?;
                description.insert(*arm, format!("{} from {date}", c.describe()));
                per_arm.insert(*arm, Box::new(c));
            }
            Ok(BuiltClassifiers {
                per_arm,
                description,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_and_unknown_ones_list_the_choices() {
        assert_eq!("centroid".parse(), Ok(ClassifierChoice::Centroid));
        assert_eq!("cnn".parse(), Ok(ClassifierChoice::Cnn));
        assert_eq!(
            "svm".parse::<ClassifierChoice>().unwrap_err(),
            "unknown classifier 'svm'; choose one of: cnn, centroid"
        );
    }
}
