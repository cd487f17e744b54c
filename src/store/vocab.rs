//! Vocabulary decisions (which gestures an arm decodes, chosen from a screening day) and the
//! screening windows they are computed from.
//!
//! A decision keeps everything the clinician saw — candidates, similarity matrix, average
//! heatmaps, the automatic choice — so a later review can tell why a vocabulary was chosen,
//! even after the screening data or the selection rule change.

use std::collections::BTreeSet;

use chrono::NaiveDate;
use serde::{Deserialize, Serialize};

use super::Store;
use super::error::StoreError;
use super::records::{Heatmap, SessionId, SessionKind, Trial, User};
use crate::control::ModeMapping;
use crate::gesture::Gesture;
use crate::signal::{Arm, CHANNELS_PER_ARM};

/// One arm's vocabulary decision, stored in `vocab_decisions` under `user \0 date \0 seq`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VocabDecision {
    pub user: String,
    /// The screening day the decision is computed from.
    pub date: NaiveDate,
    pub arm: Arm,
    /// Gestures with screening data on this arm, catalog order (rest among them).
    pub candidates: Vec<Gesture>,
    /// Cosine similarity of the candidates' average heatmaps, rows and columns in candidate order.
    pub similarity: Vec<Vec<f64>>,
    /// Average heatmap per candidate, 128 channel RMS values in µV each.
    pub mean_heatmaps_uv: Vec<Vec<f32>>,
    /// Windows averaged per candidate.
    pub windows: Vec<u32>,
    /// The requested vocabulary size, rest included.
    pub size: u32,
    /// The most separable subset (rest included), catalog order.
    pub automatic: Vec<Gesture>,
    /// What the clinician accepted, catalog order.
    pub chosen: Vec<Gesture>,
    /// The clinician chose other gestures than the automatic ones.
    pub overridden: bool,
    pub override_reason: Option<String>,
    /// Screening sessions the windows came from.
    pub source_sessions: Vec<SessionId>,
    /// RFC 3339, when the decision was made.
    pub at_utc: String,
}

impl VocabDecision {
    /// Checks shapes and rules so a stored decision is always interpretable.
    fn validate(&self) -> Result<(), StoreError> {
        let bad = |m: String| {
            Err(StoreError::Invalid(format!(
                "vocabulary decision for {} ({} arm, {}): {m}",
                self.user,
                self.arm.name(),
                self.date
            )))
        };
        let n = self.candidates.len();
        if self.similarity.len() != n || self.similarity.iter().any(|r| r.len() != n) {
            return bad(format!("the similarity matrix is not {n} x {n}"));
        }
        if self.mean_heatmaps_uv.len() != n
            || self
                .mean_heatmaps_uv
                .iter()
                .any(|h| h.len() != CHANNELS_PER_ARM)
        {
            return bad(format!(
                "there must be {n} average heatmaps of {CHANNELS_PER_ARM} values"
            ));
        }
        if self.windows.len() != n {
            return bad(format!("there must be {n} window counts"));
        }
        for (what, set) in [("automatic", &self.automatic), ("chosen", &self.chosen)] {
            if !set.contains(&Gesture::Rest) {
                return bad(format!("the {what} set lacks rest"));
            }
            if let Some(g) = set.iter().find(|g| !self.candidates.contains(g)) {
                return bad(format!("{g} in the {what} set is not a candidate"));
            }
            if set.iter().collect::<BTreeSet<_>>().len() != set.len() {
                return bad(format!("the {what} set lists a gesture twice"));
            }
        }
        if self.overridden != (self.chosen != self.automatic) {
            return bad("overridden must be set exactly when chosen differs from automatic".into());
        }
        if self.overridden
            && self
                .override_reason
                .as_deref()
                .is_none_or(|r| r.trim().is_empty())
        {
            return bad("an override needs a reason".into());
        }
        Ok(())
    }
}

/// The kept windows of one user's screening sessions of one day.
#[derive(Debug, Clone, PartialEq)]
pub struct ScreeningWindows {
    pub date: NaiveDate,
    pub sessions: Vec<SessionId>,
    /// Trials (those a later redo replaced left out) with their kept windows.
    pub trials: Vec<(Trial, Vec<Heatmap>)>,
}

impl ScreeningWindows {
    /// `(label, window)` of one arm, every kept window: the input of vocabulary selection.
    pub fn pairs(&self, arm: Arm) -> impl Iterator<Item = (Gesture, &[f32])> + '_ {
        self.trials.iter().flat_map(move |(t, ws)| {
            let label = t.labels.get(&arm).copied();
            ws.iter()
                .filter_map(move |w| label.map(|g| (g, w.arm(arm))))
        })
    }
}

impl Store {
    /// Records a vocabulary decision (after the user's others of that day), durably.
    pub fn add_vocab_decision(&self, d: &VocabDecision) -> Result<u32, StoreError> {
        d.validate()?;
        self.append_per_day(
            &self.inner.vocab_decisions,
            "vocabulary decision",
            &d.user,
            d.date,
            d,
        )
    }

    /// The user's vocabulary decisions (of one day, or all), in date then recording order.
    pub fn vocab_decisions(
        &self,
        user: &str,
        date: Option<NaiveDate>,
    ) -> Result<Vec<VocabDecision>, StoreError> {
        self.scan_per_day(
            &self.inner.vocab_decisions,
            "vocabulary decision",
            "vocab_decisions",
            user,
            date,
        )
    }

    /// Makes the decision's chosen set the user's vocabulary of its arm, with `mapping` as the
    /// user's mode mapping if given (else the user keeps theirs); returns the user as stored.
    /// Refuses, writing nothing, an arm the user does not use and a mapping that would bind
    /// gestures the new vocabulary does not have (live control could not start with it).
    pub fn apply_vocab_decision(
        &self,
        d: &VocabDecision,
        mapping: Option<&ModeMapping>,
    ) -> Result<User, StoreError> {
        d.validate()?;
        let mut u = self
            .user(&d.user)?
            .ok_or_else(|| StoreError::UnknownUser { id: d.user.clone() })?;
        if !u.arms.contains(&d.arm) {
            return Err(StoreError::Invalid(format!(
                "user {} does not use the {} arm",
                u.id,
                d.arm.name()
            )));
        }
        u.vocabulary.insert(d.arm, d.chosen.clone());
        if let Some(m) = mapping {
            u.mapping = m.clone();
        }
        let problems = u.mapping.problems(&u.vocabulary);
        if !problems.is_empty() {
            return Err(StoreError::Invalid(format!(
                "the {} arm's vocabulary {} does not fit the mode mapping ({}); apply it with \
                 a mapping made for it",
                d.arm.name(),
                Gesture::list(&d.chosen),
                problems.join("; ")
            )));
        }
        self.update_user(&u)?;
        Ok(u)
    }

    /// Days on which the user has screening trials, by date.
    pub fn screening_days(&self, user: &str) -> Result<Vec<NaiveDate>, StoreError> {
        let mut days = BTreeSet::new();
        for s in self.sessions(user, None)? {
            if s.kind == SessionKind::Screening && !self.trials(s.id)?.is_empty() {
                days.insert(s.date);
            }
        }
        Ok(days.into_iter().collect())
    }

    /// The kept windows of the user's screening sessions on `date` (any status: an aborted
    /// session's stored trials are complete). A trial a later redo replaced is left out.
    pub fn screening_windows(
        &self,
        user: &str,
        date: NaiveDate,
    ) -> Result<ScreeningWindows, StoreError> {
        let mut out = ScreeningWindows {
            date,
            sessions: Vec::new(),
            trials: Vec::new(),
        };
        for s in self.sessions(user, Some(date))? {
            if s.kind != SessionKind::Screening {
                continue;
            }
            let trials = self.trials(s.id)?;
            let redone: BTreeSet<u32> = trials.iter().filter_map(|t| t.redo_of).collect();
            out.sessions.push(s.id);
            for t in trials.into_iter().filter(|t| !redone.contains(&t.index)) {
                let w = self.trial_windows(s.id, t.index)?;
                out.trials.push((t, w));
            }
        }
        Ok(out)
    }
}
