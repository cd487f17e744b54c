//! One arm's labelled training data, read from the store: every kept window of the collection
//! sessions of the chosen days, with the trial it came from, in time order.
//!
//! Which sessions count: cue-based collection and targeted re-collection (MVC and screening
//! sessions are calibration, not training data), completed or aborted — an aborted session's
//! committed trials are as good as a completed one's. A trial whose label for this arm is not in
//! the arm's vocabulary (the vocabulary changed since) is skipped and counted.

use chrono::NaiveDate;

use crate::gesture::Gesture;
use crate::signal::{Arm, CHANNELS_PER_ARM};
use crate::store::{
    Heatmap, Normalisation, NormalisationSource, SessionId, SessionKind, Store, StoreError,
    TrainingScope, Trial, User,
};

/// One trial's windows for one arm.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialWindows {
    /// The trial's day.
    pub date: NaiveDate,
    pub session: SessionId,
    pub trial: u32,
    /// Index into the arm's class list.
    pub class: u32,
    /// The gesture the trial cued (the class is rest when the cue was the other arm's only), so
    /// that the held-out split takes the final trials of each cued gesture.
    pub cue: Gesture,
    /// `n × 128` RMS values, µV.
    pub windows_uv: Vec<f32>,
}

impl TrialWindows {
    /// Number of 40 ms windows.
    pub fn len(&self) -> usize {
        self.windows_uv.len() / CHANNELS_PER_ARM
    }

    pub fn is_empty(&self) -> bool {
        self.windows_uv.is_empty()
    }
}

/// Everything one arm's model trains and is evaluated on.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmDataset {
    pub arm: Arm,
    /// Output classes in order (the arm's vocabulary).
    pub classes: Vec<Gesture>,
    /// The day the model is for.
    pub date: NaiveDate,
    /// Trials in time order: by day, then session, then trial index.
    pub trials: Vec<TrialWindows>,
    pub sessions: Vec<SessionId>,
    /// Trials skipped because their label is not in `classes`.
    pub skipped_trials: usize,
}

impl ArmDataset {
    /// Total windows.
    pub fn windows(&self) -> usize {
        self.trials.iter().map(TrialWindows::len).sum()
    }

    /// Windows per class.
    pub fn windows_per_class(&self) -> Vec<usize> {
        let mut n = vec![0; self.classes.len()];
        for t in &self.trials {
            n[t.class as usize] += t.len();
        }
        n
    }
}

/// Why there is nothing to train on.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error("no user '{0}' in the database")]
    UnknownUser(String),
    #[error("user '{user}' has no {} arm vocabulary (arms in use: {arms})", arm.name())]
    NoVocabulary {
        user: String,
        arm: Arm,
        arms: String,
    },
    #[error(
        "user '{user}' has no collection trials on {date} for the {} arm: run a calibration session first",
        arm.name()
    )]
    NoData {
        user: String,
        date: NaiveDate,
        arm: Arm,
    },
    #[error(
        "the {} arm has {trials} trial(s) of '{gesture}' on {date}: each gesture needs at least 2 (one held out for testing)",
        arm.name()
    )]
    TooFewTrials {
        arm: Arm,
        gesture: Gesture,
        trials: usize,
        date: NaiveDate,
    },
}

/// Whether a session's trials are training data (cue-based collection and targeted
/// re-collection; MVC and screening are calibration).
pub fn is_training_session(kind: SessionKind) -> bool {
    matches!(
        kind,
        SessionKind::Collection | SessionKind::TargetedRecollection
    )
}

/// One stored trial of a training session, with its kept windows (both arms).
#[derive(Debug, Clone, PartialEq)]
pub struct StoredTrial {
    pub date: NaiveDate,
    pub session: SessionId,
    pub trial: Trial,
    pub windows: Vec<Heatmap>,
}

/// Every trial of the user's training sessions (collection and targeted re-collection) of
/// `date` — and of every earlier day with a cumulative scope — with its windows, in time order.
/// Read once and shared by both arms (and by both scopes: a cumulative read contains the day's).
pub fn training_trials(
    store: &Store,
    user: &str,
    date: NaiveDate,
    scope: TrainingScope,
) -> Result<Vec<StoredTrial>, StoreError> {
    // Sessions come day by day in seq order, so trials stay in time order.
    let sessions = match scope {
        TrainingScope::Today => store.sessions(user, Some(date))?,
        TrainingScope::Cumulative => store.sessions(user, None)?,
    };
    let mut out = Vec::new();
    for s in sessions {
        if !is_training_session(s.kind) || s.date > date {
            continue;
        }
        for trial in store.trials(s.id)? {
            let windows = store.trial_windows(s.id, trial.index)?;
            out.push(StoredTrial {
                date: s.date,
                session: s.id,
                trial,
                windows,
            });
        }
    }
    Ok(out)
}

/// Reads one arm's dataset for `date`: that day's sessions, plus every earlier day's when the
/// scope is cumulative. See [`arm_dataset`].
pub fn load_arm_dataset(
    store: &Store,
    user: &str,
    arm: Arm,
    date: NaiveDate,
    scope: TrainingScope,
) -> Result<ArmDataset, DatasetError> {
    let u = store
        .user(user)?
        .ok_or_else(|| DatasetError::UnknownUser(user.into()))?;
    let trials = training_trials(store, user, date, scope)?;
    arm_dataset(&u, &trials, arm, date, scope)
}

/// One arm's dataset from trials read by [`training_trials`] (with this or a wider scope).
/// Each class needs at least two of `date`'s own trials, because the held-out test set is
/// always taken from the day itself (so both scopes are scored on the same windows).
pub fn arm_dataset(
    u: &User,
    stored: &[StoredTrial],
    arm: Arm,
    date: NaiveDate,
    scope: TrainingScope,
) -> Result<ArmDataset, DatasetError> {
    let user = u.id.as_str();
    let classes = u
        .vocabulary
        .get(&arm)
        .filter(|v| v.len() >= 2)
        .cloned()
        .ok_or_else(|| DatasetError::NoVocabulary {
            user: user.into(),
            arm,
            arms: u
                .arms
                .iter()
                .map(|a| a.name())
                .collect::<Vec<_>>()
                .join(", "),
        })?;
    let mut trials = Vec::new();
    let mut sessions: Vec<SessionId> = Vec::new();
    let mut skipped = 0;
    let in_scope = |d: NaiveDate| match scope {
        TrainingScope::Today => d == date,
        TrainingScope::Cumulative => d <= date,
    };
    for st in stored.iter().filter(|st| in_scope(st.date)) {
        let label = st.trial.labels.get(&arm).copied().unwrap_or(Gesture::Rest);
        let Some(class) = classes.iter().position(|g| *g == label) else {
            skipped += 1;
            continue;
        };
        let mut windows_uv = Vec::with_capacity(st.windows.len() * CHANNELS_PER_ARM);
        for h in &st.windows {
            windows_uv.extend_from_slice(h.arm(arm));
        }
        if windows_uv.is_empty() {
            continue;
        }
        if sessions.last() != Some(&st.session) {
            sessions.push(st.session);
        }
        trials.push(TrialWindows {
            date: st.date,
            session: st.session,
            trial: st.trial.index,
            class: class as u32,
            cue: st.trial.gesture,
            windows_uv,
        });
    }
    let ds = ArmDataset {
        arm,
        classes,
        date,
        trials,
        sessions,
        skipped_trials: skipped,
    };
    if !ds.trials.iter().any(|t| t.date == date) {
        return Err(DatasetError::NoData {
            user: user.into(),
            date,
            arm,
        });
    }
    for (c, g) in ds.classes.iter().enumerate() {
        let n = ds
            .trials
            .iter()
            .filter(|t| t.date == date && t.class as usize == c)
            .count();
        if n < 2 {
            return Err(DatasetError::TooFewTrials {
                arm,
                gesture: *g,
                trials: n,
                date,
            });
        }
    }
    Ok(ds)
}

/// The input scaling for one arm: the mean MVC reference over the arm's non-rest gestures when
/// the user has one, else the 90th percentile of the training windows.
pub fn normalisation_for(
    mvc_reference_uv: Option<&std::collections::BTreeMap<Gesture, f32>>,
    classes: &[Gesture],
    training_windows_uv: &[f32],
) -> Normalisation {
    mvc_normalisation(mvc_reference_uv, classes)
        .unwrap_or_else(|| data_normalisation(training_windows_uv))
}

/// The scaling from the arm's MVC references (mean over its non-rest gestures), if it has any.
pub fn mvc_normalisation(
    mvc_reference_uv: Option<&std::collections::BTreeMap<Gesture, f32>>,
    classes: &[Gesture],
) -> Option<Normalisation> {
    let refs: Vec<f32> = mvc_reference_uv
        .map(|m| {
            classes
                .iter()
                .filter(|g| **g != Gesture::Rest)
                .filter_map(|g| m.get(g).copied())
                .filter(|v| v.is_finite() && *v > 0.0)
                .collect()
        })
        .unwrap_or_default();
    (!refs.is_empty()).then(|| Normalisation {
        scale_uv: refs.iter().sum::<f32>() / refs.len() as f32,
        source: NormalisationSource::MvcReference,
    })
}

/// The scaling from the data: the 90th percentile of the training windows' RMS values.
pub fn data_normalisation(training_windows_uv: &[f32]) -> Normalisation {
    let p90 = crate::signal::effort::percentile(training_windows_uv, 90.0).unwrap_or(1.0);
    Normalisation {
        scale_uv: if p90 > 0.0 { p90 } else { 1.0 },
        source: NormalisationSource::TrainingData,
    }
}

/// Network input of one RMS value: `ln(1 + rms / scale)`. The logarithm turns the effort band's
/// multiplicative amplitude changes (15–40 % MVC is a factor of ~2.7) into near-additive
/// offsets the first BatchNorm absorbs, and keeps electrodes over strong muscles from dominating.
pub fn normalise_into(n: &Normalisation, rms_uv: &[f32], out: &mut [f32]) {
    let inv = 1.0 / n.scale_uv;
    for (o, &v) in out.iter_mut().zip(rms_uv) {
        *o = if v.is_finite() && v > 0.0 {
            (v * inv).ln_1p()
        } else {
            0.0
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    #[test]
    fn normalisation_prefers_the_mvc_reference_of_the_vocabulary() {
        let mut m = BTreeMap::new();
        m.insert(Gesture::Fist, 100.0);
        m.insert(Gesture::Pinch, 50.0);
        m.insert(Gesture::Pronation, 1000.0); // not in the vocabulary
        let classes = [Gesture::Rest, Gesture::Fist, Gesture::Pinch];
        let n = normalisation_for(Some(&m), &classes, &[1.0, 2.0]);
        assert_eq!(n.source, NormalisationSource::MvcReference);
        assert_eq!(n.scale_uv, 75.0);
        let data: Vec<f32> = (1..=11).map(|v| v as f32).collect();
        let n = normalisation_for(None, &classes, &data);
        assert_eq!(n.source, NormalisationSource::TrainingData);
        assert_eq!(n.scale_uv, 10.0);
    }

    #[test]
    fn normalised_input_is_log1p_of_the_scaled_rms_and_zero_for_bad_values() {
        let n = Normalisation {
            scale_uv: 10.0,
            source: NormalisationSource::MvcReference,
        };
        let mut out = [9.0f32; 4];
        normalise_into(&n, &[0.0, 10.0, f32::NAN, 30.0], &mut out);
        assert_eq!(out[0], 0.0);
        assert!((out[1] - std::f32::consts::LN_2).abs() < 1e-6);
        assert_eq!(out[2], 0.0);
        assert!((out[3] - 4.0f32.ln()).abs() < 1e-6);
    }
}
