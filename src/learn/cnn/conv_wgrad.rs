//! Weight gradient of a 3×3 convolution (padding 1) on the 8×16 grid, straight from the
//! channel-major input and output gradient with AVX-512, without im2col (see `conv_direct`).
//!
//! `dw[co, ci, dy, dx] = Σ_pixels dy[co, p] · x[ci, p shifted by (dy−1, dx−1)]`: a sum over the
//! pixels, so the microkernel keeps 16-lane partial sums for two output channels × the
//! nine taps of one input channel (18 accumulators, each grid row one vector) and reduces them
//! across lanes once per block of windows. Blocks of `WB` windows keep that block's input
//! and output gradient in L2 while every block of output channels walks over it.

use std::arch::x86_64::*;

use super::conv_direct::available;
use super::{IN_COLS, IN_ROWS, INPUT_LEN};

/// Output channels per microkernel call: 2 × 9 accumulators (3 × 9 measured 10 % slower:
/// with the loaded rows that no longer fits the 32 vector registers).
const MR: usize = 2;
/// Windows per block: 8 windows of 128 channels are 512 KB of input plus as much gradient.
const WB: usize = 8;
/// See `conv_direct::DX_MASK`.
const DX_MASK: [u16; 3] = [0xFFFE, 0xFFFF, 0x7FFF];

/// Zero floats in front of the padded input, so the `dx = 0` loads never start before it.
const GUARD: usize = IN_COLS;
/// Rows of a block's padded input channel: each window's 8 rows after a zero row, and a
/// final zero row (so every tap's source row exists and is zero outside its window).
const fn padded_rows(wins: usize) -> usize {
    wins * (IN_ROWS + 1) + 1
}

/// `dw[co, ci·9 + tap] += Σ dy[co, ·] · shifted x[ci, ·]` for `windows` windows of `c_out`
/// output-gradient and `c_in` input channels, both channel-major `[c, windows·INPUT_LEN]`;
/// `pad` is scratch.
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
    pad: &mut Vec<f32>,
) {
    let n = windows * INPUT_LEN;
    assert!(available(), "weight_grad needs AVX-512F");
    assert!(dy.len() >= c_out * n && x.len() >= c_in * n && dw.len() >= c_out * c_in * 9);
    for w0 in (0..windows).step_by(WB) {
        let wins = WB.min(windows - w0);
        let stride = padded_rows(wins) * IN_COLS;
        pad.clear();
        pad.resize(GUARD + c_in * stride, 0.0);
        for ci in 0..c_in {
            for win in 0..wins {
                let src = ci * n + (w0 + win) * INPUT_LEN;
                let dst = GUARD + ci * stride + (win * (IN_ROWS + 1) + 1) * IN_COLS;
                pad[dst..dst + INPUT_LEN].copy_from_slice(&x[src..src + INPUT_LEN]);
            }
        }
        for co in (0..c_out).step_by(MR) {
            // A partial last block repeats its last channel and drops the copies.
            let rows = MR.min(c_out - co);
            let d: [&[f32]; MR] = std::array::from_fn(|r| {
                let o = (co + r.min(rows - 1)) * n + w0 * INPUT_LEN;
                &dy[o..o + wins * INPUT_LEN]
            });
            for ci in 0..c_in {
                let xp = &pad[ci * stride..GUARD + (ci + 1) * stride];
                // SAFETY: AVX-512F is present (asserted above).
                let sums = unsafe { block_taps(d, xp, wins) };
                for (r, s) in sums.iter().enumerate().take(rows) {
                    let g = &mut dw[((co + r) * c_in + ci) * 9..((co + r) * c_in + ci + 1) * 9];
                    for (g, &v) in g.iter_mut().zip(s) {
                        *g += v;
                    }
                }
            }
        }
    }
}

/// The nine tap sums of one padded input channel `xp` (`GUARD` floats, then
/// `padded_rows(wins)` rows) against `MR` output-gradient rows `d` of `wins` windows.
#[target_feature(enable = "avx512f")]
fn block_taps(d: [&[f32]; MR], xp: &[f32], wins: usize) -> [[f32; 9]; MR] {
    assert!(d.iter().all(|r| r.len() >= wins * INPUT_LEN));
    assert!(GUARD + padded_rows(wins) * IN_COLS <= xp.len());
    let mut acc = [[_mm512_setzero_ps(); 9]; MR];
    for win in 0..wins {
        for y in 0..IN_ROWS {
            let o = win * INPUT_LEN + y * IN_COLS;
            // The source rows y − 1 ..= y + 1 of this window in the padded input.
            let top = GUARD + (win * (IN_ROWS + 1) + y) * IN_COLS;
            // SAFETY: `o + 16 ≤ wins·INPUT_LEN` and `top + 3·16 ≤ xp.len()` (asserted); the
            // `kx = 0` loads start one float early, inside the guard or the previous row.
            unsafe {
                let mut dv = [_mm512_setzero_ps(); MR];
                for (v, r) in dv.iter_mut().zip(&d) {
                    *v = _mm512_loadu_ps(r.as_ptr().add(o));
                }
                for ky in 0..3 {
                    for kx in 0..3 {
                        let p = xp.as_ptr().add(top + ky * IN_COLS + kx - 1);
                        let xv = _mm512_maskz_loadu_ps(DX_MASK[kx], p);
                        for (a, &dv) in acc.iter_mut().zip(&dv) {
                            a[ky * 3 + kx] = _mm512_fmadd_ps(dv, xv, a[ky * 3 + kx]);
                        }
                    }
                }
            }
        }
    }
    // Plain loops, not `map`: a closure would not inherit this function's target feature.
    let mut sums = [[0.0f32; 9]; MR];
    for (s, a) in sums.iter_mut().zip(&acc) {
        for (s, &v) in s.iter_mut().zip(a) {
            *s = _mm512_reduce_add_ps(v);
        }
    }
    sums
}
