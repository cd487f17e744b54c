//! Fully connected layers (`y = x·Wᵀ + b`, PyTorch's `[out, in]` weights) and the softmax
//! cross-entropy head.

use super::gemm_f32::{Mat, matmul};
use super::simd::simd_fn;

simd_fn! {
/// `y[b, :] = bias + x[b, :]·Wᵀ` for `rows` inputs of width `k`; `w` is `[bias.len(), k]`.
pub(crate) fn forward(x: &[f32], w: &[f32], bias: &[f32], rows: usize, k: usize, y: &mut [f32]) {
    let m = bias.len();
    if rows <= DOT_ROWS {
        // A GEMM would first pack all of `w` (8 MiB for fc1); for a few rows, dot products
        // over its contiguous rows read it once.
        for (r, yr) in y[..rows * m].chunks_exact_mut(m).enumerate() {
            let xr = &x[r * k..(r + 1) * k];
            for ((yj, wj), b) in yr.iter_mut().zip(w.chunks_exact(k)).zip(bias) {
                *yj = b + dot(xr, wj);
            }
        }
        return;
    }
    for row in y[..rows * m].chunks_exact_mut(m) {
        row.copy_from_slice(bias);
    }
    matmul(rows, m, k, y, m, true, Mat::rows(x, k), Mat::rows_t(w, k));
}
}

simd_fn! {
/// `y = bias + x·Wᵀ` for one input row from the transposed weights `wt` (`[x.len(), m]`),
/// skipping zero inputs. fc1 of one window is bound by reading its 8 MiB of weights, and after
/// the ReLU about half of its inputs are zero, so skipping their weight rows halves it.
pub(crate) fn forward_sparse_t(x: &[f32], wt: &[f32], bias: &[f32], y: &mut [f32]) {
    const BLOCK: usize = 128;
    let m = bias.len();
    assert!(wt.len() >= x.len() * m && y.len() >= m);
    for (jb, yb) in y[..m].chunks_mut(BLOCK).enumerate() {
        let (j0, w) = (jb * BLOCK, yb.len());
        let mut acc = [0.0f32; BLOCK];
        acc[..w].copy_from_slice(&bias[j0..j0 + w]);
        for (i, &xi) in x.iter().enumerate() {
            if xi != 0.0 {
                let row = &wt[i * m + j0..i * m + j0 + w];
                for (a, &v) in acc[..w].iter_mut().zip(row) {
                    *a += xi * v;
                }
            }
        }
        yb.copy_from_slice(&acc[..w]);
    }
}
}

/// The transpose of a row-major `rows × cols` matrix.
pub(crate) fn transpose(w: &[f32], rows: usize, cols: usize) -> Vec<f32> {
    let mut t = vec![0.0f32; rows * cols];
    for (r, row) in w[..rows * cols].chunks_exact(cols).enumerate() {
        for (c, &v) in row.iter().enumerate() {
            t[c * rows + r] = v;
        }
    }
    t
}

/// Up to this many input rows, [`forward`] uses dot products instead of a GEMM.
const DOT_ROWS: usize = 2;

/// `Σ a·b` in 16 partial sums (vectorisable).
#[inline(always)]
fn dot(a: &[f32], b: &[f32]) -> f32 {
    const L: usize = 16;
    let mut acc = [0.0f32; L];
    let (ca, cb) = (a.chunks_exact(L), b.chunks_exact(L));
    let tail: f32 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for l in 0..L {
            acc[l] += x[l] * y[l];
        }
    }
    acc.iter().sum::<f32>() + tail
}

/// Parameter gradients: `dw += dyᵀ·x`, `db += Σ_b dy`.
pub(crate) fn backward_params(
    dy: &[f32],
    x: &[f32],
    rows: usize,
    k: usize,
    dw: &mut [f32],
    db: &mut [f32],
) {
    let m = db.len();
    matmul(m, k, rows, dw, k, true, Mat::rows_t(dy, m), Mat::rows(x, k));
    for row in dy[..rows * m].chunks_exact(m) {
        for (g, v) in db.iter_mut().zip(row) {
            *g += v;
        }
    }
}

/// Input gradient: `dx = dy·W`.
pub(crate) fn backward_input(dy: &[f32], w: &[f32], rows: usize, k: usize, dx: &mut [f32]) {
    let m = w.len() / k;
    matmul(rows, k, m, dx, k, false, Mat::rows(dy, m), Mat::rows(w, k));
}

/// In-place ReLU.
pub(crate) fn relu(v: &mut [f32]) {
    for x in v {
        *x = x.max(0.0);
    }
}

/// In-place softmax of each `k`-wide row of logits.
pub(crate) fn softmax_rows(v: &mut [f32], k: usize) {
    for row in v.chunks_exact_mut(k) {
        let mx = row.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let mut s = 0.0f32;
        for x in row.iter_mut() {
            *x = (*x - mx).exp();
            s += *x;
        }
        for x in row.iter_mut() {
            *x /= s;
        }
    }
}

/// Softmax of `logits` in place, returning `Σ −log p[label]` (f64) and writing
/// `dlogits = (p − onehot)/batch` (the gradient of the batch-mean cross-entropy).
pub(crate) fn softmax_cross_entropy(
    logits: &mut [f32],
    labels: &[u32],
    k: usize,
    batch: usize,
    dlogits: &mut [f32],
) -> f64 {
    let mut loss = 0.0f64;
    let inv_b = 1.0 / batch as f32;
    for ((row, d), &l) in logits
        .chunks_exact_mut(k)
        .zip(dlogits.chunks_exact_mut(k))
        .zip(labels)
    {
        let mx = row.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let mut s = 0.0f64;
        for x in row.iter() {
            s += ((*x - mx) as f64).exp();
        }
        let log_s = s.ln();
        loss += log_s - (row[l as usize] - mx) as f64;
        for (j, (x, g)) in row.iter_mut().zip(d.iter_mut()).enumerate() {
            let p = (((*x - mx) as f64) - log_s).exp() as f32;
            *x = p;
            *g = (p - if j == l as usize { 1.0 } else { 0.0 }) * inv_b;
        }
    }
    loss
}
