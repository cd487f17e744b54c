//! 3×3 convolutions with padding 1 on the 8×16 grid, channel-major activations `[C, B·H·W]`
//! (row `c`, column `b·128 + y·16 + x`).
//!
//! Four implementations behind one interface. The wide convolutions (conv2 and its input
//! gradient) run Winograd's F(2×2, 3×3) (`winograd`): with AVX-512 microkernels where the CPU
//! has AVX-512F (`conv_winograd`), elsewhere with the `gemm` crate (`conv_winograd_gemm`).
//! The narrow one (conv1, one input channel) runs the direct AVX-512 kernels (`conv_direct`,
//! `conv_wgrad`) or, without AVX-512F, im2col + the `gemm` crate. [`Weights`] holds the
//! weights prepared for whichever runs here.

use super::conv_winograd_gemm;
use super::gemm_f32::{Mat, matmul};
use super::simd;
use super::winograd::{WinoPacked, WinoScratch};
use super::{IN_COLS, IN_ROWS, INPUT_LEN};
#[cfg(target_arch = "x86_64")]
use super::{conv_direct, conv_direct::Packed, conv_wgrad, conv_winograd};

/// Buffers of the convolutions: the direct kernels' input tile, Winograd's transformed tiles,
/// or the fallback's im2col.
#[derive(Clone, Debug, Default)]
pub(crate) struct Scratch {
    halo: Vec<f32>,
    wino: WinoScratch,
    col: Vec<f32>,
}

/// Input channels from which Winograd's F(2×2, 3×3) replaces the direct kernel: conv2 and its
/// input gradient (128 channels) take it, conv1 (one input channel, whose transforms would
/// cost more than the multiplies they save) keeps the direct kernel.
const WINOGRAD_MIN_C_IN: usize = 16;

/// Weights packed for one kernel implementation, from PyTorch's `[c_out, c_in, 3, 3]` layout:
/// each implementation says how to pack `w(co, ci, tap)`; the forward and input-gradient
/// weights are the same for all.
pub(crate) trait PackWeights {
    /// Packs weights given as `w(co, ci, tap)` (`tap = ky·3 + kx`) for a `c_in → c_out`
    /// convolution, reusing the allocation.
    fn pack(&mut self, c_out: usize, c_in: usize, w: impl Fn(usize, usize, usize) -> f32);

    /// The forward weights of a PyTorch `[c_out, c_in, 3, 3]` tensor.
    fn forward(&mut self, w: &[f32], c_out: usize, c_in: usize) {
        assert_eq!(w.len(), c_out * c_in * 9, "conv weights");
        self.pack(c_out, c_in, |co, ci, t| w[(co * c_in + ci) * 9 + t]);
    }

    /// The weights of the input-gradient convolution (`c_out → c_in`, kernel flipped):
    /// `dx = conv(dy, w'[ci, co, t] = w[co, ci, 8 − t])`.
    fn input_grad(&mut self, w: &[f32], c_out: usize, c_in: usize) {
        assert_eq!(w.len(), c_out * c_in * 9, "conv weights");
        self.pack(c_in, c_out, |ci, co, t| w[(co * c_in + ci) * 9 + 8 - t]);
    }
}

/// An implementation of the convolutions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Kernel {
    /// Direct AVX-512 kernels (`conv_direct`, `conv_wgrad`).
    Direct,
    /// Winograd F(2×2, 3×3) for the forward, input-gradient and weight-gradient passes
    /// (`conv_winograd`).
    Winograd,
    /// Winograd F(2×2, 3×3) with the `gemm` crate's products (`conv_winograd_gemm`): any CPU.
    WinogradGemm,
    /// im2col + the `gemm` crate: any CPU.
    Gemm,
}

impl Kernel {
    /// Whether this CPU runs the kernel.
    pub fn available(self) -> bool {
        match self {
            #[cfg(target_arch = "x86_64")]
            Kernel::Direct => conv_direct::available(),
            #[cfg(target_arch = "x86_64")]
            Kernel::Winograd => conv_winograd::available(),
            #[cfg(not(target_arch = "x86_64"))]
            Kernel::Direct | Kernel::Winograd => false,
            Kernel::WinogradGemm | Kernel::Gemm => true,
        }
    }

    /// The fastest kernel here for a convolution with `c_in` input channels.
    fn best_for(c_in: usize) -> Kernel {
        if c_in >= WINOGRAD_MIN_C_IN {
            if Kernel::Winograd.available() {
                Kernel::Winograd
            } else {
                Kernel::WinogradGemm
            }
        } else if Kernel::Direct.available() {
            Kernel::Direct
        } else {
            Kernel::Gemm
        }
    }
}

/// The weights of one convolution (`c_in → c_out`), prepared for the implementation in use:
/// the fastest for the shape unless pinned to one.
#[derive(Clone, Debug)]
pub(crate) struct Weights {
    prepared: Prepared,
    pinned: Option<Kernel>,
}

#[derive(Clone, Debug)]
enum Prepared {
    #[cfg(target_arch = "x86_64")]
    Direct(Packed),
    #[cfg(target_arch = "x86_64")]
    Winograd(WinoPacked),
    WinogradGemm(WinoPacked),
    /// Row-major `[c_out, c_in·9]` for the im2col GEMM.
    Gemm {
        w: Vec<f32>,
        c_out: usize,
        c_in: usize,
    },
}

impl Prepared {
    fn empty(kernel: Kernel) -> Prepared {
        match kernel {
            #[cfg(target_arch = "x86_64")]
            Kernel::Direct => Prepared::Direct(Packed::default()),
            #[cfg(target_arch = "x86_64")]
            Kernel::Winograd => Prepared::Winograd(WinoPacked::blocked(conv_winograd::MR)),
            Kernel::WinogradGemm => Prepared::WinogradGemm(WinoPacked::whole()),
            _ => Prepared::Gemm {
                w: Vec::new(),
                c_out: 0,
                c_in: 0,
            },
        }
    }

    fn kernel(&self) -> Kernel {
        match self {
            #[cfg(target_arch = "x86_64")]
            Prepared::Direct(_) => Kernel::Direct,
            #[cfg(target_arch = "x86_64")]
            Prepared::Winograd(_) => Kernel::Winograd,
            Prepared::WinogradGemm(_) => Kernel::WinogradGemm,
            Prepared::Gemm { .. } => Kernel::Gemm,
        }
    }
}

impl Weights {
    /// The forward convolution of PyTorch `[c_out, c_in, 3, 3]` weights.
    pub fn forward(w: &[f32], c_out: usize, c_in: usize) -> Weights {
        let mut ws = Weights::empty();
        ws.set_forward(w, c_out, c_in);
        ws
    }

    /// Prepared for nothing yet (no allocation); the kernel is chosen by the shape.
    pub fn empty() -> Weights {
        Weights {
            prepared: Prepared::empty(Kernel::best_for(0)),
            pinned: None,
        }
    }

    /// Always prepared for `kernel` (which this CPU must run), whatever the shape: for tests
    /// of each implementation.
    #[cfg(test)]
    pub fn pinned(kernel: Kernel) -> Weights {
        assert!(kernel.available(), "{kernel:?} does not run here");
        Weights {
            prepared: Prepared::empty(kernel),
            pinned: Some(kernel),
        }
    }

    /// The implementation these weights are prepared for.
    #[cfg(test)]
    pub fn kernel(&self) -> Kernel {
        self.prepared.kernel()
    }

    /// `(c_out, c_in)` of the convolution these weights compute.
    pub fn shape(&self) -> (usize, usize) {
        match &self.prepared {
            #[cfg(target_arch = "x86_64")]
            Prepared::Direct(p) => p.shape(),
            #[cfg(target_arch = "x86_64")]
            Prepared::Winograd(p) | Prepared::WinogradGemm(p) => p.shape(),
            Prepared::Gemm { c_out, c_in, .. } => (*c_out, *c_in),
        }
    }

    /// Switches to the kernel for a convolution of `conv_c_in` input channels (keeping the
    /// allocation when it is already the one).
    fn choose(&mut self, conv_c_in: usize) -> &mut Prepared {
        let kernel = self.pinned.unwrap_or(Kernel::best_for(conv_c_in));
        if self.prepared.kernel() != kernel {
            self.prepared = Prepared::empty(kernel);
        }
        &mut self.prepared
    }

    /// Re-prepares for the forward convolution, reusing the allocation.
    pub fn set_forward(&mut self, w: &[f32], c_out: usize, c_in: usize) {
        match self.choose(c_in) {
            #[cfg(target_arch = "x86_64")]
            Prepared::Direct(p) => p.forward(w, c_out, c_in),
            #[cfg(target_arch = "x86_64")]
            Prepared::Winograd(p) | Prepared::WinogradGemm(p) => p.forward(w, c_out, c_in),
            Prepared::Gemm {
                w: dst,
                c_out: o,
                c_in: i,
            } => {
                dst.clear();
                dst.extend_from_slice(w);
                (*o, *i) = (c_out, c_in);
            }
        }
    }

    /// Re-prepares for the input-gradient convolution of the same weights (`c_out → c_in`,
    /// kernel flipped), reusing the allocation.
    pub fn set_input_grad(&mut self, w: &[f32], c_out: usize, c_in: usize) {
        match self.choose(c_out) {
            #[cfg(target_arch = "x86_64")]
            Prepared::Direct(p) => p.input_grad(w, c_out, c_in),
            #[cfg(target_arch = "x86_64")]
            Prepared::Winograd(p) | Prepared::WinogradGemm(p) => p.input_grad(w, c_out, c_in),
            Prepared::Gemm {
                w: dst,
                c_out: o,
                c_in: i,
            } => {
                dst.resize(w.len(), 0.0);
                flip_transpose(w, c_out, c_in, dst);
                (*o, *i) = (c_in, c_out);
            }
        }
    }
}

/// `out[co, :] = bias[co] (or 0) + conv(x)[co, :]` over `windows` windows.
pub(crate) fn forward(
    w: &Weights,
    bias: Option<&[f32]>,
    x: &[f32],
    windows: usize,
    out: &mut [f32],
    s: &mut Scratch,
) {
    match &w.prepared {
        #[cfg(target_arch = "x86_64")]
        Prepared::Direct(p) => conv_direct::conv3x3(p, bias, x, windows, out, &mut s.halo),
        #[cfg(target_arch = "x86_64")]
        Prepared::Winograd(p) => conv_winograd::conv3x3(p, bias, x, windows, out, &mut s.wino),
        Prepared::WinogradGemm(p) => {
            conv_winograd_gemm::conv3x3(p, bias, x, windows, out, &mut s.wino)
        }
        Prepared::Gemm { w, c_out, c_in } => {
            let n = windows * INPUT_LEN;
            s.col.resize(c_in * 9 * n, 0.0);
            im2col(x, *c_in, n, &mut s.col);
            for (co, row) in out[..c_out * n].chunks_exact_mut(n).enumerate() {
                row.fill(bias.map_or(0.0, |b| b[co]));
            }
            let k = c_in * 9;
            matmul(
                *c_out,
                n,
                k,
                out,
                n,
                true,
                Mat::rows(w, k),
                Mat::rows(&s.col, n),
            );
        }
    }
}

/// Weight and bias gradients of the convolution `w` (forward weights) of input `x`:
/// `dw += dy ⋆ x`, `db += Σ dy`.
pub(crate) fn backward_params(
    w: &Weights,
    dy: &[f32],
    x: &[f32],
    windows: usize,
    (dw, db): (&mut [f32], &mut [f32]),
    s: &mut Scratch,
) {
    let n = windows * INPUT_LEN;
    let (c_out, c_in) = w.shape();
    match &w.prepared {
        #[cfg(target_arch = "x86_64")]
        Prepared::Direct(_) => {
            conv_wgrad::weight_grad(dy, x, c_out, c_in, windows, dw, &mut s.halo)
        }
        #[cfg(target_arch = "x86_64")]
        Prepared::Winograd(_) => {
            conv_winograd::weight_grad(dy, x, c_out, c_in, windows, dw, &mut s.wino)
        }
        Prepared::WinogradGemm(_) => {
            conv_winograd_gemm::weight_grad(dy, x, c_out, c_in, windows, dw, &mut s.wino)
        }
        Prepared::Gemm { .. } => {
            let k = c_in * 9;
            s.col.resize(k * n, 0.0);
            im2col(x, c_in, n, &mut s.col);
            let (dy_m, col) = (Mat::rows(dy, n), Mat::rows_t(&s.col, n));
            matmul(c_out, k, n, dw, k, true, dy_m, col);
        }
    }
    simd::add_row_sums(&dy[..c_out * n], n, &mut db[..c_out]);
}

/// `dx = conv(dy)` with input-gradient weights ([`Weights::set_input_grad`]).
pub(crate) fn backward_input(
    wt: &Weights,
    dy: &[f32],
    windows: usize,
    dx: &mut [f32],
    s: &mut Scratch,
) {
    forward(wt, None, dy, windows, dx, s);
}

/// im2col of `input` (`[c, n]`, `n = windows·INPUT_LEN`) into `col` (`[c·9, n]`): row
/// `ci·9 + ky·3 + kx` holds input channel `ci` shifted by `(ky−1, kx−1)`, zero outside the grid.
pub(crate) fn im2col(input: &[f32], c: usize, n: usize, col: &mut [f32]) {
    debug_assert!(input.len() >= c * n && col.len() >= c * 9 * n);
    for ci in 0..c {
        let src_ch = &input[ci * n..(ci + 1) * n];
        for kk in 0..9 {
            let dy = kk / 3; // source row = y + dy − 1
            let dx = kk % 3;
            let row = &mut col[(ci * 9 + kk) * n..(ci * 9 + kk + 1) * n];
            for (dst_win, src_win) in row
                .chunks_exact_mut(INPUT_LEN)
                .zip(src_ch.chunks_exact(INPUT_LEN))
            {
                for y in 0..IN_ROWS {
                    let dst = &mut dst_win[y * IN_COLS..(y + 1) * IN_COLS];
                    let sy = y + dy;
                    if sy == 0 || sy > IN_ROWS {
                        dst.fill(0.0);
                        continue;
                    }
                    let src = &src_win[(sy - 1) * IN_COLS..sy * IN_COLS];
                    match dx {
                        0 => {
                            dst[0] = 0.0;
                            dst[1..].copy_from_slice(&src[..IN_COLS - 1]);
                        }
                        1 => dst.copy_from_slice(src),
                        _ => {
                            dst[..IN_COLS - 1].copy_from_slice(&src[1..]);
                            dst[IN_COLS - 1] = 0.0;
                        }
                    }
                }
            }
        }
    }
}

/// The weights of the input-gradient convolution: `wt[ci, co·9 + j] = w[co, ci, 8 − j]`, so that
/// `dx = wt · im2col(dy)` (the transposed convolution of a stride-1, padding-1 3×3 kernel).
fn flip_transpose(w: &[f32], c_out: usize, c_in: usize, wt: &mut [f32]) {
    for co in 0..c_out {
        for ci in 0..c_in {
            for j in 0..9 {
                wt[ci * c_out * 9 + co * 9 + j] = w[(co * c_in + ci) * 9 + 8 - j];
            }
        }
    }
}
