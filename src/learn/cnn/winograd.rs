//! Winograd's minimal filtering F(2×2, 3×3) for 3×3 convolutions (padding 1) on the 8×16 grid
//! (Lavin & Gray, "Fast algorithms for convolutional neural networks", CVPR 2016): the
//! transforms and the weights' layout, shared by the two implementations of its products —
//! AVX-512 microkernels (`conv_winograd`) and the `gemm` crate on any CPU
//! (`conv_winograd_gemm`).
//!
//! Why: conv2 (128 → 128 channels) is ≈90 % of the model's arithmetic. F(2×2, 3×3) computes
//! each 2×2 block of outputs from a 4×4 block of inputs with 16 multiplies per input channel
//! instead of 36, so the convolution becomes 16 independent matrix products (one per point of
//! the transformed tile) with 2.25× fewer multiply-adds than the direct sum, at the price of
//! cheap additions before and after. The 8×16 grid is exactly 4×8 = 32 output tiles.
//!
//! The transforms (PyTorch's cross-correlation, `d` a 4×4 input tile, `g` a 3×3 kernel):
//! `V = Bᵀ d B`, `U = G g Gᵀ`, `Y = Aᵀ (U ⊙ V) A` with
//! `Bᵀ = [1 0 −1 0; 0 1 1 0; 0 −1 1 0; 0 1 0 −1]`, `G = [1 0 0; ½ ½ ½; ½ −½ ½; 0 0 1]`,
//! `Aᵀ = [1 1 1 0; 0 1 −1 −1]`. Rounding differs from the direct sum by a few f32 ulps of the
//! inputs' magnitude (F(2×2, 3×3) is the numerically benign member of the family); the layer
//! tests compare it with an f64 reference.
//!
//! The weight gradient is the adjoint of the same algebra: with `M_t[co] = Σ_ci U[co, ci] ⊙
//! V_t[ci]` and `Y_t = Aᵀ M_t A`, the gradient of each tile's products is `dM_t = A dY_t Aᵀ`,
//! of the transformed weights `dU[co, ci] = Σ_t dM_t[co] ⊙ V_t[ci]` (16 matrix products over
//! the tiles) and of the kernel `dg = Gᵀ dU G`.
//!
//! The transforms are plain loops marked `#[inline(always)]`: they take the target features
//! of the function that calls them (a closure would not), so each implementation vectorises
//! them as wide as it is compiled for.

use super::conv::PackWeights;
use super::{IN_COLS, IN_ROWS};

/// Output tiles per window: 4 rows × 8 columns of 2×2 blocks.
pub(crate) const TILES: usize = (IN_ROWS / 2) * (IN_COLS / 2);
/// Points of a transformed 4×4 tile.
pub(crate) const XI: usize = 16;
/// The input grid with its zero border: 10 × 18.
const PAD_ROWS: usize = IN_ROWS + 2;
const PAD_COLS: usize = IN_COLS + 2;

/// Transformed weights `U = G g Gᵀ` laid out `[16][c_out/block (rounded up)][c_in][block]`,
/// output channels beyond `c_out` zero: blocks of a microkernel's output channels, or one
/// block of all of them (`[16][c_in][c_out]`, each point's `Uᵀ` row-major, for a GEMM).
#[derive(Clone, Debug)]
pub(crate) struct WinoPacked {
    pub data: Vec<f32>,
    pub c_out: usize,
    pub c_in: usize,
    /// Output channels per block; `None`: all of them.
    block: Option<usize>,
}

impl WinoPacked {
    /// Empty, for blocks of `block` output channels.
    pub fn blocked(block: usize) -> WinoPacked {
        WinoPacked {
            data: Vec::new(),
            c_out: 0,
            c_in: 0,
            block: Some(block),
        }
    }

    /// Empty, for one block of all output channels.
    pub fn whole() -> WinoPacked {
        WinoPacked {
            block: None,
            ..WinoPacked::blocked(0)
        }
    }

    /// `(c_out, c_in)` of the convolution these weights compute.
    pub fn shape(&self) -> (usize, usize) {
        (self.c_out, self.c_in)
    }

    /// Output channels per block of the layout.
    pub fn block(&self) -> usize {
        self.block.unwrap_or(self.c_out).max(1)
    }
}

impl PackWeights for WinoPacked {
    fn pack(&mut self, c_out: usize, c_in: usize, w: impl Fn(usize, usize, usize) -> f32) {
        self.c_out = c_out;
        self.c_in = c_in;
        let mr = self.block();
        let blocks = c_out.div_ceil(mr);
        self.data.clear();
        self.data.resize(XI * blocks * c_in * mr, 0.0);
        for co in 0..c_out {
            for ci in 0..c_in {
                let g: [f64; 9] = std::array::from_fn(|t| w(co, ci, t) as f64);
                let u = transform_kernel(&g);
                for (xi, &v) in u.iter().enumerate() {
                    let at = ((xi * blocks + co / mr) * c_in + ci) * mr + co % mr;
                    self.data[at] = v as f32;
                }
            }
        }
    }
}

/// Buffers of one call: transformed inputs, products (or output gradients) and, for the
/// weight gradient, the transformed weights' gradient.
#[derive(Clone, Debug, Default)]
pub(crate) struct WinoScratch {
    pub v: Vec<f32>,
    pub m: Vec<f32>,
    pub du: Vec<f32>,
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

/// `V = Bᵀ d B` of every 4×4 input tile of one channel's window (`src`, row-major 8×16) into
/// `v[(xi·c_in + ci)·k + t0 + t]`, tile `t = ty·8 + tx` reading padded rows `2ty..2ty+4`,
/// columns `2tx..2tx+4`.
#[inline(always)]
pub(crate) fn transform_input(
    src: &[f32],
    ci: usize,
    c_in: usize,
    k: usize,
    t0: usize,
    v: &mut [f32],
) {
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

/// `Y = Aᵀ M A` of one output channel's products for one window — tile point `xi`'s 32 tiles
/// at `m[at + xi·xi_stride..]` — plus `bias`, into the channel's window `dst` (row-major 8×16).
#[inline(always)]
pub(crate) fn transform_output(m: &[f32], at: usize, xi_stride: usize, bias: f32, dst: &mut [f32]) {
    let row = |xi: usize| &m[at + xi * xi_stride..][..TILES];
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

/// `dM = A dY Aᵀ` of every 2×2 output-gradient tile `t` of one channel's window (`src`,
/// row-major 8×16) into `m[at + xi·xi_stride + t·t_stride]`.
#[inline(always)]
pub(crate) fn transform_output_grad(
    src: &[f32],
    at: usize,
    xi_stride: usize,
    t_stride: usize,
    m: &mut [f32],
) {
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
        let start = at + xi * xi_stride;
        if t_stride == 1 {
            m[start..start + TILES].copy_from_slice(vals);
        } else {
            for (d, &v) in m[start..].iter_mut().step_by(t_stride).zip(vals) {
                *d = v;
            }
        }
    }
}

/// `dw[co, ci·9 + tap] += Gᵀ dU G` of every kernel, from the transformed weights' gradient
/// `du[(xi·c_in + ci)·c_out + co]`.
pub(crate) fn add_kernel_grads(du: &[f32], c_out: usize, c_in: usize, dw: &mut [f32]) {
    for co in 0..c_out {
        for ci in 0..c_in {
            let du: [f32; XI] = std::array::from_fn(|xi| du[(xi * c_in + ci) * c_out + co]);
            let g = kernel_grad(&du);
            for (d, g) in dw[(co * c_in + ci) * 9..][..9].iter_mut().zip(g) {
                *d += g as f32;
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

    #[test]
    fn both_layouts_hold_the_same_transformed_weights() {
        // Three output channels, two inputs: blocks of 2 leave the second block half empty.
        let w: Vec<f32> = (0..3 * 2 * 9).map(|i| (i as f32 * 0.37).sin()).collect();
        let (mut blocked, mut whole) = (WinoPacked::blocked(2), WinoPacked::whole());
        blocked.forward(&w, 3, 2);
        whole.forward(&w, 3, 2);
        assert_eq!(blocked.data.len(), XI * 2 * 2 * 2);
        assert_eq!(whole.data.len(), XI * 2 * 3);
        for xi in 0..XI {
            for co in 0..3 {
                for ci in 0..2 {
                    let b = blocked.data[((xi * 2 + co / 2) * 2 + ci) * 2 + co % 2];
                    assert_eq!(b, whole.data[(xi * 2 + ci) * 3 + co]);
                }
            }
        }
    }
}
