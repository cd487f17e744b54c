//! Daily training of one arm's CNN (paper, Supplementary A.1): Adam on mini-batches of the
//! training windows for 3 epochs, validation cross-entropy after each epoch, the epoch with the
//! lowest validation loss kept, then held-out accuracy and the confusion matrix.
//!
//! Pure computation with a progress callback and a cancel flag; [`super::job`] runs it on a
//! background thread for the TUI and the CLI.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_xoshiro::Xoshiro256PlusPlus;

use super::cnn::{AdamConfig, Cnn, Trainer};
use super::dataset::{ArmDataset, normalise_into};
use super::splits::{Splits, WindowRef, split};
use crate::signal::{Arm, CHANNELS_PER_ARM};
use crate::store::{ModelMetrics, Normalisation};

/// Epochs of a fine-tuning after a targeted re-collection: the active model has learnt the
/// day, so one pass over the day with the new trials adapts it (a third of the paper's three
/// epochs from scratch).
pub const FINE_TUNE_EPOCHS: u32 = 1;

/// Training settings. Defaults are the paper's (3 epochs) and PyTorch's Adam.
#[derive(Debug, Clone, Copy)]
pub struct TrainConfig {
    pub epochs: u32,
    pub batch_size: usize,
    pub adam: AdamConfig,
    /// Cores the training step uses (the batch is split across them).
    pub threads: usize,
    /// Seeds the weights' initialisation, the split and the batch order.
    pub seed: u64,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            epochs: 3,
            batch_size: 64,
            adam: AdamConfig::default(),
            threads: 2,
            seed: 1,
        }
    }
}

/// Where training stands, for a progress bar.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrainProgress {
    pub arm: Arm,
    /// 0-based.
    pub epoch: u32,
    pub epochs: u32,
    /// Batches done in this epoch.
    pub batch: usize,
    pub batches: usize,
    /// Mean training loss of this epoch so far.
    pub loss: f32,
    pub elapsed_s: f32,
    /// Estimated time to the end of this arm's training, from the pace so far.
    pub eta_s: f32,
}

impl TrainProgress {
    /// Fraction of this arm's training done, 0–1.
    pub fn fraction(&self) -> f64 {
        let total = (self.epochs as usize * self.batches).max(1);
        (self.epoch as usize * self.batches + self.batch) as f64 / total as f64
    }
}

/// `left epoch 1/3 batch 30/81 loss 0.100 ETA 55 s`, as the CLI and the TUI show it.
impl std::fmt::Display for TrainProgress {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} epoch {}/{} batch {}/{} loss {:.3} ETA {:.0} s",
            self.arm.name(),
            self.epoch + 1,
            self.epochs,
            self.batch,
            self.batches,
            self.loss,
            self.eta_s
        )
    }
}

/// What training reports while it runs.
#[derive(Debug, Clone, PartialEq)]
pub enum TrainEvent {
    /// An arm's data is split and training starts.
    ArmStarted {
        arm: Arm,
        train_windows: usize,
        val_windows: usize,
        test_windows: usize,
    },
    Progress(TrainProgress),
    /// An epoch ended and was validated.
    EpochDone {
        arm: Arm,
        epoch: u32,
        train_loss: f32,
        val_loss: f32,
    },
}

/// One arm's trained model with its measurements.
#[derive(Debug, Clone)]
pub struct TrainedArm {
    /// The weights of the best epoch.
    pub model: Cnn,
    pub metrics: ModelMetrics,
}

/// Why training stopped without a model.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    #[error("training cancelled")]
    Cancelled,
    #[error(
        "the {} arm has {train} training and {val} validation windows: too few to train",
        arm.name()
    )]
    TooLittleData { arm: Arm, train: usize, val: usize },
    #[error("training the {} arm stopped unexpectedly (its thread panicked; see the log)", arm.name())]
    Crashed { arm: Arm },
}

/// The dataset's windows, normalised once, addressable by [`WindowRef`].
struct Inputs {
    values: Vec<f32>,
    labels: Vec<u32>,
    /// First row of each trial.
    trial_start: Vec<usize>,
}

impl Inputs {
    fn new(ds: &ArmDataset, norm: &Normalisation) -> Inputs {
        let mut values = vec![0.0; ds.windows() * CHANNELS_PER_ARM];
        let mut labels = Vec::with_capacity(ds.windows());
        let mut trial_start = Vec::with_capacity(ds.trials.len());
        let mut row = 0;
        for t in &ds.trials {
            trial_start.push(row);
            let n = t.len();
            normalise_into(
                norm,
                &t.windows_uv,
                &mut values[row * CHANNELS_PER_ARM..(row + n) * CHANNELS_PER_ARM],
            );
            labels.extend(std::iter::repeat_n(t.class, n));
            row += n;
        }
        Inputs {
            values,
            labels,
            trial_start,
        }
    }

    fn row(&self, r: WindowRef) -> usize {
        self.trial_start[r.0 as usize] + r.1 as usize
    }

    /// Copies the rows of `refs` into a batch.
    fn gather(&self, refs: &[WindowRef], xs: &mut Vec<f32>, ys: &mut Vec<u32>) {
        xs.clear();
        ys.clear();
        for &r in refs {
            let i = self.row(r);
            xs.extend_from_slice(&self.values[i * CHANNELS_PER_ARM..(i + 1) * CHANNELS_PER_ARM]);
            ys.push(self.labels[i]);
        }
    }
}

/// Windows evaluated per call (bounds the activations' memory).
const EVAL_CHUNK: usize = 512;

/// Mean cross-entropy and predictions of `model` on `refs`, in chunks.
fn evaluate(model: &Cnn, inputs: &Inputs, refs: &[WindowRef]) -> (f32, Vec<u32>) {
    let mut xs = Vec::new();
    let mut ys = Vec::new();
    let mut loss_sum = 0.0f64;
    let mut preds = Vec::with_capacity(refs.len());
    for chunk in refs.chunks(EVAL_CHUNK) {
        inputs.gather(chunk, &mut xs, &mut ys);
        let (loss, p) = model.evaluate(&xs, &ys);
        loss_sum += loss as f64 * chunk.len() as f64;
        preds.extend(p);
    }
    ((loss_sum / refs.len().max(1) as f64) as f32, preds)
}

/// `confusion[true][predicted]`.
pub fn confusion_matrix(n_classes: usize, truth: &[u32], predicted: &[u32]) -> Vec<Vec<u32>> {
    let mut m = vec![vec![0; n_classes]; n_classes];
    for (&t, &p) in truth.iter().zip(predicted) {
        if let Some(cell) = m
            .get_mut(t as usize)
            .and_then(|row| row.get_mut(p as usize))
        {
            *cell += 1;
        }
    }
    m
}

/// Trains one arm, from fresh weights or from `start` (fine-tuning; a start with another number
/// of classes is not used). `on_event` is called from this thread; training stops with
/// [`TrainError::Cancelled`] within one batch of `cancel` being set.
pub fn train_arm(
    ds: &ArmDataset,
    norm: &Normalisation,
    start: Option<Cnn>,
    cfg: &TrainConfig,
    cancel: &AtomicBool,
    on_event: &mut dyn FnMut(TrainEvent),
) -> Result<TrainedArm, TrainError> {
    let started = Instant::now();
    let arm = ds.arm;
    let Splits {
        mut train,
        val,
        test,
        ..
    } = split(ds, cfg.seed);
    if train.len() < cfg.batch_size.min(8) || val.is_empty() {
        return Err(TrainError::TooLittleData {
            arm,
            train: train.len(),
            val: val.len(),
        });
    }
    on_event(TrainEvent::ArmStarted {
        arm,
        train_windows: train.len(),
        val_windows: val.len(),
        test_windows: test.len(),
    });
    let inputs = Inputs::new(ds, norm);
    let model = match start {
        Some(m) if m.n_classes() == ds.classes.len() => m,
        _ => Cnn::new(ds.classes.len(), cfg.seed),
    };
    let mut trainer = Trainer::new(model, cfg.adam, cfg.threads.max(1));
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(cfg.seed ^ 0x0ba7_c4e5);
    let batches = train.len().div_ceil(cfg.batch_size);
    let mut best: Option<(f32, u32, Cnn)> = None;
    let (mut train_loss, mut val_loss) = (Vec::new(), Vec::new());
    let (mut xs, mut ys) = (Vec::new(), Vec::new());
    let mut steps_done = 0usize;
    for epoch in 0..cfg.epochs {
        train.shuffle(&mut rng);
        let mut sum = 0.0f64;
        let mut seen = 0usize;
        for (b, chunk) in train.chunks(cfg.batch_size).enumerate() {
            if cancel.load(Ordering::Relaxed) {
                return Err(TrainError::Cancelled);
            }
            inputs.gather(chunk, &mut xs, &mut ys);
            let loss = trainer.train_batch(&xs, &ys);
            sum += loss as f64 * chunk.len() as f64;
            seen += chunk.len();
            steps_done += 1;
            let elapsed_s = started.elapsed().as_secs_f32();
            let remaining = (cfg.epochs as usize * batches).saturating_sub(steps_done);
            on_event(TrainEvent::Progress(TrainProgress {
                arm,
                epoch,
                epochs: cfg.epochs,
                batch: b + 1,
                batches,
                loss: (sum / seen as f64) as f32,
                elapsed_s,
                eta_s: elapsed_s / steps_done as f32 * remaining as f32,
            }));
        }
        let epoch_train = (sum / seen.max(1) as f64) as f32;
        let (epoch_val, _) = evaluate(trainer.model(), &inputs, &val);
        train_loss.push(epoch_train);
        val_loss.push(epoch_val);
        on_event(TrainEvent::EpochDone {
            arm,
            epoch,
            train_loss: epoch_train,
            val_loss: epoch_val,
        });
        // NaN never compares lower, so a diverged epoch is never kept over a finite one.
        if best
            .as_ref()
            .is_none_or(|(l, _, _)| epoch_val < *l || l.is_nan())
        {
            best = Some((epoch_val, epoch, trainer.model().clone()));
        }
    }
    let (_, best_epoch, model) = best.unwrap_or_else(|| (f32::NAN, 0, trainer.into_model()));
    let (_, predicted) = evaluate(&model, &inputs, &test);
    let truth: Vec<u32> = test.iter().map(|&r| inputs.labels[inputs.row(r)]).collect();
    let correct = truth.iter().zip(&predicted).filter(|(t, p)| t == p).count();
    let metrics = ModelMetrics {
        test_accuracy: correct as f32 / truth.len().max(1) as f32,
        confusion: confusion_matrix(ds.classes.len(), &truth, &predicted),
        train_loss,
        val_loss,
        best_epoch,
        train_windows: train.len() as u32,
        val_windows: val.len() as u32,
        test_windows: test.len() as u32,
        train_seconds: started.elapsed().as_secs_f32(),
    };
    Ok(TrainedArm { model, metrics })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn confusion_counts_truth_rows_and_prediction_columns() {
        let m = confusion_matrix(3, &[0, 0, 1, 2, 2], &[0, 1, 1, 2, 0]);
        assert_eq!(m, vec![vec![1, 1, 0], vec![0, 1, 0], vec![1, 0, 1]]);
        // Out-of-range labels are ignored, not a panic.
        assert_eq!(
            confusion_matrix(2, &[5], &[0]),
            vec![vec![0, 0], vec![0, 0]]
        );
    }
}
