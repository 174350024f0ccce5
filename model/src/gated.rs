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

use burn::tensor::{Device, Tensor};

use crate::init::{xavier_uniform, zeros};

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
    pub(crate) fn g_rows(&self) -> Tensor<2> {
        let [t, m, f] = self.g.lazy_shape().dims::<3>();
        self.g.val().swap_dims(0, 1).reshape([m * t, f])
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
