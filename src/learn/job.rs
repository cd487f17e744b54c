//! A day's training as one job: for each arm (and each requested scope) load the data, train,
//! store the model with its metrics, and optionally make it active — on a background thread
//! for the TUI and the headless CLI, with progress events and cancellation.
//!
//! A cancelled or failed job stores nothing for the arm it was on; arms finished before are
//! kept (each model is one durable write), and nothing becomes active unless asked.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::thread::JoinHandle;

use chrono::{NaiveDate, SecondsFormat, Utc};

use super::cnn::Cnn;
use super::cnn::CnnError;
use super::dataset::ArmDataset;
use super::dataset::{
    DatasetError, arm_dataset, data_normalisation, mvc_normalisation, training_trials,
};
use super::trained::TrainedModel;
use super::training::{TrainConfig, TrainError, TrainEvent, TrainedArm, train_arm};
use crate::gesture::Gesture;
use crate::signal::Arm;
use crate::store::{
    ModelId, ModelMetrics, ModelRecord, Normalisation, SessionId, Store, StoreError, TrainingScope,
    User,
};

/// Architecture tag stored with every model.
pub const ARCHITECTURE: &str = "conv3x3x128-bn-relu x2, fc128-relu, fc-softmax";

/// What to train.
#[derive(Debug, Clone)]
pub struct TrainRequest {
    pub user: String,
    pub date: NaiveDate,
    /// Trained in this order; each is stored as its own model.
    pub scopes: Vec<TrainingScope>,
    /// Empty: every arm the user has in use.
    pub arms: Vec<Arm>,
    pub config: TrainConfig,
    /// Make the model of the first scope active for its arm.
    pub activate: bool,
    /// Fine-tune: start each arm from its active model instead of fresh weights, where that
    /// model has the dataset's classes and normalisation (otherwise the arm trains from
    /// scratch). For a recalibration's retraining: the day's model has already learnt the
    /// day, so an epoch over the day with the re-collected trials adapts it in a third of the
    /// time of the paper's three epochs from scratch.
    pub warm_start: bool,
}

/// One stored model, as reported.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmReport {
    pub arm: Arm,
    pub scope: TrainingScope,
    pub model_id: ModelId,
    pub classes: Vec<Gesture>,
    pub normalisation: Normalisation,
    pub sessions: Vec<SessionId>,
    pub windows_per_class: Vec<usize>,
    pub metrics: ModelMetrics,
    /// It was made the arm's active model by this job.
    pub activated: bool,
    /// The arm's active model before this job.
    pub previous_active: Option<ModelId>,
    /// The model this one was fine-tuned from ([`TrainRequest::warm_start`]).
    pub fine_tuned_from: Option<ModelId>,
}

/// Everything a job stored.
#[derive(Debug, Clone, PartialEq)]
pub struct DayReport {
    pub user: String,
    pub date: NaiveDate,
    pub arms: Vec<ArmReport>,
}

/// Why a job stopped.
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    #[error(transparent)]
    Train(#[from] TrainError),
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error("cannot encode the {} arm model: {source}", arm.name())]
    Encode {
        arm: Arm,
        #[source]
        source: CnnError,
    },
}

/// Runs a training request on this thread.
pub fn run_training(
    store: &Store,
    req: &TrainRequest,
    cancel: &AtomicBool,
    on_event: &mut dyn FnMut(TrainEvent),
    on_stored: &mut dyn FnMut(&ArmReport),
) -> Result<DayReport, JobError> {
    let user = store
        .user(&req.user)?
        .ok_or_else(|| StoreError::UnknownUser {
            id: req.user.clone(),
        })?;
    let arms = if req.arms.is_empty() {
        user.arms.clone()
    } else {
        req.arms.clone()
    };
    let scopes = if req.scopes.is_empty() {
        vec![TrainingScope::Today]
    } else {
        req.scopes.clone()
    };
    // Read the day's trials once (the widest scope asked for contains the narrower), and build
    // every dataset first so a missing day fails before minutes of training.
    let widest = if scopes.contains(&TrainingScope::Cumulative) {
        TrainingScope::Cumulative
    } else {
        TrainingScope::Today
    };
    let stored = training_trials(store, &req.user, req.date, widest)?;
    let mut datasets = Vec::new();
    for &arm in &arms {
        for &scope in &scopes {
            datasets.push((scope, arm_dataset(&user, &stored, arm, req.date, scope)?));
        }
    }
    drop(stored);
    let norms: Vec<Normalisation> = datasets
        .iter()
        .map(|(_, ds)| {
            mvc_normalisation(user.mvc_reference_uv.get(&ds.arm), &ds.classes).unwrap_or_else(
                || {
                    let all: Vec<f32> = ds
                        .trials
                        .iter()
                        .flat_map(|t| t.windows_uv.iter().copied())
                        .collect();
                    data_normalisation(&all)
                },
            )
        })
        .collect();
    let starts: Vec<Option<(ModelId, Cnn)>> = if req.warm_start {
        datasets
            .iter()
            .zip(&norms)
            .map(|((_, ds), norm)| fine_tuning_start(store, &user, ds, norm))
            .collect::<Result<_, _>>()?
    } else {
        vec![None; datasets.len()]
    };
    // the ids stay for the records; each start model moves into its training
    let (start_ids, mut start_models): (Vec<_>, Vec<_>) =
        starts.into_iter().map(Option::unzip).unzip();
    let mut reports = Vec::new();
    // Two models at once, one core each, when there are two cores and two models to train: two
    // independent one-core trainings scale perfectly, a batch split across both cores does not.
    let parallel = req.config.threads >= 2 && datasets.len() >= 2;
    let group = if parallel { 2 } else { 1 };
    let jobs: Vec<usize> = (0..datasets.len()).collect();
    for chunk in jobs.chunks(group) {
        let trained = train_group(
            chunk
                .iter()
                .map(|&i| (&datasets[i].1, &norms[i], start_models[i].take()))
                .collect(),
            &req.config,
            cancel,
            on_event,
        );
        for (&i, trained) in chunk.iter().zip(trained) {
            let (scope, ds) = (&datasets[i].0, &datasets[i].1);
            let norm = norms[i];
            let fine_tuned_from = start_ids[i];
            let trained = trained?;
            let weights = trained
                .model
                .to_safetensors()
                .map_err(|source| JobError::Encode {
                    arm: ds.arm,
                    source,
                })?;
            let record = ModelRecord {
                id: 0,
                user: req.user.clone(),
                arm: ds.arm,
                date: req.date,
                created_utc: Utc::now().to_rfc3339_opts(SecondsFormat::Secs, true),
                classes: ds.classes.clone(),
                normalisation: norm,
                scope: *scope,
                sessions: ds.sessions.clone(),
                seed: req.config.seed,
                architecture: match fine_tuned_from {
                    Some(id) => format!("{ARCHITECTURE}; fine-tuned from model {id}"),
                    None => ARCHITECTURE.into(),
                },
                metrics: trained.metrics.clone(),
            };
            let model_id = store.add_model(record, &weights)?;
            let activate = req.activate && *scope == scopes[0];
            let previous_active = if activate {
                store.set_active_model(&req.user, ds.arm, model_id, req.date, None)?
            } else {
                user.active_model.get(&ds.arm).copied()
            };
            let report = ArmReport {
                arm: ds.arm,
                scope: *scope,
                model_id,
                classes: ds.classes.clone(),
                normalisation: norm,
                sessions: ds.sessions.clone(),
                windows_per_class: ds.windows_per_class(),
                metrics: trained.metrics,
                activated: activate,
                previous_active,
                fine_tuned_from,
            };
            on_stored(&report);
            reports.push(report);
            if cancel.load(Ordering::Relaxed) {
                return Err(TrainError::Cancelled.into());
            }
        }
    }
    Ok(DayReport {
        user: req.user.clone(),
        date: req.date,
        arms: reports,
    })
}

/// The arm's active model to fine-tune, if it has the dataset's classes and normalisation and
/// its weights load (a model that does not is reported and the arm trains from scratch).
fn fine_tuning_start(
    store: &Store,
    user: &User,
    ds: &ArmDataset,
    norm: &Normalisation,
) -> Result<Option<(ModelId, Cnn)>, StoreError> {
    let Some(&id) = user.active_model.get(&ds.arm) else {
        return Ok(None);
    };
    let Some((record, weights)) = store.model(&user.id, ds.arm, id)? else {
        return Ok(None);
    };
    if record.classes != ds.classes || record.normalisation != *norm {
        return Ok(None);
    }
    match TrainedModel::from_stored(&record, &weights) {
        Ok(model) => Ok(Some((id, model.cnn))),
        Err(e) => {
            tracing::warn!("not fine-tuning the {} arm: {e}", ds.arm.name());
            Ok(None)
        }
    }
}

/// Trains each dataset of `group` (one, or two at once on one core each) from fresh weights or
/// the given start, forwarding every progress event to `on_event` on the calling thread.
fn train_group(
    mut group: Vec<(&ArmDataset, &Normalisation, Option<Cnn>)>,
    cfg: &TrainConfig,
    cancel: &AtomicBool,
    on_event: &mut dyn FnMut(TrainEvent),
) -> Vec<Result<TrainedArm, TrainError>> {
    if group.len() == 1
        && let Some((ds, norm, start)) = group.pop()
    {
        return vec![train_arm(ds, norm, start, cfg, cancel, on_event)];
    }
    let one_core = TrainConfig { threads: 1, ..*cfg };
    let arms: Vec<Arm> = group.iter().map(|(ds, _, _)| ds.arm).collect();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::scope(|s| {
        let handles: Vec<_> = group
            .into_iter()
            .map(|(ds, norm, start)| {
                let tx = tx.clone();
                let cfg = &one_core;
                s.spawn(move || {
                    train_arm(ds, norm, start, cfg, cancel, &mut |e| {
                        let _ = tx.send(e);
                    })
                })
            })
            .collect();
        drop(tx);
        for e in rx.iter() {
            on_event(e);
        }
        handles
            .into_iter()
            .zip(arms)
            .map(|(h, arm)| h.join().unwrap_or(Err(TrainError::Crashed { arm })))
            .collect()
    })
}

/// A message from a training job's thread.
#[derive(Debug, Clone, PartialEq)]
pub enum JobEvent {
    Train(TrainEvent),
    /// A model was stored.
    Stored(ArmReport),
    /// The job ended (the error as its one-line message).
    Finished(Result<DayReport, String>),
}

/// A training job running on its own thread.
pub struct TrainingJob {
    cancel: Arc<AtomicBool>,
    handle: Option<JoinHandle<()>>,
}

impl TrainingJob {
    /// Starts the job; every event goes to `sink` (a channel sender, or an adapter onto the
    /// TUI's event channel). The last event is always `Finished`.
    pub fn spawn(
        store: Store,
        req: TrainRequest,
        sink: impl Fn(JobEvent) + Send + 'static,
    ) -> std::io::Result<TrainingJob> {
        let cancel = Arc::new(AtomicBool::new(false));
        let flag = cancel.clone();
        let handle = std::thread::Builder::new()
            .name("training".into())
            .spawn(move || {
                let result = run_training(
                    &store,
                    &req,
                    &flag,
                    &mut |e| sink(JobEvent::Train(e)),
                    &mut |r| sink(JobEvent::Stored(r.clone())),
                );
                sink(JobEvent::Finished(result.map_err(|e| e.to_string())));
            })?;
        Ok(TrainingJob {
            cancel,
            handle: Some(handle),
        })
    }

    /// Like [`TrainingJob::spawn`] with a channel to read events from.
    pub fn spawn_with_channel(
        store: Store,
        req: TrainRequest,
    ) -> std::io::Result<(TrainingJob, Receiver<JobEvent>)> {
        let (tx, rx): (Sender<JobEvent>, Receiver<JobEvent>) = channel();
        let job = TrainingJob::spawn(store, req, move |e| {
            let _ = tx.send(e);
        })?;
        Ok((job, rx))
    }

    /// Asks the job to stop after the current batch.
    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::Relaxed);
    }

    /// Waits for the thread to end.
    pub fn join(mut self) {
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

impl std::fmt::Debug for TrainingJob {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TrainingJob")
            .field("cancelled", &self.cancel.load(Ordering::Relaxed))
            .finish_non_exhaustive()
    }
}

impl Drop for TrainingJob {
    fn drop(&mut self) {
        // A dropped job (screen closed, app quitting) must not keep a core busy.
        self.cancel();
    }
}
