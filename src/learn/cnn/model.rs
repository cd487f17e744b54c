//! The model's tensors (PyTorch `state_dict` names and shapes), its seeded PyTorch-default
//! initialisation, and eval-mode prediction.

use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

use super::error::CnnError;
use super::forward::{self, Prepared, PreparedCache};
use super::workspace::Workspace;
use super::{CHANNELS, HIDDEN, INPUT_LEN};

/// Layer widths. The paper's model is `CHANNELS`/`HIDDEN`; tests use narrow ones so finite
/// differences stay cheap.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Dims {
    pub channels: usize,
    pub hidden: usize,
    pub classes: usize,
}

impl Dims {
    /// Length of the flattened conv output, fc1's input.
    pub fn flat(&self) -> usize {
        self.channels * INPUT_LEN
    }
}

/// The learnable tensors, each row-major in PyTorch's layout.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Params {
    pub conv1_w: Vec<f32>,
    pub conv1_b: Vec<f32>,
    pub bn1_w: Vec<f32>,
    pub bn1_b: Vec<f32>,
    pub conv2_w: Vec<f32>,
    pub conv2_b: Vec<f32>,
    pub bn2_w: Vec<f32>,
    pub bn2_b: Vec<f32>,
    pub fc1_w: Vec<f32>,
    pub fc1_b: Vec<f32>,
    pub fc2_w: Vec<f32>,
    pub fc2_b: Vec<f32>,
}

/// `state_dict` names of the learnable tensors, in [`Params::tensors`] order.
pub(crate) const PARAM_NAMES: [&str; 12] = [
    "conv1.weight",
    "conv1.bias",
    "bn1.weight",
    "bn1.bias",
    "conv2.weight",
    "conv2.bias",
    "bn2.weight",
    "bn2.bias",
    "fc1.weight",
    "fc1.bias",
    "fc2.weight",
    "fc2.bias",
];

/// Every float tensor of the `state_dict`: the parameters, then the BatchNorm running stats.
pub const TENSOR_NAMES: [&str; 16] = [
    "conv1.weight",
    "conv1.bias",
    "bn1.weight",
    "bn1.bias",
    "conv2.weight",
    "conv2.bias",
    "bn2.weight",
    "bn2.bias",
    "fc1.weight",
    "fc1.bias",
    "fc2.weight",
    "fc2.bias",
    "bn1.running_mean",
    "bn1.running_var",
    "bn2.running_mean",
    "bn2.running_var",
];

impl Params {
    /// All zeros (gradient buffers, Adam moments).
    pub fn zeros(d: Dims) -> Params {
        let c = d.channels;
        Params {
            conv1_w: vec![0.0; c * 9],
            conv1_b: vec![0.0; c],
            bn1_w: vec![0.0; c],
            bn1_b: vec![0.0; c],
            conv2_w: vec![0.0; c * c * 9],
            conv2_b: vec![0.0; c],
            bn2_w: vec![0.0; c],
            bn2_b: vec![0.0; c],
            fc1_w: vec![0.0; d.hidden * d.flat()],
            fc1_b: vec![0.0; d.hidden],
            fc2_w: vec![0.0; d.classes * d.hidden],
            fc2_b: vec![0.0; d.classes],
        }
    }

    /// The tensors in [`PARAM_NAMES`] order.
    pub fn tensors(&self) -> [&Vec<f32>; 12] {
        [
            &self.conv1_w,
            &self.conv1_b,
            &self.bn1_w,
            &self.bn1_b,
            &self.conv2_w,
            &self.conv2_b,
            &self.bn2_w,
            &self.bn2_b,
            &self.fc1_w,
            &self.fc1_b,
            &self.fc2_w,
            &self.fc2_b,
        ]
    }

    /// The tensors in [`PARAM_NAMES`] order, mutably.
    pub fn tensors_mut(&mut self) -> [&mut Vec<f32>; 12] {
        [
            &mut self.conv1_w,
            &mut self.conv1_b,
            &mut self.bn1_w,
            &mut self.bn1_b,
            &mut self.conv2_w,
            &mut self.conv2_b,
            &mut self.bn2_w,
            &mut self.bn2_b,
            &mut self.fc1_w,
            &mut self.fc1_b,
            &mut self.fc2_w,
            &mut self.fc2_b,
        ]
    }

    /// Sets every value to zero, keeping the allocations.
    pub fn fill_zero(&mut self) {
        for t in self.tensors_mut() {
            t.fill(0.0);
        }
    }
}

/// BatchNorm running statistics of one layer.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct RunningStats {
    pub mean: Vec<f32>,
    pub var: Vec<f32>,
    /// PyTorch's `num_batches_tracked`.
    pub batches: i64,
}

impl RunningStats {
    fn new(c: usize) -> Self {
        RunningStats {
            mean: vec![0.0; c],
            var: vec![1.0; c],
            batches: 0,
        }
    }
}

/// The gesture CNN: weights and BatchNorm running statistics.
#[derive(Clone, Debug, PartialEq)]
pub struct Cnn {
    pub(crate) dims: Dims,
    pub(crate) params: Params,
    pub(crate) bn1: RunningStats,
    pub(crate) bn2: RunningStats,
    /// The weights prepared for prediction; cleared whenever `params` change.
    pub(crate) prepared: PreparedCache,
}

/// `U(-1/√fan_in, 1/√fan_in)`: PyTorch's default for Conv2d/Linear weights
/// (kaiming_uniform with a = √5) and biases alike.
fn fill_uniform(rng: &mut Xoshiro256PlusPlus, t: &mut [f32], fan_in: usize) {
    let bound = 1.0 / (fan_in as f32).sqrt();
    for v in t {
        *v = rng.random_range(-bound..bound);
    }
}

impl Cnn {
    /// The paper's model for `n_classes` classes (at least 1), PyTorch-default initialisation
    /// drawn from `seed`.
    pub fn new(n_classes: usize, seed: u64) -> Cnn {
        Cnn::with_dims(
            Dims {
                channels: CHANNELS,
                hidden: HIDDEN,
                classes: n_classes.max(1),
            },
            seed,
        )
    }

    pub(crate) fn with_dims(dims: Dims, seed: u64) -> Cnn {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut p = Params::zeros(dims);
        let c = dims.channels;
        fill_uniform(&mut rng, &mut p.conv1_w, 9);
        fill_uniform(&mut rng, &mut p.conv1_b, 9);
        fill_uniform(&mut rng, &mut p.conv2_w, c * 9);
        fill_uniform(&mut rng, &mut p.conv2_b, c * 9);
        fill_uniform(&mut rng, &mut p.fc1_w, dims.flat());
        fill_uniform(&mut rng, &mut p.fc1_b, dims.flat());
        fill_uniform(&mut rng, &mut p.fc2_w, dims.hidden);
        fill_uniform(&mut rng, &mut p.fc2_b, dims.hidden);
        p.bn1_w.fill(1.0);
        p.bn2_w.fill(1.0);
        Cnn {
            dims,
            params: p,
            bn1: RunningStats::new(c),
            bn2: RunningStats::new(c),
            prepared: PreparedCache::default(),
        }
    }

    /// Number of output classes.
    pub fn n_classes(&self) -> usize {
        self.dims.classes
    }

    /// The values of a float tensor by `state_dict` name (see [`TENSOR_NAMES`]), row-major.
    pub fn tensor(&self, name: &str) -> Option<&[f32]> {
        let p = &self.params;
        Some(match name {
            "bn1.running_mean" => &self.bn1.mean,
            "bn1.running_var" => &self.bn1.var,
            "bn2.running_mean" => &self.bn2.mean,
            "bn2.running_var" => &self.bn2.var,
            _ => {
                let i = PARAM_NAMES.iter().position(|n| *n == name)?;
                p.tensors()[i].as_slice()
            }
        })
    }

    /// The shape of a float tensor by `state_dict` name, as PyTorch has it.
    pub fn tensor_shape(&self, name: &str) -> Option<Vec<usize>> {
        let d = self.dims;
        let c = d.channels;
        Some(match name {
            "conv1.weight" => vec![c, 1, 3, 3],
            "conv2.weight" => vec![c, c, 3, 3],
            "fc1.weight" => vec![d.hidden, d.flat()],
            "fc1.bias" => vec![d.hidden],
            "fc2.weight" => vec![d.classes, d.hidden],
            "fc2.bias" => vec![d.classes],
            n if TENSOR_NAMES.contains(&n) => vec![c],
            _ => return None,
        })
    }

    /// Replaces a float tensor by `state_dict` name (row-major values of its full shape),
    /// e.g. to load weights defined elsewhere.
    pub fn set_tensor(&mut self, name: &str, values: &[f32]) -> Result<(), CnnError> {
        let expected = self
            .tensor(name)
            .ok_or_else(|| CnnError::UnknownTensor(name.to_string()))?
            .len();
        if values.len() != expected {
            return Err(CnnError::BadTensor {
                name: name.to_string(),
                expected: format!("{expected} values"),
                found: format!("{} values", values.len()),
            });
        }
        let dst = match name {
            "bn1.running_mean" => &mut self.bn1.mean,
            "bn1.running_var" => &mut self.bn1.var,
            "bn2.running_mean" => &mut self.bn2.mean,
            "bn2.running_var" => &mut self.bn2.var,
            _ => {
                let i = PARAM_NAMES.iter().position(|n| *n == name);
                i.and_then(|i| self.params.tensors_mut().into_iter().nth(i))
                    .ok_or_else(|| CnnError::UnknownTensor(name.to_string()))?
            }
        };
        dst.copy_from_slice(values);
        self.prepared.clear();
        Ok(())
    }

    /// The weights prepared for prediction.
    pub(crate) fn prepared(&self) -> &Prepared {
        self.prepared.get(&self.params, self.dims)
    }

    /// PyTorch's `num_batches_tracked` of (bn1, bn2).
    pub fn batches_tracked(&self) -> (i64, i64) {
        (self.bn1.batches, self.bn2.batches)
    }

    /// Eval mode, one window (`INPUT_LEN` values, already normalised) → one probability per
    /// class in `out` (`n_classes` long). On wrong lengths `out` is filled with NaN; see
    /// [`Cnn::try_predict_proba`] for the error.
    pub fn predict_proba(&self, x: &[f32], out: &mut [f32]) {
        if self.try_predict_proba(x, out).is_err() {
            out.fill(f32::NAN);
        }
    }

    /// [`Cnn::predict_proba`] that reports wrong lengths.
    pub fn try_predict_proba(&self, x: &[f32], out: &mut [f32]) -> Result<(), CnnError> {
        check_len("window", INPUT_LEN, x.len())?;
        check_len("probabilities", self.dims.classes, out.len())?;
        SINGLE.with_borrow_mut(|slot| {
            let ws = match slot {
                Some(ws) if ws.fits(self.dims, 1) => ws,
                _ => slot.insert(Workspace::new(self.dims, 1)),
            };
            forward::eval(self, ws, x, 1);
            out.copy_from_slice(&ws.probs[..self.dims.classes]);
        });
        Ok(())
    }

    /// Eval mode, `n` windows row-major → `n · n_classes` probabilities. Empty if `xs` is not
    /// `n · INPUT_LEN` long.
    pub fn predict_proba_batch(&self, xs: &[f32], n: usize) -> Vec<f32> {
        if n.checked_mul(INPUT_LEN) != Some(xs.len()) {
            return Vec::new();
        }
        let k = self.dims.classes;
        let mut out = vec![0.0f32; n * k];
        let chunk = EVAL_CHUNK.min(n.max(1));
        let mut ws = Workspace::new(self.dims, chunk);
        for (xc, oc) in xs.chunks(chunk * INPUT_LEN).zip(out.chunks_mut(chunk * k)) {
            let nb = xc.len() / INPUT_LEN;
            forward::eval(self, &mut ws, xc, nb);
            oc.copy_from_slice(&ws.probs[..nb * k]);
        }
        out
    }

    /// Eval mode mean cross-entropy (natural log) and argmax predictions. NaN and no
    /// predictions on bad input; see [`Cnn::try_evaluate`].
    pub fn evaluate(&self, xs: &[f32], labels: &[u32]) -> (f32, Vec<u32>) {
        self.try_evaluate(xs, labels)
            .unwrap_or((f32::NAN, Vec::new()))
    }

    /// [`Cnn::evaluate`] that reports bad input.
    pub fn try_evaluate(&self, xs: &[f32], labels: &[u32]) -> Result<(f32, Vec<u32>), CnnError> {
        check_batch(xs, labels, self.dims.classes)?;
        let n = labels.len();
        let k = self.dims.classes;
        let probs = self.predict_proba_batch(xs, n);
        let mut loss = 0.0f64;
        let mut pred = Vec::with_capacity(n);
        for (p, &l) in probs.chunks(k).zip(labels) {
            loss -= (p[l as usize].max(f32::MIN_POSITIVE) as f64).ln();
            let best = p
                .iter()
                .enumerate()
                .fold((0usize, f32::NEG_INFINITY), |a, (i, &v)| {
                    if v > a.1 { (i, v) } else { a }
                });
            pred.push(best.0 as u32);
        }
        Ok(((loss / n as f64) as f32, pred))
    }
}

/// Windows per eval-mode forward pass (bounds the workspace).
const EVAL_CHUNK: usize = 64;

thread_local! {
    /// One window's eval workspace per thread, so single-window prediction allocates nothing.
    static SINGLE: std::cell::RefCell<Option<Workspace>> = const { std::cell::RefCell::new(None) };
}

pub(crate) fn check_len(what: &'static str, expected: usize, got: usize) -> Result<(), CnnError> {
    if expected == got {
        Ok(())
    } else {
        Err(CnnError::BadLength {
            what,
            expected,
            got,
        })
    }
}

/// A batch of `labels.len()` windows with labels below `n_classes`.
pub(crate) fn check_batch(xs: &[f32], labels: &[u32], n_classes: usize) -> Result<(), CnnError> {
    if labels.is_empty() {
        return Err(CnnError::EmptyBatch);
    }
    check_len("windows", labels.len() * INPUT_LEN, xs.len())?;
    if let Some((index, &label)) = labels
        .iter()
        .enumerate()
        .find(|(_, l)| **l as usize >= n_classes)
    {
        return Err(CnnError::BadLabel {
            index,
            label,
            n_classes,
        });
    }
    Ok(())
}
