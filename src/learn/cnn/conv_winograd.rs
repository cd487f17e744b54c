//! Winograd's F(2×2, 3×3) (`winograd`) with its products as AVX-512 microkernels: a window's
//! 32 output tiles are exactly two 16-lane vectors, so a window's transformed input
//! `[16][c_in][32]` (256 KB at 128 channels) stays in L2 while every block of 8 output
//! channels streams past it; the weight gradient works on blocks of 4 windows.

use std::arch::x86_64::*;

use super::INPUT_LEN;
use super::winograd::{
    TILES, WinoPacked, WinoScratch, XI, add_kernel_grads, transform_input, transform_output,
    transform_output_grad,
};

/// Output channels per microkernel tile (broadcast weights; 8 × 2 vectors = 16 accumulators).
pub(crate) const MR: usize = 8;
/// This module's kernels need what the direct ones do: AVX-512F.
pub(crate) use super::conv_direct::available;

/// `out[co, :] = bias[co] (or 0) + conv(x)[co, :]` for `windows` windows, channel-major
/// `[c, n]` with `n = windows·INPUT_LEN`.
///
/// # Panics
/// If this CPU lacks AVX-512F or a slice is shorter than its shape.
pub(crate) fn conv3x3(
    w: &WinoPacked,
    bias: Option<&[f32]>,
    x: &[f32],
    windows: usize,
    out: &mut [f32],
    s: &mut WinoScratch,
) {
    let n = windows * INPUT_LEN;
    assert!(available(), "Winograd conv3x3 needs AVX-512F");
    assert!(x.len() >= w.c_in * n && out.len() >= w.c_out * n);
    assert!(bias.is_none_or(|b| b.len() >= w.c_out));
    assert_eq!(w.block(), MR, "weights packed for another layout");
    assert_eq!(w.data.len(), XI * w.c_out.div_ceil(MR) * w.c_in * MR);
    s.v.resize(XI * w.c_in * TILES, 0.0);
    s.m.resize(XI * MR * TILES, 0.0);
    // SAFETY: AVX-512F is present (asserted); the extents above bound every access.
    unsafe { conv3x3_avx512(w, bias, x, windows, out, s) }
}

#[target_feature(enable = "avx512f")]
unsafe fn conv3x3_avx512(
    w: &WinoPacked,
    bias: Option<&[f32]>,
    x: &[f32],
    windows: usize,
    out: &mut [f32],
    s: &mut WinoScratch,
) {
    let n = windows * INPUT_LEN;
    let (c_in, c_out) = (w.c_in, w.c_out);
    let blocks = c_out.div_ceil(MR);
    for win in 0..windows {
        for ci in 0..c_in {
            let src = &x[ci * n + win * INPUT_LEN..][..INPUT_LEN];
            transform_input(src, ci, c_in, TILES, 0, &mut s.v);
        }
        for blk in 0..blocks {
            for xi in 0..XI {
                let a = &w.data[(xi * blocks + blk) * c_in * MR..][..c_in * MR];
                let b = &s.v[xi * c_in * TILES..][..c_in * TILES];
                let m = &mut s.m[xi * MR * TILES..][..MR * TILES];
                // SAFETY: the slices hold exactly the panel, the transformed input and the
                // product block the kernel reads and writes.
                unsafe { products(a, b, c_in, m) };
            }
            let rows = MR.min(c_out - blk * MR);
            for r in 0..rows {
                let co = blk * MR + r;
                let dst = &mut out[co * n + win * INPUT_LEN..][..INPUT_LEN];
                let bias = bias.map_or(0.0, |b| b[co]);
                transform_output(&s.m, r * TILES, MR * TILES, bias, dst);
            }
        }
    }
}

/// `m[r][t] = Σ_ci a[ci][r] · b[ci][t]` for one tile point: `MR` output channels × the
/// window's 32 tiles (two vectors).
#[target_feature(enable = "avx512f")]
unsafe fn products(a: &[f32], b: &[f32], c_in: usize, m: &mut [f32]) {
    debug_assert!(a.len() >= c_in * MR && b.len() >= c_in * TILES && m.len() >= MR * TILES);
    let mut acc = [[_mm512_setzero_ps(); 2]; MR];
    let (ap, bp) = (a.as_ptr(), b.as_ptr());
    for ci in 0..c_in {
        // SAFETY (all raw accesses): within the extents asserted above.
        let (b0, b1) = unsafe {
            (
                _mm512_loadu_ps(bp.add(ci * TILES)),
                _mm512_loadu_ps(bp.add(ci * TILES + 16)),
            )
        };
        for (r, acc_r) in acc.iter_mut().enumerate() {
            let av = unsafe { _mm512_set1_ps(*ap.add(ci * MR + r)) };
            acc_r[0] = _mm512_fmadd_ps(av, b0, acc_r[0]);
            acc_r[1] = _mm512_fmadd_ps(av, b1, acc_r[1]);
        }
    }
    for (r, acc_r) in acc.iter().enumerate() {
        unsafe {
            _mm512_storeu_ps(m.as_mut_ptr().add(r * TILES), acc_r[0]);
            _mm512_storeu_ps(m.as_mut_ptr().add(r * TILES + 16), acc_r[1]);
        }
    }
}

/// Windows per block of the weight gradient: 4 windows are 128 tiles, so a block's
/// transformed input and output gradient (1 MB each at 128 channels) are read one tile point
/// (64 KB each) at a time from L2.
const WB: usize = 4;

/// `dw[co, ci·9 + tap] += Σ dy[co, ·] ⋆ x[ci, ·]` for `windows` windows of `c_out`
/// output-gradient and `c_in` input channels, both channel-major `[c, windows·INPUT_LEN]`.
///
/// The adjoint of the forward pass's algebra (`winograd`), so exact up to rounding.
///
/// # Panics
/// If this CPU lacks AVX-512F or a slice is shorter than its shape.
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
    assert!(available(), "Winograd weight_grad needs AVX-512F");
    assert!(dy.len() >= c_out * n && x.len() >= c_in * n && dw.len() >= c_out * c_in * 9);
    let k = WB * TILES;
    s.v.resize(XI * c_in * k, 0.0);
    s.m.resize(XI * k * c_out, 0.0);
    s.du.clear();
    s.du.resize(XI * c_in * c_out, 0.0);
    // SAFETY: AVX-512F is present (asserted); the extents above bound every access.
    unsafe { weight_grad_avx512(dy, x, c_out, c_in, windows, s) };
    add_kernel_grads(&s.du, c_out, c_in, dw);
}

#[target_feature(enable = "avx512f")]
unsafe fn weight_grad_avx512(
    dy: &[f32],
    x: &[f32],
    c_out: usize,
    c_in: usize,
    windows: usize,
    s: &mut WinoScratch,
) {
    let n = windows * INPUT_LEN;
    let k = WB * TILES;
    for w0 in (0..windows).step_by(WB) {
        let wins = WB.min(windows - w0);
        if wins < WB {
            // A short last block: the missing windows' tiles contribute zero.
            s.v.fill(0.0);
            s.m.fill(0.0);
        }
        for win in 0..wins {
            let at = (w0 + win) * INPUT_LEN;
            for ci in 0..c_in {
                let src = &x[ci * n + at..][..INPUT_LEN];
                transform_input(src, ci, c_in, k, win * TILES, &mut s.v);
            }
            for co in 0..c_out {
                let src = &dy[co * n + at..][..INPUT_LEN];
                // tile-major, channels contiguous: `m[(xi·k + t)·c_out + co]`
                transform_output_grad(src, win * TILES * c_out + co, k * c_out, c_out, &mut s.m);
            }
        }
        for xi in 0..XI {
            let v = &s.v[xi * c_in * k..][..c_in * k];
            let dm = &s.m[xi * k * c_out..][..k * c_out];
            let du = &mut s.du[xi * c_in * c_out..][..c_in * c_out];
            // SAFETY: the slices hold one tile point's transformed input, output gradient
            // and weight gradient.
            unsafe { grad_products(v, dm, k, c_in, c_out, du) };
        }
    }
}

/// Input channels per weight-gradient tile (broadcast operand; 8 × 2 vectors of output
/// channels = 16 accumulators).
const GR: usize = 8;

/// `du[ci][co] += Σ_t v[ci][t] · dm[t][co]` for one tile point over `k` tiles.
#[target_feature(enable = "avx512f")]
unsafe fn grad_products(
    v: &[f32],
    dm: &[f32],
    k: usize,
    c_in: usize,
    c_out: usize,
    du: &mut [f32],
) {
    debug_assert!(v.len() >= c_in * k && dm.len() >= k * c_out && du.len() >= c_in * c_out);
    let mask = |rem: usize| if rem >= 16 { 0xFFFF } else { (1u16 << rem) - 1 };
    for ci0 in (0..c_in).step_by(GR) {
        // A partial last block repeats its last channel and drops the copies.
        let rows = GR.min(c_in - ci0);
        let mut vp = [v.as_ptr(); GR];
        for (r, p) in vp.iter_mut().enumerate() {
            // SAFETY (all raw accesses): rows and columns within the asserted extents; the
            // masks keep the loads and stores inside `c_out`.
            *p = unsafe { v.as_ptr().add((ci0 + r.min(rows - 1)) * k) };
        }
        for co0 in (0..c_out).step_by(32) {
            let (m0, m1) = (mask(c_out - co0), mask((c_out - co0).saturating_sub(16)));
            let mut acc = [[_mm512_setzero_ps(); 2]; GR];
            for t in 0..k {
                let row = unsafe { dm.as_ptr().add(t * c_out + co0) };
                let (b0, b1) = unsafe {
                    (
                        _mm512_maskz_loadu_ps(m0, row),
                        _mm512_maskz_loadu_ps(m1, row.add(16)),
                    )
                };
                for (acc_r, p) in acc.iter_mut().zip(&vp) {
                    let a = unsafe { _mm512_set1_ps(*p.add(t)) };
                    acc_r[0] = _mm512_fmadd_ps(a, b0, acc_r[0]);
                    acc_r[1] = _mm512_fmadd_ps(a, b1, acc_r[1]);
                }
            }
            for (r, acc_r) in acc.iter().enumerate().take(rows) {
                unsafe {
                    let out = du.as_mut_ptr().add((ci0 + r) * c_out + co0);
                    let sum0 = _mm512_add_ps(_mm512_maskz_loadu_ps(m0, out), acc_r[0]);
                    _mm512_mask_storeu_ps(out, m0, sum0);
                    let sum1 = _mm512_add_ps(_mm512_maskz_loadu_ps(m1, out.add(16)), acc_r[1]);
                    _mm512_mask_storeu_ps(out.add(16), m1, sum1);
                }
            }
        }
    }
}
