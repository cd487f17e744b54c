//! Winograd's F(2×2, 3×3) (`winograd`) with its 16 products per block of windows done by the
//! `gemm` crate: the wide convolutions' fast path on CPUs without AVX-512F (AMD before Zen 4,
//! many Intel client parts and cloud guests), where the alternative is im2col + the same GEMM
//! with 2.25× the multiply-adds and a 9×-inflated input matrix. The transforms are compiled
//! for AVX2 where present (`simd_fn!`); the GEMM picks its own kernels at run time.
//!
//! A block of `BLOCK` windows is transformed at once, so each product is
//! `[c_out × c_in] · [c_in × 32·BLOCK]` (128 × 128 × 512 for conv2), large enough for the
//! GEMM's packing to pay off while the block's transformed inputs and products (4 MB each)
//! stay in the last-level cache.

use super::INPUT_LEN;
use super::gemm_f32::{Mat, matmul};
use super::simd::simd_fn;
use super::winograd::{
    TILES, WinoPacked, WinoScratch, XI, add_kernel_grads, transform_input, transform_output,
    transform_output_grad,
};

/// Windows per block of the products.
const BLOCK: usize = 16;

/// `out[co, :] = bias[co] (or 0) + conv(x)[co, :]` for `windows` windows, channel-major
/// `[c, n]` with `n = windows·INPUT_LEN`; `w` in one block of all output channels
/// ([`WinoPacked::whole`]).
///
/// # Panics
/// If a slice is shorter than its shape or the weights are packed in blocks.
pub(crate) fn conv3x3(
    w: &WinoPacked,
    bias: Option<&[f32]>,
    x: &[f32],
    windows: usize,
    out: &mut [f32],
    s: &mut WinoScratch,
) {
    let n = windows * INPUT_LEN;
    let (c_out, c_in) = w.shape();
    assert_eq!(w.block(), c_out.max(1), "weights packed in blocks");
    assert!(x.len() >= c_in * n && out.len() >= c_out * n);
    assert!(bias.is_none_or(|b| b.len() >= c_out));
    assert_eq!(w.data.len(), XI * c_in * c_out);
    for w0 in (0..windows).step_by(BLOCK) {
        let wins = BLOCK.min(windows - w0);
        let k = wins * TILES;
        s.v.resize(XI * c_in * k, 0.0);
        s.m.resize(XI * c_out * k, 0.0);
        transform_inputs(x, n, w0, wins, c_in, &mut s.v);
        for xi in 0..XI {
            // M[xi] = U[xi] · V[xi]; the packed `[c_in][c_out]` is U's transpose.
            let u = Mat::rows_t(&w.data[xi * c_in * c_out..][..c_in * c_out], c_out);
            let v = Mat::rows(&s.v[xi * c_in * k..][..c_in * k], k);
            let m = &mut s.m[xi * c_out * k..][..c_out * k];
            matmul(c_out, k, c_in, m, k, false, u, v);
        }
        transform_outputs(&s.m, c_out, w0, wins, n, bias.unwrap_or(&[]), out);
    }
}

simd_fn! {
/// The input transform of windows `w0..w0 + wins` of every channel of `x` (`[c_in, n]`) into
/// `v[xi][ci][t]`, `t` over the block's tiles.
fn transform_inputs(x: &[f32], n: usize, w0: usize, wins: usize, c_in: usize, v: &mut [f32]) {
    let k = wins * TILES;
    for ci in 0..c_in {
        for win in 0..wins {
            let src = &x[ci * n + (w0 + win) * INPUT_LEN..][..INPUT_LEN];
            transform_input(src, ci, c_in, k, win * TILES, v);
        }
    }
}
}

simd_fn! {
/// The output transform of a block's products `m[xi][co][t]` into windows `w0..w0 + wins` of
/// `out` (`[c_out, n]`), plus `bias[co]` (none when empty).
fn transform_outputs(
    m: &[f32],
    c_out: usize,
    w0: usize,
    wins: usize,
    n: usize,
    bias: &[f32],
    out: &mut [f32],
) {
    let k = wins * TILES;
    for co in 0..c_out {
        let b = bias.get(co).copied().unwrap_or(0.0);
        for win in 0..wins {
            let dst = &mut out[co * n + (w0 + win) * INPUT_LEN..][..INPUT_LEN];
            transform_output(m, co * k + win * TILES, c_out * k, b, dst);
        }
    }
}
}

/// `dw[co, ci·9 + tap] += Σ dy[co, ·] ⋆ x[ci, ·]` for `windows` windows of `c_out`
/// output-gradient and `c_in` input channels, both channel-major `[c, windows·INPUT_LEN]`:
/// per block, `dU[xi] += V[xi] · dM[xi]` by the GEMM, then `Gᵀ dU G` once.
///
/// # Panics
/// If a slice is shorter than its shape.
#[allow(clippy::too_many_arguments)] // two tensors, their shape, the gradient, scratch
pub(crate) fn weight_grad(
    dy: &[f32],
    x: &[f32],
    c_out: usize,
    c_in: usize,
    windows: usize,
    dw: &mut [f32],
    s: &mut WinoScratch,
) {
    let n = windows * INPUT_LEN;
    assert!(dy.len() >= c_out * n && x.len() >= c_in * n && dw.len() >= c_out * c_in * 9);
    s.du.clear();
    s.du.resize(XI * c_in * c_out, 0.0);
    for w0 in (0..windows).step_by(BLOCK) {
        let wins = BLOCK.min(windows - w0);
        let k = wins * TILES;
        s.v.resize(XI * c_in * k, 0.0);
        s.m.resize(XI * k * c_out, 0.0);
        transform_inputs(x, n, w0, wins, c_in, &mut s.v);
        transform_output_grads(dy, n, w0, wins, c_out, &mut s.m);
        for xi in 0..XI {
            let v = Mat::rows(&s.v[xi * c_in * k..][..c_in * k], k);
            let dm = Mat::rows_t(&s.m[xi * c_out * k..][..c_out * k], k);
            let du = &mut s.du[xi * c_in * c_out..][..c_in * c_out];
            matmul(c_in, c_out, k, du, c_out, true, v, dm);
        }
    }
    add_kernel_grads(&s.du, c_out, c_in, dw);
}

simd_fn! {
/// `dM = A dY Aᵀ` of windows `w0..w0 + wins` of every channel of `dy` (`[c_out, n]`) into
/// `m[xi][co][t]`.
fn transform_output_grads(
    dy: &[f32],
    n: usize,
    w0: usize,
    wins: usize,
    c_out: usize,
    m: &mut [f32],
) {
    let k = wins * TILES;
    for co in 0..c_out {
        for win in 0..wins {
            let src = &dy[co * n + (w0 + win) * INPUT_LEN..][..INPUT_LEN];
            transform_output_grad(src, co * k + win * TILES, c_out * k, 1, m);
        }
    }
}
}
