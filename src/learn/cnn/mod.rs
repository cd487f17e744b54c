//! The per-arm gesture CNN of the paper: two 3×3 convolutions of 128 filters (padding 1), each
//! followed by BatchNorm and ReLU, a 128-unit fully connected layer and a softmax output,
//! trained with cross-entropy and Adam.
//!
//! ```text
//! [N,1,8,16] → conv1(1→128) → bn1 → relu → conv2(128→128) → bn2 → relu → flatten (16384, NCHW)
//!            → fc1(16384→128) → relu → fc2(128→K) → softmax
//! ```
//!
//! Semantics follow PyTorch exactly (train-mode BatchNorm with biased batch variance and
//! momentum-0.1 running stats of the unbiased variance, `torch.optim.Adam` defaults, default
//! initialisation), so a model can be checked against, and exchanged with, PyTorch through
//! safetensors files with `state_dict` names.
//!
//! # Why hand-written
//! The general frameworks are far too slow for this small model on a 2-core CPU: measured here,
//! candle 0.11 trains at 131 samples/s and burn 0.22 at 318 samples/s, against ≈1,100 for
//! PyTorch. This module does only what the model needs. conv2 is ≈90 % of the ≈126 MFLOP of a
//! training sample; its forward pass, input gradient and weight gradient run Winograd's
//! F(2×2, 3×3) (`winograd`, with AVX-512 products in `conv_winograd`: 2.25× fewer
//! multiply-adds, the transformed tiles of one to four windows kept in L2), conv1 direct AVX-512 kernels on the channel-major activations
//! (`conv_direct`, `conv_wgrad`: a grid row is one 16-lane vector, a 3×3 tap a masked load),
//! with no im2col matrix: in the earlier im2col + GEMM version, writing that 19 MB matrix (per
//! core, per layer pass) and the GEMM's packing of it took ≈28 % of a step. On CPUs without
//! AVX-512F the same interface runs conv2's three passes as Winograd with the `gemm` crate's
//! products (`conv_winograd_gemm`: 1.7× the training throughput of im2col + GEMM on a Zen 3
//! guest) and conv1 as im2col + the `gemm` crate (`conv.rs`). fc1 and fc2 of a
//! batch are GEMMs (`gemm_f32.rs`, the one safe wrapper of the `gemm` crate); fc1 of a single
//! window skips its zero inputs using cached transposed weights. BatchNorm and ReLU are fused
//! into per-channel passes compiled for AVX-512 where present (`simd_fn!`), all buffers live
//! in preallocated per-thread workspaces, and the batch is split across two cores, with the
//! BatchNorm statistics and the gradients summed between phases.
//!
//! Activations of the convolution stack are stored channel-major, `[C, B·H·W]`, so a
//! convolution tile reads contiguous grid rows and BatchNorm statistics are contiguous
//! rows; the flattened input of fc1 is written in PyTorch's `[B, C·H·W]` order by the fused
//! BatchNorm+ReLU of the second block.

mod adam;
mod batchnorm;
pub mod bench;
mod conv;
#[cfg(target_arch = "x86_64")]
mod conv_direct;
#[cfg(target_arch = "x86_64")]
mod conv_wgrad;
#[cfg(target_arch = "x86_64")]
mod conv_winograd;
mod conv_winograd_gemm;
mod error;
mod forward;
mod gemm_f32;
mod linear;
mod model;
mod safetensors_io;
mod simd;
mod train;
mod winograd;
mod workspace;

#[cfg(test)]
mod tests;

pub use adam::AdamConfig;
pub use error::CnnError;
pub use model::{Cnn, TENSOR_NAMES};
pub use train::Trainer;

/// Rows of one arm's electrode grid (the CNN input height).
pub const IN_ROWS: usize = 8;
/// Columns of one arm's electrode grid (the CNN input width).
pub const IN_COLS: usize = 16;
/// Values of one input window: `IN_ROWS · IN_COLS`, row-major.
pub const INPUT_LEN: usize = IN_ROWS * IN_COLS;
/// Filters of each convolution in the paper's model.
pub const CHANNELS: usize = 128;
/// Units of the fully connected hidden layer in the paper's model.
pub const HIDDEN: usize = 128;
