//! Trained models: one record per arm per training run, weights as safetensors bytes beside the
//! metadata, tagged by the day they were trained for. Nothing is ever overwritten, so an earlier
//! model stays available for rollback; the user's `active_model` says which one decodes now,
//! and the activation log (`model_activations`, schema v6) which one decoded on which day.

use std::collections::BTreeMap;

use chrono::NaiveDate;
use serde::{Deserialize, Serialize};
use sled::Transactional;
use sled::transaction::{ConflictableTransactionError, TransactionError};

use super::Store;
use super::error::StoreError;
use super::records::{ModelId, SessionId};
use super::schema::{self, meta_key};
use super::users::render_user_key;
use crate::gesture::Gesture;
use crate::signal::Arm;

/// How raw RMS heatmaps (µV) were scaled before entering the network; the decoder must apply
/// the same, so it travels with the weights.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Normalisation {
    /// Input = ln(1 + rms_uv / scale_uv).
    pub scale_uv: f32,
    /// Where the scale came from.
    pub source: NormalisationSource,
}

/// Origin of [`Normalisation::scale_uv`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NormalisationSource {
    /// The arm's MVC reference: the mean over gestures of that day's MVC effort (µV).
    MvcReference,
    /// No MVC reference: the 90th percentile of the training windows' RMS values.
    TrainingData,
}

/// Which days' windows a model was trained on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TrainingScope {
    /// The paper's choice: only the day's own sessions.
    Today,
    /// The day's sessions plus every earlier day's (same vocabulary).
    Cumulative,
}

impl TrainingScope {
    pub fn name(self) -> &'static str {
        match self {
            TrainingScope::Today => "today",
            TrainingScope::Cumulative => "cumulative",
        }
    }
}

/// What training measured, kept with the model so review never retrains to know it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelMetrics {
    /// Held-out accuracy (final 10 % of each cued gesture's trials), 0–1.
    pub test_accuracy: f32,
    /// `confusion[true][predicted]` over the held-out windows, classes in model order.
    pub confusion: Vec<Vec<u32>>,
    /// Mean training cross-entropy per epoch.
    pub train_loss: Vec<f32>,
    /// Validation cross-entropy per epoch.
    pub val_loss: Vec<f32>,
    /// 0-based epoch whose weights were kept (lowest validation loss).
    pub best_epoch: u32,
    pub train_windows: u32,
    pub val_windows: u32,
    pub test_windows: u32,
    pub train_seconds: f32,
}

/// One trained per-arm model, without its weights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelRecord {
    /// Assigned by [`Store::add_model`].
    pub id: ModelId,
    pub user: String,
    pub arm: Arm,
    /// The day the model was trained for (its data's last day).
    pub date: NaiveDate,
    pub created_utc: String,
    /// Output classes, in order.
    pub classes: Vec<Gesture>,
    pub normalisation: Normalisation,
    pub scope: TrainingScope,
    /// Collection sessions the windows came from.
    pub sessions: Vec<SessionId>,
    pub seed: u64,
    /// Architecture tag, e.g. `cnn2x128-fc128`.
    pub architecture: String,
    pub metrics: ModelMetrics,
}

/// One entry of the activation log: an arm began decoding with a model. The user record says
/// only which model decodes now; this says which decoded when, so the review can headline the
/// model a day actually used (not a retrained one the researcher rejected and rolled back).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelActivation {
    pub user: String,
    /// The day the model decodes for (the session's day, not the wall-clock date).
    pub date: NaiveDate,
    pub arm: Arm,
    pub model_id: ModelId,
    /// The arm's active model before this one (`None`: it had none).
    pub previous: Option<ModelId>,
    /// Wall-clock time of the write (RFC 3339, seconds); entries of a day are in write order.
    pub at_utc: String,
    /// Why, in the clinician's words: required by `model activate` for a day before the day it
    /// is entered, since it changes which model that day's review reports (`None`: not given,
    /// and every activation before schema v7).
    pub reason: Option<String>,
}

/// v6 → v7: every logged activation gains `reason` = `None` (one zero byte). Idempotent.
pub(super) fn migrate_model_activations_v6_to_v7(db: &sled::Db) -> sled::Result<()> {
    let tree = db.open_tree(schema::tree::MODEL_ACTIVATIONS)?;
    schema::append_fields::<ModelActivation>(&tree, &[0])
}

/// Longest activation reason, characters.
pub const MAX_ACTIVATION_REASON_CHARS: usize = 500;

/// An activation's reason, trimmed: refused when blank, longer than
/// [`MAX_ACTIVATION_REASON_CHARS`] or holding control characters (it is printed in tables).
fn check_reason(reason: &str) -> Result<String, StoreError> {
    let r = reason.trim();
    if r.is_empty() {
        return Err(StoreError::Invalid(
            "the activation's reason is empty: say why in a few words".into(),
        ));
    }
    super::text::check_line("the activation's reason", r, MAX_ACTIVATION_REASON_CHARS)?;
    Ok(r.to_string())
}

/// A value of the `models` tree: u32 BE length of the postcard record, the record, then the
/// safetensors bytes — so listing models decodes the metadata without copying weights.
fn encode_model(r: &ModelRecord, weights: &[u8]) -> Result<Vec<u8>, StoreError> {
    let meta = schema::encode("model", r)?;
    let len = u32::try_from(meta.len())
        .map_err(|_| StoreError::Invalid("model metadata is larger than 4 GiB".into()))?;
    let mut v = Vec::with_capacity(4 + meta.len() + weights.len());
    v.extend_from_slice(&len.to_be_bytes());
    v.extend_from_slice(&meta);
    v.extend_from_slice(weights);
    Ok(v)
}

fn split_model(bytes: &[u8]) -> Option<(&[u8], &[u8])> {
    let len = u32::from_be_bytes(bytes.get(..4)?.try_into().ok()?) as usize;
    let meta = bytes.get(4..4 + len)?;
    Some((meta, &bytes[4 + len..]))
}

fn tx_err(s: &Store, e: TransactionError<StoreError>) -> StoreError {
    match e {
        TransactionError::Abort(e) => e,
        TransactionError::Storage(e) => s.db_err(e),
    }
}

impl Store {
    /// Stores a trained model with its weights (safetensors bytes) and returns its new id.
    /// Durable on return. Does not make it active: see [`Store::set_active_model`].
    pub fn add_model(&self, record: ModelRecord, weights: &[u8]) -> Result<ModelId, StoreError> {
        schema::check_date(record.date)?;
        if record.classes.len() < 2 {
            return Err(StoreError::Invalid(format!(
                "a model needs at least 2 classes, this one has {}",
                record.classes.len()
            )));
        }
        if weights.is_empty() {
            return Err(StoreError::Invalid("a model needs its weights".into()));
        }
        let _g = self.lock();
        self.require_user(&record.user)?;
        let id = self.next_id(meta_key::NEXT_MODEL_ID)?;
        let record = ModelRecord { id, ..record };
        let value = encode_model(&record, weights)?;
        let key = schema::model_key(&record.user, record.arm, id);
        let i = &self.inner;
        (&i.meta, &i.models)
            .transaction(|(meta, models)| {
                meta.insert(meta_key::NEXT_MODEL_ID, &(id + 1).to_be_bytes())?;
                models.insert(key.as_slice(), value.as_slice())?;
                Ok::<_, ConflictableTransactionError<StoreError>>(())
            })
            .map_err(|e| tx_err(self, e))?;
        self.sync()?;
        Ok(id)
    }

    /// The user's models (one arm, or both), oldest first, without weights.
    pub fn models(&self, user: &str, arm: Option<Arm>) -> Result<Vec<ModelRecord>, StoreError> {
        self.require_user(user)?;
        let mut prefix = schema::user_prefix(user);
        if let Some(arm) = arm {
            prefix.extend_from_slice(arm.name().as_bytes());
            prefix.push(0);
        }
        let mut out: Vec<ModelRecord> = self
            .inner
            .models
            .scan_prefix(prefix)
            .map(|kv| {
                let (k, v) = kv.map_err(|e| self.db_err(e))?;
                let key = || render_user_key("models", &k);
                let (meta, _) = split_model(&v).ok_or_else(|| StoreError::Corrupt {
                    what: "model",
                    key: key(),
                })?;
                schema::decode("model", key, meta)
            })
            .collect::<Result<_, _>>()?;
        out.sort_by_key(|m| m.id);
        Ok(out)
    }

    /// One model with its safetensors weights.
    pub fn model(
        &self,
        user: &str,
        arm: Arm,
        id: ModelId,
    ) -> Result<Option<(ModelRecord, Vec<u8>)>, StoreError> {
        self.require_user(user)?;
        Ok(self
            .stored_model(user, arm, id)?
            .map(|(record, value, weights_at)| (record, value[weights_at..].to_vec())))
    }

    /// A model's decoded record, its stored value and where the weights start in it: the
    /// record without copying the weights.
    fn stored_model(
        &self,
        user: &str,
        arm: Arm,
        id: ModelId,
    ) -> Result<Option<(ModelRecord, sled::IVec, usize)>, StoreError> {
        let key = schema::model_key(user, arm, id);
        let Some(v) = self.inner.models.get(&key).map_err(|e| self.db_err(e))? else {
            return Ok(None);
        };
        let render = || render_user_key("models", &key);
        let (meta, weights) = split_model(&v).ok_or_else(|| StoreError::Corrupt {
            what: "model",
            key: render(),
        })?;
        let record: ModelRecord = schema::decode("model", render, meta)?;
        let weights_at = v.len() - weights.len();
        Ok(Some((record, v, weights_at)))
    }

    /// Makes a stored model the one this arm decodes with from `date` on (also how a rollback
    /// is done: activate an earlier id), and logs the activation under `date` in the same
    /// transaction, with the clinician's `reason` if given. Returns the previously active id, if
    /// any. A model trained for a day after `date` is refused: it cannot have decoded then; so
    /// is a blank or overlong reason.
    pub fn set_active_model(
        &self,
        user: &str,
        arm: Arm,
        id: ModelId,
        date: NaiveDate,
        reason: Option<&str>,
    ) -> Result<Option<ModelId>, StoreError> {
        schema::check_date(date)?;
        let reason = reason.map(check_reason).transpose()?;
        let _g = self.lock();
        let mut u = self
            .user(user)?
            .ok_or_else(|| StoreError::UnknownUser { id: user.into() })?;
        let Some((record, ..)) = self.stored_model(user, arm, id)? else {
            return Err(StoreError::Invalid(format!(
                "user '{user}' has no {} arm model {id}",
                arm.name()
            )));
        };
        if record.date > date {
            return Err(StoreError::Invalid(format!(
                "{} arm model {id} was trained for {}, after {date}, the day it would decode for",
                arm.name(),
                record.date
            )));
        }
        let previous = u.active_model.insert(arm, id);
        let user_value = schema::encode("user", &u)?;
        let entry = ModelActivation {
            user: user.into(),
            date,
            arm,
            model_id: id,
            previous,
            at_utc: chrono::Utc::now().to_rfc3339_opts(chrono::SecondsFormat::Secs, true),
            reason,
        };
        let log_value = schema::encode("model activation", &entry)?;
        let seq = self.next_seq(&self.inner.model_activations, user, date)?;
        let log_key = schema::user_day_seq_key(user, date, seq);
        let i = &self.inner;
        (&i.users, &i.model_activations)
            .transaction(|(users, log)| {
                users.insert(schema::user_key(user), user_value.as_slice())?;
                log.insert(log_key.as_slice(), log_value.as_slice())?;
                Ok::<_, ConflictableTransactionError<StoreError>>(())
            })
            .map_err(|e| tx_err(self, e))?;
        self.sync()?;
        Ok(previous)
    }

    /// The activation log of one user (one day, or all), in date then write order. Empty for
    /// the days before schema v6, which did not log activations.
    pub fn model_activations(
        &self,
        user: &str,
        date: Option<NaiveDate>,
    ) -> Result<Vec<ModelActivation>, StoreError> {
        self.scan_per_day(
            &self.inner.model_activations,
            "model activation",
            schema::tree::MODEL_ACTIVATIONS,
            user,
            date,
        )
    }

    /// The active model of each arm that has one, with weights.
    pub fn active_models(
        &self,
        user: &str,
    ) -> Result<BTreeMap<Arm, (ModelRecord, Vec<u8>)>, StoreError> {
        let u = self
            .user(user)?
            .ok_or_else(|| StoreError::UnknownUser { id: user.into() })?;
        let mut out = BTreeMap::new();
        for (&arm, &id) in &u.active_model {
            let m = self
                .model(user, arm, id)?
                .ok_or_else(|| StoreError::Corrupt {
                    what: "active model reference",
                    key: format!("users/{user} active_model {} = {id}", arm.name()),
                })?;
            out.insert(arm, m);
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn model_value_splits_back_into_metadata_and_weights() {
        let r = ModelRecord {
            id: 3,
            user: "p1".into(),
            arm: Arm::Left,
            date: NaiveDate::from_ymd_opt(2026, 1, 2).unwrap(),
            created_utc: "t".into(),
            classes: vec![Gesture::Rest, Gesture::Fist],
            normalisation: Normalisation {
                scale_uv: 40.0,
                source: NormalisationSource::MvcReference,
            },
            scope: TrainingScope::Today,
            sessions: vec![1, 2],
            seed: 7,
            architecture: "cnn".into(),
            metrics: ModelMetrics {
                test_accuracy: 0.5,
                confusion: vec![vec![1, 0], vec![1, 0]],
                train_loss: vec![1.0],
                val_loss: vec![1.1],
                best_epoch: 0,
                train_windows: 1,
                val_windows: 1,
                test_windows: 2,
                train_seconds: 0.1,
            },
        };
        let v = encode_model(&r, b"weights").unwrap();
        let (meta, w) = split_model(&v).unwrap();
        assert_eq!(w, b"weights");
        let back: ModelRecord = schema::decode("model", String::new, meta).unwrap();
        assert_eq!(back, r);
        assert!(split_model(&v[..3]).is_none());
        assert!(split_model(&[0, 0, 1, 0, 1]).is_none());
    }
}
