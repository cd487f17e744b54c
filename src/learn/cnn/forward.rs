//! The forward pass in stages, shared by eval-mode prediction and the training step (which
//! runs the BatchNorm statistics between stages across cores).

use std::sync::OnceLock;

use super::INPUT_LEN;
use super::batchnorm::{affine_relu, affine_relu_flat, eval_affine};
use super::conv::{self, Weights};
use super::linear;
use super::model::{Cnn, Dims, Params};
use super::workspace::Workspace;

/// The two convolutions' weights prepared for `conv` (once per training step; cached by a
/// model for prediction).
#[derive(Clone, Debug)]
pub(crate) struct ConvWeights {
    pub conv1: Weights,
    pub conv2: Weights,
}

impl ConvWeights {
    pub fn new(p: &Params, d: Dims) -> ConvWeights {
        let c = d.channels;
        ConvWeights {
            conv1: Weights::forward(&p.conv1_w, c, 1),
            conv2: Weights::forward(&p.conv2_w, c, c),
        }
    }

    /// Re-prepares from changed parameters, reusing the allocations.
    pub fn update(&mut self, p: &Params, d: Dims) {
        let c = d.channels;
        self.conv1.set_forward(&p.conv1_w, c, 1);
        self.conv2.set_forward(&p.conv2_w, c, c);
    }
}

/// What eval-mode prediction derives from the weights once: the convolutions prepared for
/// `conv`, and fc1's weights transposed (`[flat, hidden]`) for [`linear::forward_sparse_t`].
#[derive(Clone, Debug)]
pub(crate) struct Prepared {
    pub conv: ConvWeights,
    pub fc1_t: Vec<f32>,
}

/// A model's [`Prepared`] weights: made on first use, dropped whenever the weights change.
/// Derived from the weights, so ignored by `PartialEq`.
#[derive(Clone, Default)]
pub(crate) struct PreparedCache(OnceLock<Prepared>);

impl PreparedCache {
    pub fn get(&self, p: &Params, d: Dims) -> &Prepared {
        self.0.get_or_init(|| Prepared {
            conv: ConvWeights::new(p, d),
            fc1_t: linear::transpose(&p.fc1_w, d.hidden, d.flat()),
        })
    }

    pub fn clear(&mut self) {
        self.0 = OnceLock::new();
    }
}

impl PartialEq for PreparedCache {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl std::fmt::Debug for PreparedCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let state = if self.0.get().is_some() {
            "ready"
        } else {
            "empty"
        };
        write!(f, "PreparedCache({state})")
    }
}

/// conv1 on `windows` windows of `xs`: `y1` (pre-BN).
pub(crate) fn conv1(p: &Params, cw: &ConvWeights, ws: &mut Workspace, xs: &[f32], windows: usize) {
    // The input is one channel, so its row-major windows already are `[1, B·HW]`.
    let b = Some(p.conv1_b.as_slice());
    conv::forward(&cw.conv1, b, xs, windows, &mut ws.y1, &mut ws.conv);
}

/// bn1+relu with `(scale, shift)`, then conv2: `a1`, `y2` (pre-BN).
pub(crate) fn block2(
    p: &Params,
    cw: &ConvWeights,
    ws: &mut Workspace,
    windows: usize,
    scale: &[f32],
    shift: &[f32],
) {
    let n = windows * INPUT_LEN;
    let c = ws.dims.channels;
    affine_relu(&ws.y1[..c * n], scale, shift, n, &mut ws.a1[..c * n]);
    let b = Some(p.conv2_b.as_slice());
    conv::forward(&cw.conv2, b, &ws.a1, windows, &mut ws.y2, &mut ws.conv);
}

/// bn2+relu+flatten with `(scale, shift)`, fc1+relu, fc2: `flat`, `h1`, logits in `probs`.
/// With `fc1_t` (fc1's transposed weights), a single window's fc1 skips its zero inputs.
pub(crate) fn head(
    p: &Params,
    fc1_t: Option<&[f32]>,
    ws: &mut Workspace,
    windows: usize,
    scale: &[f32],
    shift: &[f32],
) {
    let d = ws.dims;
    affine_relu_flat(&ws.y2, scale, shift, d.channels, windows, &mut ws.flat);
    match fc1_t {
        Some(wt) if windows == 1 => {
            linear::forward_sparse_t(&ws.flat[..d.flat()], wt, &p.fc1_b, &mut ws.h1)
        }
        _ => linear::forward(&ws.flat, &p.fc1_w, &p.fc1_b, windows, d.flat(), &mut ws.h1),
    }
    linear::relu(&mut ws.h1[..windows * d.hidden]);
    linear::forward(&ws.h1, &p.fc2_w, &p.fc2_b, windows, d.hidden, &mut ws.probs);
}

/// Eval-mode forward of `windows` windows: probabilities in `ws.probs`.
pub(crate) fn eval(model: &Cnn, ws: &mut Workspace, xs: &[f32], windows: usize) {
    debug_assert!(ws.fits(model.dims, windows));
    let p = &model.params;
    let prep = model.prepared();
    let (s1, t1) = eval_affine(&p.bn1_w, &p.bn1_b, &model.bn1.mean, &model.bn1.var);
    let (s2, t2) = eval_affine(&p.bn2_w, &p.bn2_b, &model.bn2.mean, &model.bn2.var);
    conv1(p, &prep.conv, ws, xs, windows);
    block2(p, &prep.conv, ws, windows, &s1, &t1);
    head(p, Some(&prep.fc1_t), ws, windows, &s2, &t2);
    let k = model.dims.classes;
    linear::softmax_rows(&mut ws.probs[..windows * k], k);
}
