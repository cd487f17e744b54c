//! BatchNorm2d as PyTorch computes it, fused with the ReLU that follows it. Statistics are
//! per channel over the batch and grid; each core computes partial sums of its share of the
//! batch, and the caller adds them up.

use super::INPUT_LEN;
use super::simd::{select, simd_fn};

/// PyTorch's BatchNorm eps.
pub(crate) const EPS: f32 = 1e-5;
/// PyTorch's BatchNorm momentum of the running stats.
pub(crate) const MOMENTUM: f32 = 0.1;

simd_fn! {
/// Per-channel `(Σx, Σx²)` of a channel-major `[c, n]` tensor: f32 partial sums over
/// `LANES` lanes of each window, added up in f64 so that the variance `E[x²] − E[x]²` keeps
/// its precision.
pub(crate) fn channel_sums(y: &[f32], c: usize, n: usize, sums: &mut [(f64, f64)]) {
    for (row, s) in y[..c * n].chunks_exact(n).zip(sums.iter_mut()) {
        let (mut a, mut b) = (0.0f64, 0.0f64);
        for win in row.chunks_exact(INPUT_LEN) {
            let (mut pa, mut pb) = ([0.0f32; LANES], [0.0f32; LANES]);
            for ch in win.chunks_exact(LANES) {
                for l in 0..LANES {
                    pa[l] += ch[l];
                    pb[l] += ch[l] * ch[l];
                }
            }
            a += pa.iter().sum::<f32>() as f64;
            b += pb.iter().sum::<f32>() as f64;
        }
        *s = (a, b);
    }
}
}

/// Lanes of the reductions below: independent partial sums, so the compiler vectorises them
/// (a single f32 accumulator forces sequential adds). `INPUT_LEN` is a multiple.
const LANES: usize = 16;

/// Batch statistics of one BatchNorm layer in train mode.
#[derive(Clone, Debug, Default)]
pub(crate) struct BatchStats {
    pub mean: Vec<f32>,
    pub inv_std: Vec<f32>,
    /// `γ·inv_std`: the multiplier of the fused normalise-and-scale.
    pub scale: Vec<f32>,
    /// `β − mean·scale`.
    pub shift: Vec<f32>,
    /// Values per channel, `B·H·W`.
    pub count: usize,
}

impl BatchStats {
    /// Statistics from summed `(Σx, Σx²)` over `count` values per channel; also updates the
    /// running stats as PyTorch does (momentum, unbiased variance).
    pub fn from_sums(
        sums: &[(f64, f64)],
        count: usize,
        gamma: &[f32],
        beta: &[f32],
        running_mean: &mut [f32],
        running_var: &mut [f32],
    ) -> BatchStats {
        let c = gamma.len();
        let mut st = BatchStats {
            mean: Vec::with_capacity(c),
            inv_std: Vec::with_capacity(c),
            scale: Vec::with_capacity(c),
            shift: Vec::with_capacity(c),
            count,
        };
        let m = count as f64;
        for ch in 0..c {
            let (s, s2) = sums[ch];
            let mean = s / m;
            let var = (s2 / m - mean * mean).max(0.0);
            let inv_std = 1.0 / (var + EPS as f64).sqrt();
            let scale = gamma[ch] as f64 * inv_std;
            st.mean.push(mean as f32);
            st.inv_std.push(inv_std as f32);
            st.scale.push(scale as f32);
            st.shift.push((beta[ch] as f64 - mean * scale) as f32);
            let unbiased = if count > 1 { var * m / (m - 1.0) } else { var };
            running_mean[ch] = (1.0 - MOMENTUM) * running_mean[ch] + MOMENTUM * mean as f32;
            running_var[ch] = (1.0 - MOMENTUM) * running_var[ch] + MOMENTUM * unbiased as f32;
        }
        st
    }
}

/// Eval-mode `(scale, shift)` from running stats.
pub(crate) fn eval_affine(
    gamma: &[f32],
    beta: &[f32],
    mean: &[f32],
    var: &[f32],
) -> (Vec<f32>, Vec<f32>) {
    let scale: Vec<f32> = gamma
        .iter()
        .zip(var)
        .map(|(g, v)| g / (v + EPS).sqrt())
        .collect();
    let shift = beta
        .iter()
        .zip(mean)
        .zip(&scale)
        .map(|((b, m), s)| b - m * s)
        .collect();
    (scale, shift)
}

simd_fn! {
/// `out = relu(y·scale + shift)` per channel, channel-major in and out.
pub(crate) fn affine_relu(y: &[f32], scale: &[f32], shift: &[f32], n: usize, out: &mut [f32]) {
    for (ch, (yr, or)) in y.chunks_exact(n).zip(out.chunks_exact_mut(n)).enumerate() {
        let (s, t) = (scale[ch], shift[ch]);
        for (o, &v) in or.iter_mut().zip(yr) {
            *o = (v * s + t).max(0.0);
        }
    }
}
}

simd_fn! {
/// `flat[b, ch·HW + p] = relu(y[ch, b·HW + p]·scale + shift)`: the fused BN+ReLU that also
/// flattens to PyTorch's `[B, C·H·W]` order for the fully connected layer.
pub(crate) fn affine_relu_flat(
    y: &[f32],
    scale: &[f32],
    shift: &[f32],
    c: usize,
    windows: usize,
    flat: &mut [f32],
) {
    let n = windows * INPUT_LEN;
    for ch in 0..c {
        let (s, t) = (scale[ch], shift[ch]);
        let yr = &y[ch * n..(ch + 1) * n];
        for (b, src) in yr.chunks_exact(INPUT_LEN).enumerate() {
            let dst = &mut flat[(b * c + ch) * INPUT_LEN..(b * c + ch + 1) * INPUT_LEN];
            for (o, &v) in dst.iter_mut().zip(src) {
                *o = (v * s + t).max(0.0);
            }
        }
    }
}
}

/// Where an activation and its gradient live: channel-major `[C, B·HW]` or flat `[B, C·HW]`.
#[derive(Clone, Copy)]
pub(crate) enum Layout {
    ChannelMajor,
    Flat,
}

/// Offset of value `p` of window `b`, channel `ch`.
#[inline(always)]
fn at(layout: Layout, c: usize, n: usize, ch: usize, b: usize) -> usize {
    match layout {
        Layout::ChannelMajor => ch * n + b * INPUT_LEN,
        Layout::Flat => (b * c + ch) * INPUT_LEN,
    }
}

simd_fn! {
/// Backward, first half: per-channel partial `(Σg, Σg·x̂)` with `g = da·[a > 0]` (the ReLU
/// gradient) and `x̂ = (y − mean)·inv_std`. `da` and `a` are in `layout`, `y` channel-major.
#[allow(clippy::too_many_arguments)]
pub(crate) fn backward_sums(
    da: &[f32],
    a: &[f32],
    layout: Layout,
    y: &[f32],
    st: &BatchStats,
    c: usize,
    windows: usize,
    sums: &mut [(f64, f64)],
) {
    let n = windows * INPUT_LEN;
    for (ch, s) in sums.iter_mut().enumerate().take(c) {
        let (mean, inv) = (st.mean[ch], st.inv_std[ch]);
        let (mut sg, mut sgx) = (0.0f64, 0.0f64);
        for b in 0..windows {
            let o = at(layout, c, n, ch, b);
            let yo = ch * n + b * INPUT_LEN;
            let (da, a, y) = (
                &da[o..o + INPUT_LEN],
                &a[o..o + INPUT_LEN],
                &y[yo..yo + INPUT_LEN],
            );
            let (mut pg, mut pgx) = ([0.0f32; LANES], [0.0f32; LANES]);
            for ((da, a), y) in da
                .chunks_exact(LANES)
                .zip(a.chunks_exact(LANES))
                .zip(y.chunks_exact(LANES))
            {
                for l in 0..LANES {
                    let g = select(a[l] > 0.0, da[l]);
                    pg[l] += g;
                    pgx[l] += g * (y[l] - mean);
                }
            }
            sg += pg.iter().sum::<f32>() as f64;
            sgx += pgx.iter().sum::<f32>() as f64;
        }
        *s = (sg, sgx * inv as f64);
    }
}
}

simd_fn! {
/// Backward, second half: `dy = γ·inv_std·(g − Σg/M − x̂·Σg·x̂/M)` written over `y`
/// (channel-major), from the batch totals `(Σg, Σg·x̂)`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn backward_input(
    da: &[f32],
    a: &[f32],
    layout: Layout,
    y: &mut [f32],
    st: &BatchStats,
    gamma: &[f32],
    totals: &[(f64, f64)],
    c: usize,
    windows: usize,
) {
    let n = windows * INPUT_LEN;
    let m = st.count as f32;
    for ch in 0..c {
        let (mean, inv) = (st.mean[ch], st.inv_std[ch]);
        let k = gamma[ch] * inv;
        let mg = totals[ch].0 as f32 / m;
        let mgx = totals[ch].1 as f32 / m;
        for b in 0..windows {
            let o = at(layout, c, n, ch, b);
            let yo = ch * n + b * INPUT_LEN;
            let (da, a) = (&da[o..o + INPUT_LEN], &a[o..o + INPUT_LEN]);
            for ((y, &d), &a) in y[yo..yo + INPUT_LEN].iter_mut().zip(da).zip(a) {
                let g = select(a > 0.0, d);
                let xh = (*y - mean) * inv;
                *y = k * (g - mg - xh * mgx);
            }
        }
    }
}
}
