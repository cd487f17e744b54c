//! 3×3 convolutions (padding 1) on the 8×16 grid by Winograd's minimal filtering F(2×2, 3×3)
//! (Lavin & Gray, "Fast algorithms for convolutional neural networks", CVPR 2016).
//!
//! Why: conv2 (128 → 128 channels) is ≈90 % of the model's arithmetic. F(2×2, 3×3) computes
//! each 2×2 block of outputs from a 4×4 block of inputs with 16 multiplies per input channel
//! instead of 36, so the convolution becomes 16 independent matrix products (one per point of
//! the transformed tile) with 2.25× fewer multiply-adds than the direct kernel, at the price of
//! cheap additions before and after. The 8×16 grid is exactly 4×8 = 32 output tiles, two
//! 16-lane vectors, so a window's transformed input `[16][c_in][32]` (256 KB at 128 channels)
//! stays in L2 while every output-channel block streams past it.
//!
//! The transforms (PyTorch's cross-correlation, `d` a 4×4 input tile, `g` a 3×3 kernel):
//! `V = Bᵀ d B`, `U = G g Gᵀ`, `Y = Aᵀ (U ⊙ V) A` with
//! `Bᵀ = [1 0 −1 0; 0 1 1 0; 0 −1 1 0; 0 1 0 −1]`, `G = [1 0 0; ½ ½ ½; ½ −½ ½; 0 0 1]`,
//! `Aᵀ = [1 1 1 0; 0 1 −1 −1]`. Rounding differs from the direct sum by a few f32 ulps of the
//! inputs' magnitude (F(2×2, 3×3) is the numerically benign member of the family); the layer
//! tests compare it with an f64 reference.

use std::arch::x86_64::*;

use super::conv::PackWeights;
use super::{IN_COLS, IN_ROWS, INPUT_LEN};

/// Output channels per microkernel tile (broadcast weights; 8 × 2 vectors = 16 accumulators).
const MR: usize = 8;
/// Output tiles per window: 4 rows × 8 columns of 2×2 blocks.
const TILES: usize = (IN_ROWS / 2) * (IN_COLS / 2);
/// Points of a transformed 4×4 tile.
const XI: usize = 16;
/// The input grid with its zero border: 10 × 18.
const PAD_ROWS: usize = IN_ROWS + 2;
const PAD_COLS: usize = IN_COLS + 2;

/// This module's kernels need what the direct ones do: AVX-512F.
pub(crate) use super::conv_direct::available;

/// Transformed weights `U = G g Gᵀ` laid out `[16][c_out/MR (rounded up)][c_in][MR]`, output
/// channels beyond `c_out` zero.
#[derive(Clone, Debug, Default)]
pub(crate) struct WinoPacked {
    data: Vec<f32>,
    c_out: usize,
    c_in: usize,
}

impl WinoPacked {
    /// `(c_out, c_in)` of the convolution these weights compute.
    pub fn shape(&self) -> (usize, usize) {
        (self.c_out, self.c_in)
    }
}

impl PackWeights for WinoPacked {
    fn pack(&mut self, c_out: usize, c_in: usize, w: impl Fn(usize, usize, usize) -> f32) {
        let blocks = c_out.div_ceil(MR);
        self.data.clear();
        self.data.resize(XI * blocks * c_in * MR, 0.0);
        for co in 0..c_out {
            for ci in 0..c_in {
                let g: [f64; 9] = std::array::from_fn(|t| w(co, ci, t) as f64);
                let u = transform_kernel(&g);
                for (xi, &v) in u.iter().enumerate() {
                    let at = ((xi * blocks + co / MR) * c_in + ci) * MR + co % MR;
                    self.data[at] = v as f32;
                }
            }
        }
        self.c_out = c_out;
        self.c_in = c_in;
    }
}

/// The kernel transform `G` of F(2×2, 3×3).
const G: [[f64; 3]; 4] = [
    [1.0, 0.0, 0.0],
    [0.5, 0.5, 0.5],
    [0.5, -0.5, 0.5],
    [0.0, 0.0, 1.0],
];

/// `G g Gᵀ` of one 3×3 kernel (row-major), in f64 so the packed weights are rounded once.
fn transform_kernel(g: &[f64; 9]) -> [f64; XI] {
    let mut gg = [[0.0; 3]; 4]; // G g
    for (i, row) in gg.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = (0..3).map(|k| G[i][k] * g[k * 3 + j]).sum();
        }
    }
    std::array::from_fn(|xi| {
        let (i, j) = (xi / 4, xi % 4);
        (0..3).map(|k| gg[i][k] * G[j][k]).sum()
    })
}

/// Buffers of one call: transformed inputs, products (or output gradients) and, for the
/// weight gradient, the transformed weights' gradient.
#[derive(Clone, Debug, Default)]
pub(crate) struct WinoScratch {
    v: Vec<f32>,
    m: Vec<f32>,
    du: Vec<f32>,
}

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
                transform_output(&s.m, r, bias.map_or(0.0, |b| b[co]), dst);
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

/// `V = Bᵀ d B` of every 4×4 input tile of one channel's window (`src`, row-major 8×16) into
/// `v[(xi·c_in + ci)·k + t0 + t]`, tile `t = ty·8 + tx` reading padded rows `2ty..2ty+4`,
/// columns `2tx..2tx+4`. Plain loops throughout: a closure would not inherit the caller's
/// target features.
#[inline(always)]
fn transform_input(src: &[f32], ci: usize, c_in: usize, k: usize, t0: usize, v: &mut [f32]) {
    let mut p = [[0.0f32; PAD_COLS]; PAD_ROWS];
    for (y, row) in src.chunks_exact(IN_COLS).enumerate() {
        p[y + 1][1..=IN_COLS].copy_from_slice(row);
    }
    for ty in 0..IN_ROWS / 2 {
        let d = &p[2 * ty..2 * ty + 4];
        // Bᵀ d: combinations of the tile's four rows.
        let mut rows = [[0.0f32; PAD_COLS]; 4];
        for c in 0..PAD_COLS {
            rows[0][c] = d[0][c] - d[2][c];
            rows[1][c] = d[1][c] + d[2][c];
            rows[2][c] = d[2][c] - d[1][c];
            rows[3][c] = d[1][c] - d[3][c];
        }
        for (i, t) in rows.iter().enumerate() {
            // (Bᵀ d) B: the same combinations of each tile's four columns.
            let mut cols = [[0.0f32; IN_COLS / 2]; 4];
            for tx in 0..IN_COLS / 2 {
                cols[0][tx] = t[2 * tx] - t[2 * tx + 2];
                cols[1][tx] = t[2 * tx + 1] + t[2 * tx + 2];
                cols[2][tx] = t[2 * tx + 2] - t[2 * tx + 1];
                cols[3][tx] = t[2 * tx + 1] - t[2 * tx + 3];
            }
            for (j, c) in cols.iter().enumerate() {
                let at = ((i * 4 + j) * c_in + ci) * k + t0 + ty * (IN_COLS / 2);
                v[at..at + IN_COLS / 2].copy_from_slice(c);
            }
        }
    }
}

/// `Y = Aᵀ M A` of output channel `r` of a block's products `m[xi][r][t]`, plus `bias`, into
/// the channel's window `dst` (row-major 8×16).
#[inline(always)]
fn transform_output(m: &[f32], r: usize, bias: f32, dst: &mut [f32]) {
    let row = |xi: usize| &m[(xi * MR + r) * TILES..][..TILES];
    // Aᵀ M: two combinations of the four rows of each tile.
    let mut s = [[[0.0f32; TILES]; 4]; 2];
    let [s0, s1] = &mut s;
    for (j, (s0, s1)) in s0.iter_mut().zip(s1.iter_mut()).enumerate() {
        let (m0, m1, m2, m3) = (row(j), row(4 + j), row(8 + j), row(12 + j));
        for t in 0..TILES {
            s0[t] = m0[t] + m1[t] + m2[t];
            s1[t] = m1[t] - m2[t] - m3[t];
        }
    }
    for (a, sa) in s.iter().enumerate() {
        // (Aᵀ M) A: the same combinations of the four columns.
        let mut y = [[0.0f32; TILES]; 2];
        for t in 0..TILES {
            y[0][t] = sa[0][t] + sa[1][t] + sa[2][t] + bias;
            y[1][t] = sa[1][t] - sa[2][t] - sa[3][t] + bias;
        }
        for ty in 0..IN_ROWS / 2 {
            let out = &mut dst[(2 * ty + a) * IN_COLS..][..IN_COLS];
            for tx in 0..IN_COLS / 2 {
                out[2 * tx] = y[0][ty * (IN_COLS / 2) + tx];
                out[2 * tx + 1] = y[1][ty * (IN_COLS / 2) + tx];
            }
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
/// The gradient of the forward pass's algebra, so exact up to rounding: with
/// `M_t[co] = Σ_ci U[co, ci] ⊙ V_t[ci]` and `Y_t = Aᵀ M_t A`, the gradient of each tile's
/// products is `dM_t = A dY_t Aᵀ`, of the transformed weights `dU[co, ci] = Σ_t dM_t[co] ⊙
/// V_t[ci]` (16 matrix products over the tiles) and of the kernel `dg = Gᵀ dU G`.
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
    for co in 0..c_out {
        for ci in 0..c_in {
            let du: [f32; XI] = std::array::from_fn(|xi| s.du[(xi * c_in + ci) * c_out + co]);
            let g = kernel_grad(&du);
            for (d, g) in dw[(co * c_in + ci) * 9..][..9].iter_mut().zip(g) {
                *d += g as f32;
            }
        }
    }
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
                transform_output_grad(src, co, c_out, k, win * TILES, &mut s.m);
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

/// `dM = A dY Aᵀ` of every 2×2 output-gradient tile of one channel's window (`src`,
/// row-major 8×16) into `m[(xi·k + t0 + t)·c_out + co]` (tile-major, channels contiguous).
#[inline(always)]
fn transform_output_grad(src: &[f32], co: usize, c_out: usize, k: usize, t0: usize, m: &mut [f32]) {
    let mut vals = [[0.0f32; TILES]; XI];
    for ty in 0..IN_ROWS / 2 {
        let (r0, r1) = (
            &src[2 * ty * IN_COLS..][..IN_COLS],
            &src[(2 * ty + 1) * IN_COLS..][..IN_COLS],
        );
        for tx in 0..IN_COLS / 2 {
            let (g00, g01, g10, g11) = (r0[2 * tx], r0[2 * tx + 1], r1[2 * tx], r1[2 * tx + 1]);
            // A dY: rows dY₀, dY₀ + dY₁, dY₀ − dY₁, −dY₁; then the same of the columns.
            let rows = [
                (g00, g01),
                (g00 + g10, g01 + g11),
                (g00 - g10, g01 - g11),
                (-g10, -g11),
            ];
            let t = ty * (IN_COLS / 2) + tx;
            for (i, &(a, b)) in rows.iter().enumerate() {
                vals[i * 4][t] = a;
                vals[i * 4 + 1][t] = a + b;
                vals[i * 4 + 2][t] = a - b;
                vals[i * 4 + 3][t] = -b;
            }
        }
    }
    for (xi, vals) in vals.iter().enumerate() {
        let start = (xi * k + t0) * c_out + co;
        let dst = m[start..].iter_mut().step_by(c_out);
        for (d, &v) in dst.zip(vals) {
            *d = v;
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

/// `Gᵀ dU G` of one kernel's transformed gradient (the adjoint of [`transform_kernel`]), in
/// f64 as the sums of many tiles are added once.
fn kernel_grad(du: &[f32; XI]) -> [f64; 9] {
    let mut out = [0.0; 9];
    for (tap, o) in out.iter_mut().enumerate() {
        let (ky, kx) = (tap / 3, tap % 3);
        for i in 0..4 {
            for j in 0..4 {
                *o += G[i][ky] * du[i * 4 + j] as f64 * G[j][kx];
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_kernel_transform_matches_its_definition_on_a_known_kernel() {
        // g = [[1,2,3],[4,5,6],[7,8,9]]: G g Gᵀ worked by hand. Row 1 of G g is
        // ½(r0 + r1 + r2) = [6, 7.5, 9]; its product with Gᵀ's column 1 is ½(6 + 7.5 + 9).
        let g = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0];
        let u = transform_kernel(&g);
        assert_eq!(u[0], 1.0); // g[0][0]
        assert_eq!(u[3], 3.0); // g[0][2]
        assert_eq!(u[12], 7.0); // g[2][0]
        assert_eq!(u[15], 9.0); // g[2][2]
        assert_eq!(u[5], 0.5 * (6.0 + 7.5 + 9.0));
        assert_eq!(u[1], 0.5 * (1.0 + 2.0 + 3.0)); // row 0 of g with Gᵀ's column 1
    }
}
