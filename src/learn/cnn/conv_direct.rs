//! 3×3 convolutions (padding 1) on the 8×16 grid computed straight from channel-major
//! activations with AVX-512, without im2col.
//!
//! Why: as an im2col GEMM, conv2 of 32 windows first writes a 1152×4096 matrix (19 MB) that
//! the GEMM then reads again to pack it; that traffic, not the arithmetic, limited a training
//! step (and made the two cores compete for memory). Here a grid row of one window is exactly
//! one 16-lane vector, so the shifted input row of a tap `(dy, dx)` is one masked load
//! (lane 0 or 15 zeroed for `dx ≠ 1`), and rows above/below the window are zero rows of a
//! small per-tile copy of the input (`halo`), which stays in L1.
//!
//! The microkernel computes `MR` output channels × `NR` grid rows (16 accumulators): per input
//! channel and tap, `NR` vector loads and `MR` broadcast weights feed `MR·NR` FMAs.

use std::arch::x86_64::*;

use super::conv::PackWeights;
use super::{IN_COLS, IN_ROWS, INPUT_LEN};

/// Output channels per tile (the broadcast operand).
pub(crate) const MR: usize = 4;
/// Grid rows per tile (one vector each): half a window.
const NR: usize = 4;
/// Input rows a tile reads: its `NR` rows and one above and below.
const HALO: usize = NR + 2;
/// Input channels per pass over the output tile, so the tile's inputs (`KC·HALO` rows) and
/// the weight panel (`KC·9·MR`) stay in L1 together.
const KC: usize = 32;
/// Zero floats in front of the halo, so the `dx = 0` loads never start before the buffer.
const GUARD: usize = IN_COLS;
/// Load masks of the taps `dx = 0, 1, 2` (source column `x + dx − 1` outside the grid: lane 0
/// for `dx = 0`, lane 15 for `dx = 2`).
const DX_MASK: [u16; 3] = [0xFFFE, 0xFFFF, 0x7FFF];

/// Whether this CPU runs the kernels of this module.
pub(crate) fn available() -> bool {
    is_x86_feature_detected!("avx512f")
}

/// Convolution weights laid out for the microkernel: `[c_out/MR (rounded up)][c_in][9][MR]`,
/// output channels beyond `c_out` zero.
#[derive(Clone, Debug, Default)]
pub(crate) struct Packed {
    data: Vec<f32>,
    c_out: usize,
    c_in: usize,
}

impl Packed {
    /// `(c_out, c_in)` of the convolution these weights compute.
    pub fn shape(&self) -> (usize, usize) {
        (self.c_out, self.c_in)
    }
}

impl PackWeights for Packed {
    fn pack(&mut self, c_out: usize, c_in: usize, w: impl Fn(usize, usize, usize) -> f32) {
        let blocks = c_out.div_ceil(MR);
        self.data.clear();
        self.data.resize(blocks * c_in * 9 * MR, 0.0);
        for co in 0..c_out {
            let (blk, r) = (co / MR, co % MR);
            for ci in 0..c_in {
                for tap in 0..9 {
                    self.data[((blk * c_in + ci) * 9 + tap) * MR + r] = w(co, ci, tap);
                }
            }
        }
        self.c_out = c_out;
        self.c_in = c_in;
    }
}

/// `out[co, :] = init[co] + conv(x)[co, :]` for `windows` windows, channel-major `[c, n]`
/// with `n = windows·INPUT_LEN`; `init` is the bias, or zero when `None`. `halo` is scratch.
///
/// # Panics
/// If this CPU lacks AVX-512F or a slice is shorter than its shape.
pub(crate) fn conv3x3(
    w: &Packed,
    bias: Option<&[f32]>,
    x: &[f32],
    windows: usize,
    out: &mut [f32],
    halo: &mut Vec<f32>,
) {
    let n = windows * INPUT_LEN;
    assert!(available(), "conv3x3 needs AVX-512F");
    assert!(x.len() >= w.c_in * n && out.len() >= w.c_out * n);
    assert!(bias.is_none_or(|b| b.len() >= w.c_out));
    halo.clear();
    halo.resize(GUARD + w.c_in * HALO * IN_COLS, 0.0);
    // SAFETY: AVX-512F is present (asserted); the extents above bound every access (see
    // `tile`).
    unsafe { conv3x3_avx512(w, bias, x, windows, out, halo) }
}

#[target_feature(enable = "avx512f")]
unsafe fn conv3x3_avx512(
    w: &Packed,
    bias: Option<&[f32]>,
    x: &[f32],
    windows: usize,
    out: &mut [f32],
    halo: &mut [f32],
) {
    let n = windows * INPUT_LEN;
    let (c_in, c_out) = (w.c_in, w.c_out);
    for win in 0..windows {
        for y0 in (0..IN_ROWS).step_by(NR) {
            // The tile's input rows y0−1 ..= y0+NR of every channel, zero outside the window.
            for ci in 0..c_in {
                for r in 0..HALO {
                    let dst = GUARD + (ci * HALO + r) * IN_COLS;
                    let dst = &mut halo[dst..dst + IN_COLS];
                    match (y0 + r).checked_sub(1).filter(|&sy| sy < IN_ROWS) {
                        Some(sy) => {
                            let src = ci * n + win * INPUT_LEN + sy * IN_COLS;
                            dst.copy_from_slice(&x[src..src + IN_COLS]);
                        }
                        None => dst.fill(0.0),
                    }
                }
            }
            let pix = win * INPUT_LEN + y0 * IN_COLS;
            for k0 in (0..c_in).step_by(KC) {
                let kc = KC.min(c_in - k0);
                for blk in 0..c_out.div_ceil(MR) {
                    let rows = MR.min(c_out - blk * MR);
                    // SAFETY: the panel holds `c_in·9·MR` floats from `(blk·c_in + k0)·9·MR`;
                    // the halo `GUARD + c_in·HALO·16`; output rows `blk·MR + r < c_out` at
                    // `pix .. pix + NR·16 ≤ n`.
                    unsafe {
                        tile(
                            w.data.as_ptr().add((blk * c_in + k0) * 9 * MR),
                            halo.as_ptr().add(GUARD + k0 * HALO * IN_COLS),
                            kc,
                            out.as_mut_ptr().add(blk * MR * n + pix),
                            n,
                            rows,
                            if k0 == 0 {
                                Init::From(bias.map(|b| b.as_ptr().add(blk * MR)))
                            } else {
                                Init::Accumulate
                            },
                        )
                    };
                }
            }
        }
    }
}

/// Starting values of a tile's accumulators.
#[derive(Clone, Copy)]
enum Init {
    /// The bias of each output channel (`MR` floats; only valid rows read), or zero.
    From(Option<*const f32>),
    /// The values already in the output.
    Accumulate,
}

/// One `MR × NR` output tile over `kc` input channels: `a` is the packed panel `[kc][9][MR]`,
/// `b` the halo `[kc][HALO][16]`, `c` the tile's first output value (row stride `ldc`), of
/// which the first `rows` output channels are stored.
#[target_feature(enable = "avx512f")]
unsafe fn tile(
    a: *const f32,
    b: *const f32,
    kc: usize,
    c: *mut f32,
    ldc: usize,
    rows: usize,
    init: Init,
) {
    let mut acc = [[_mm512_setzero_ps(); NR]; MR];
    for (r, acc_r) in acc.iter_mut().enumerate().take(rows) {
        for (j, v) in acc_r.iter_mut().enumerate() {
            // SAFETY (all raw accesses below): within the extents the caller guarantees.
            *v = unsafe {
                match init {
                    Init::From(Some(bias)) => _mm512_set1_ps(*bias.add(r)),
                    Init::From(None) => _mm512_setzero_ps(),
                    Init::Accumulate => _mm512_loadu_ps(c.add(r * ldc + j * IN_COLS)),
                }
            };
        }
    }
    for ci in 0..kc {
        let (ap, bp) = unsafe { (a.add(ci * 9 * MR), b.add(ci * HALO * IN_COLS)) };
        for dy in 0..3 {
            for (dx, &mask) in DX_MASK.iter().enumerate() {
                let tap = dy * 3 + dx;
                let mut bv = [_mm512_setzero_ps(); NR];
                for (j, v) in bv.iter_mut().enumerate() {
                    // Source column x + dx − 1: starts one float early for dx = 0 (masked
                    // lane, inside the guard or the previous row).
                    let p = unsafe { bp.add((j + dy) * IN_COLS + dx).sub(1) };
                    *v = unsafe { _mm512_maskz_loadu_ps(mask, p) };
                }
                for (r, acc_r) in acc.iter_mut().enumerate() {
                    let av = unsafe { _mm512_set1_ps(*ap.add(tap * MR + r)) };
                    for (v, &bj) in acc_r.iter_mut().zip(&bv) {
                        *v = _mm512_fmadd_ps(av, bj, *v);
                    }
                }
            }
        }
    }
    for (r, acc_r) in acc.iter().enumerate().take(rows) {
        for (j, v) in acc_r.iter().enumerate() {
            unsafe { _mm512_storeu_ps(c.add(r * ldc + j * IN_COLS), *v) };
        }
    }
}
