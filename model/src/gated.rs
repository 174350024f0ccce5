//! The MT-LRP network (paper §4.1, Eq. 2).
//!
//! χ(o) = softmax(χ_pre(o)) with χ_pre a linear map N → T (with bias); φ_pre extracts F
//! features shared by all tasks; a gating tensor G `[T, M, F]` holds T linear feature-state
//! maps, and
//!
//! s_i = Σ_k χ_k(o) ⟨G[k, i, :], φ_pre(o)⟩.                                      (Eq. 2)
//!
//! φ_pre is the identity (F = N) by default, as in the paper's experiments. The option the
//! paper names ("multi-task" features in the sense of Caruana) is a small MLP: layers of the
//! given widths, ReLU between them, the last one linear — `[F]` is one shared linear layer,
//! `[H, F]` a hidden ReLU layer of H units and then F features.

use burn::config::Config;
use burn::module::{Module, Param};
use burn::nn::Linear;
use rand::rngs::ChaCha8Rng;

use burn::optim::GradientsParams;
use burn::tensor::activation::{log_softmax, relu};
use burn::tensor::{Device, Tensor, TensorData};

use crate::init::{xavier_uniform, zeros};
use crate::output::{add_grad, EncoderOutput};

/// Shape of an MT-LRP network.
#[derive(Config, Debug, PartialEq)]
pub struct GatedConfig {
    /// N: inputs per observation (16 × 16 × 3 = 768 in the slot-car task).
    #[config(default = 768)]
    pub n_inputs: usize,
    /// T: gate units — more than the expected number of tasks.
    #[config(default = 5)]
    pub n_gates: usize,
    /// M: dimension of each task's state.
    #[config(default = 2)]
    pub state_dim: usize,
    /// Widths of φ_pre's layers; empty for the identity (see the module docs).
    #[config(default = "Vec::new()")]
    pub phi_pre: Vec<usize>,
}

/// χ_pre (the gate's linear layer), φ_pre and the gating tensor G.
#[derive(Module, Debug)]
pub struct Gated {
    /// χ_pre: weight `[N, T]` (Burn stores linear weights input-major), bias `[T]`.
    pub gate: Linear,
    /// G: `[T, M, F]`, one linear map F → M per gate unit.
    pub g: Param<Tensor<3>>,
    /// φ_pre's layers (none for the identity); the first takes the N inputs.
    pub phi_pre: Vec<Linear>,
}

impl GatedConfig {
    /// A network with Glorot (Xavier) uniform weights: χ_pre's weight with fans (N, T), each
    /// `G[k]` with fans (F, M) as the F → M linear map it is, each φ_pre layer with its own fans.
    /// Biases start at zero (χ's: the gate starts undecided, as in the PyTorch reference).
    /// φ_pre's weights are drawn after G, so the identity network is what it always was.
    pub fn init(&self, rng: &mut ChaCha8Rng, device: &Device) -> Gated {
        let (n, t, m) = (self.n_inputs, self.n_gates, self.state_dim);
        let f = self.n_features();
        let gate = Linear { weight: xavier_uniform(rng, [n, t], n, t, device), bias: Some(zeros([t], device)) };
        let g = xavier_uniform(rng, [t, m, f], f, m, device);
        let widths = std::iter::once(n).chain(self.phi_pre.iter().copied()).collect::<Vec<_>>();
        let phi_pre = widths
            .windows(2)
            .map(|w| Linear {
                weight: xavier_uniform(rng, [w[0], w[1]], w[0], w[1], device),
                bias: Some(zeros([w[1]], device)),
            })
            .collect();
        Gated { gate, g, phi_pre }
    }

    /// F: what φ_pre puts out (N for the identity).
    pub fn n_features(&self) -> usize {
        self.phi_pre.last().copied().unwrap_or(self.n_inputs)
    }
}

impl Gated {
    /// Eq. 2 on a batch of (already normalised) inputs `x` `[R, N]`: the head applied to
    /// z = x · [`Self::fused_weights`]ᵀ.
    pub fn forward(&self, x: Tensor<2>) -> EncoderOutput {
        self.head(x.matmul(self.fused_weights().transpose()))
    }

    /// Every linear map of the network that reads the inputs, as the rows of one `[K, N]`
    /// matrix: χ_pre's weight (T rows) and, with the identity φ_pre, G (M·T rows, row i·T + k
    /// is G[k, i, :]; K = T + M·T), or else φ_pre's first weight (K = T + its width).
    ///
    /// ONE matmul of x with this matrix gives the gate logits and all projections (or first
    /// features): a training step is bound by the number of tensor operations and passes
    /// over x, not by flops. Rows rather than columns: each of G's rows is a contiguous run
    /// of G, so building the matrix copies whole rows (and χ_pre's small `[N, T]` weight
    /// transposed), and the first layer's gradient (∂L/∂z)ᵀ · x (see [`crate::first_layer`])
    /// comes out in its layout. Measurements: model/PERFORMANCE.md, "Fused first-layer
    /// weights".
    pub fn fused_weights(&self) -> Tensor<2> {
        let second = match self.phi_pre.first() {
            None => self.g_rows(),
            Some(first) => first.weight.val().transpose(),
        };
        Tensor::cat(vec![self.gate.weight.val().transpose(), second], 0)
    }

    /// G as `[M·T, F]`: row i·T + k is G[k, i, :], state dimension i's T projections one
    /// after the other.
    fn g_rows(&self) -> Tensor<2> {
        let [t, m, f] = self.g.lazy_shape().dims::<3>();
        self.g.val().swap_dims(0, 1).reshape([m * t, f])
    }

    /// The projections ⟨G[k, i, :], φ_pre(o)⟩ `[R, M·T]` (column i·T + k) from the part of z
    /// after the gate logits, x times φ_pre's first weight: the rest of φ_pre (first bias,
    /// ReLU, further layers) and G finish them.
    fn projections(&self, after_logits: Tensor<2>) -> Tensor<2> {
        let (first, rest) = self.phi_pre.split_first().expect("a φ_pre layer");
        let mut h = after_logits + first.bias.as_ref().expect("φ_pre layers have biases").val().unsqueeze_dim(0);
        for layer in rest {
            h = layer.forward(relu(h));
        }
        h.matmul(self.g_rows().transpose())
    }

    /// Eq. 2 from `z` = x · [`Self::fused_weights`]ᵀ: the gate (bias, softmax), φ_pre's
    /// remaining layers and G if any, and the gating sum over k.
    ///
    /// Written for few tensor operations, and for ones that are cheap on every CPU backend:
    /// the bias enters as the outer product 1 · bᵀ (its gradient a matmul, not a reduction
    /// over rows), and the gating sum is two matmuls with 0/1 matrices rather than a slice,
    /// a product and a row sum per state dimension (model/PERFORMANCE.md, "The gate head's
    /// 0/1 matmuls").
    pub fn head(&self, z: Tensor<2>) -> EncoderOutput {
        let [rows, k] = z.dims();
        let [t, m, _] = self.g.lazy_shape().dims::<3>();
        let device = z.device();
        let bias = self.gate.bias.as_ref().expect("χ_pre has a bias").val().unsqueeze_dim(0); // [1, T]
        let logits = z.clone().slice([0..rows, 0..t]) + Tensor::ones([rows, 1], &device).matmul(bias);
        let log_gates = log_softmax(logits, 1); // log χ, [R, T]
        let gates = log_gates.clone().exp(); // χ, [R, T]

        // ⟨G[k,i,:], φ_pre(o)⟩ at column i·T + k, [R, M·T]
        let z_rest = z.slice([0..rows, t..k]);
        let projections = if self.phi_pre.is_empty() { z_rest } else { self.projections(z_rest) };
        let states = gating_sum(gates.clone(), projections, m);
        EncoderOutput { states, gates, log_gates }
    }

    /// Hand the gradient of the loss with respect to [`Self::fused_weights`] (`[K, N]`) to
    /// χ_pre's weight and to G or φ_pre's first weight in `grads`, adding it to what is
    /// there (their L1 gradient).
    pub(crate) fn add_fused_weight_grads(&self, grad: Tensor<2>, grads: &mut GradientsParams) {
        let [k, n] = grad.dims();
        let [t, m, _] = self.g.lazy_shape().dims::<3>();
        let gate_grad = grad.clone().narrow(0, 0, t).transpose(); // [N, T]
        add_grad(grads, self.gate.weight.id, gate_grad);
        let rest = grad.narrow(0, t, k - t);
        match self.phi_pre.first() {
            // Rows T + i·T + k are G[k, i, :] (see `g_rows`).
            None => add_grad(grads, self.g.id, rest.reshape([m, t, n]).swap_dims(0, 1)), // [T, M, N]
            Some(first) => add_grad(grads, first.weight.id, rest.transpose()),           // [N, H]
        }
    }

    /// Σ |weights of φ| — G and φ_pre's weights, not χ's and no biases (see `crate::loss`).
    pub fn phi_l1(&self) -> Tensor<1> {
        self.phi_pre.iter().fold(self.g.val().abs().sum(), |sum, layer| sum + layer.weight.val().abs().sum())
    }

    /// N, T, M.
    pub fn dims(&self) -> [usize; 3] {
        let [n, t] = self.gate.weight.lazy_shape().dims::<2>();
        let [_, m, _] = self.g.lazy_shape().dims::<3>();
        [n, t, m]
    }

    /// The widths of φ_pre's layers (empty for the identity).
    pub fn phi_pre_widths(&self) -> Vec<usize> {
        self.phi_pre.iter().map(|l| l.weight.lazy_shape().dims::<2>()[1]).collect()
    }

    /// φ's weights on the inputs as `[T, M, N]`, where φ is linear in o: G itself for the
    /// identity φ_pre, G · W₁ᵀ for one linear layer; `None` for a φ_pre with a ReLU.
    pub fn linear_phi_weights(&self) -> Option<Tensor<3>> {
        match self.phi_pre.as_slice() {
            [] => Some(self.g.val()),
            [only] => {
                let [t, m, f] = self.g.lazy_shape().dims::<3>();
                let [n, _] = only.weight.lazy_shape().dims::<2>();
                let w = self.g.val().reshape([t * m, f]).matmul(only.weight.val().transpose());
                Some(w.reshape([t, m, n]))
            }
            _ => None,
        }
    }
}

/// s_i = Σ_k χ_k ⟨G[k,i,:], φ_pre(o)⟩ (Eq. 2) from χ `[R, T]` and the projections `[R, M·T]`
/// (column i·T + k): χ repeated once per state dimension, times the projections, summed in
/// blocks of T columns — two matmuls with 0/1 matrices. `[R, M]`.
pub(crate) fn gating_sum(gates: Tensor<2>, projections: Tensor<2>, m: usize) -> Tensor<2> {
    let t = gates.dims()[1];
    let device = gates.device();
    let repeat = block_matrix([t, m * t], |r, c| c % t == r, &device);
    let block_sums = block_matrix([m * t, m], |r, c| r / t == c, &device);
    (gates.matmul(repeat) * projections).matmul(block_sums)
}

/// A `[rows, cols]` 0/1 matrix, 1 where `one(r, c)`.
fn block_matrix(shape: [usize; 2], one: impl Fn(usize, usize) -> bool, device: &Device) -> Tensor<2> {
    let [rows, cols] = shape;
    let values = (0..rows * cols).map(|at| if one(at / cols, at % cols) { 1.0f32 } else { 0.0 }).collect();
    Tensor::from_data(TensorData::new(values, shape), device)
}
