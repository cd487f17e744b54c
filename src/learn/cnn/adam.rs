//! Adam exactly as `torch.optim.Adam` with defaults (no weight decay, no amsgrad).

use super::model::{Dims, Params};
use super::simd::simd_fn;

/// Adam hyper-parameters; `Default` is PyTorch's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdamConfig {
    /// Learning rate.
    pub lr: f32,
    /// Decay of the first-moment estimate.
    pub beta1: f32,
    /// Decay of the second-moment estimate.
    pub beta2: f32,
    /// Added to the denominator.
    pub eps: f32,
}

impl Default for AdamConfig {
    fn default() -> Self {
        AdamConfig {
            lr: 1e-3,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
        }
    }
}

/// Moment estimates and step count.
#[derive(Clone, Debug)]
pub(crate) struct AdamState {
    pub m: Params,
    pub v: Params,
    pub step: i32,
}

impl AdamState {
    pub fn new(d: Dims) -> Self {
        AdamState {
            m: Params::zeros(d),
            v: Params::zeros(d),
            step: 0,
        }
    }
}

/// Step count's bias corrections: `(lr / (1 − β1ᵗ), √(1 − β2ᵗ))`.
pub(crate) fn corrections(cfg: &AdamConfig, step: i32) -> (f32, f32) {
    let bc1 = 1.0 - (cfg.beta1 as f64).powi(step);
    let bc2 = 1.0 - (cfg.beta2 as f64).powi(step);
    ((cfg.lr as f64 / bc1) as f32, bc2.sqrt() as f32)
}

simd_fn! {
/// One Adam update of a slice, in torch's order of operations:
/// `m ← β1 m + (1−β1) g; v ← β2 v + (1−β2) g²; p ← p − step_size · m / (√v / √bc2 + eps)`.
pub(crate) fn update(
    cfg: &AdamConfig,
    step_size: f32,
    bc2_sqrt: f32,
    p: &mut [f32],
    g: &[f32],
    m: &mut [f32],
    v: &mut [f32],
) {
    let (b1, b2) = (cfg.beta1, cfg.beta2);
    for (((p, &g), m), v) in p.iter_mut().zip(g).zip(m.iter_mut()).zip(v.iter_mut()) {
        *m += (1.0 - b1) * (g - *m); // torch: exp_avg.lerp_(grad, 1 − β1)
        *v = b2 * *v + (1.0 - b2) * g * g;
        let denom = v.sqrt() / bc2_sqrt + cfg.eps;
        *p -= step_size * *m / denom;
    }
}
}
