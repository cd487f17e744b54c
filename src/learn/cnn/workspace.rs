//! Buffers of one forward/backward pass over up to `capacity` windows, allocated once so a
//! training step or a prediction allocates nothing.

use super::INPUT_LEN;
use super::conv::Scratch;
use super::model::Dims;

/// Activations and their gradients for `capacity` windows. Conv-stack tensors are
/// channel-major `[C, B·H·W]`; `flat` and `dflat` are PyTorch's flattened `[B, C·H·W]`.
#[derive(Clone, Debug)]
pub(crate) struct Workspace {
    pub dims: Dims,
    pub capacity: usize,
    /// conv1 output (pre-BN), `[C, B·HW]`; overwritten by its gradient in backward.
    pub y1: Vec<f32>,
    /// relu(bn1(y1)), `[C, B·HW]`.
    pub a1: Vec<f32>,
    /// conv2 output (pre-BN), `[C, B·HW]`; overwritten by its gradient in backward.
    pub y2: Vec<f32>,
    /// relu(bn2(y2)) flattened, `[B, C·HW]`.
    pub flat: Vec<f32>,
    /// relu(fc1(flat)), `[B, hidden]`.
    pub h1: Vec<f32>,
    /// logits, then softmax probabilities, `[B, K]`.
    pub probs: Vec<f32>,
    /// d loss / d logits, `[B, K]`.
    pub dlogits: Vec<f32>,
    /// d loss / d h1 (then / d fc1 pre-activation), `[B, hidden]`.
    pub dh1: Vec<f32>,
    /// d loss / d flat, `[B, C·HW]`.
    pub dflat: Vec<f32>,
    /// d loss / d a1, `[C, B·HW]`.
    pub da1: Vec<f32>,
    /// The convolutions' own buffers.
    pub conv: Scratch,
}

impl Workspace {
    pub fn new(dims: Dims, capacity: usize) -> Workspace {
        let n = capacity * INPUT_LEN;
        let c = dims.channels;
        Workspace {
            dims,
            capacity,
            y1: vec![0.0; c * n],
            a1: vec![0.0; c * n],
            y2: vec![0.0; c * n],
            flat: vec![0.0; c * n],
            h1: vec![0.0; capacity * dims.hidden],
            probs: vec![0.0; capacity * dims.classes],
            dlogits: vec![0.0; capacity * dims.classes],
            dh1: vec![0.0; capacity * dims.hidden],
            dflat: vec![0.0; c * n],
            da1: vec![0.0; c * n],
            conv: Scratch::default(),
        }
    }

    /// Whether this workspace serves a model of `dims` for `windows` windows.
    pub fn fits(&self, dims: Dims, windows: usize) -> bool {
        self.dims == dims && self.capacity >= windows
    }
}
