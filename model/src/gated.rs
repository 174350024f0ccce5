//! The MT-LRP network (paper §4.1, Eq. 2).
//!
//! χ(o) = softmax(χ_pre(o)) with χ_pre a linear map N → T (with bias); φ_pre is the identity;
//! a gating tensor G `[T, M, N]` holds T linear observation-state maps, and
//!
//! s_i = Σ_k χ_k(o) ⟨G[k, i, :], o⟩.                                             (Eq. 2)

use burn::config::Config;
use burn::module::{Module, Param};
use burn::nn::Linear;
use rand::rngs::ChaCha8Rng;

use crate::init::{xavier_uniform, zeros};
use burn::optim::GradientsParams;
use burn::tensor::activation::log_softmax;
use burn::tensor::{Device, Tensor};

use crate::encoder::{add_grad, EncoderOutput};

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
}

/// χ_pre (the gate's linear layer) and the gating tensor G.
#[derive(Module, Debug)]
pub struct Gated {
    /// χ_pre: weight `[N, T]` (Burn stores linear weights input-major), bias `[T]`.
    pub gate: Linear,
    /// G: `[T, M, N]`, one linear map N → M per gate unit.
    pub g: Param<Tensor<3>>,
}

impl GatedConfig {
    /// A network with Glorot (Xavier) uniform weights: χ_pre's weight with fans (N, T), each
    /// G[k] with fans (N, M) as the N → M linear map it is. χ_pre's bias starts at zero (the
    /// gate starts undecided), as in the PyTorch reference.
    pub fn init(&self, rng: &mut ChaCha8Rng, device: &Device) -> Gated {
        let (n, t, m) = (self.n_inputs, self.n_gates, self.state_dim);
        let gate = Linear { weight: xavier_uniform(rng, [n, t], n, t, device), bias: Some(zeros([t], device)) };
        let g = xavier_uniform(rng, [t, m, n], n, m, device);
        Gated { gate, g }
    }
}

impl Gated {
    /// Eq. 2 on a batch of (already normalised) inputs `x` `[R, N]`: the head applied to
    /// x · [`Self::fused_weights`].
    pub fn forward(&self, x: Tensor<2>) -> EncoderOutput {
        self.head(x.matmul(self.fused_weights()))
    }

    /// [χ_pre's weight | G as N × M·T], `[N, T + M·T]`: every linear map of the network in one
    /// matrix.
    ///
    /// Burn's cost here is per operation and per pass over x, not per flop, so ONE matmul of
    /// x with this matrix gives the gate logits and all projections. Column T + i·T + k is
    /// G[k, i, :]: state dimension i's T projections side by side.
    pub fn fused_weights(&self) -> Tensor<2> {
        let [t, m, n] = self.g.lazy_shape().dims::<3>();
        let g_flat = self.g.val().swap_dims(0, 1).reshape([m * t, n]).transpose();
        Tensor::cat(vec![self.gate.weight.val(), g_flat], 1)
    }

    /// Eq. 2 from the projections `z` = x · [`Self::fused_weights`] `[R, T + M·T]`: the gate
    /// (bias, softmax) and the gating sum over k, M small row sums on `[R, T]`.
    pub fn head(&self, z: Tensor<2>) -> EncoderOutput {
        let [rows, _] = z.dims();
        let [t, m, _] = self.g.lazy_shape().dims::<3>();
        let bias = self.gate.bias.as_ref().expect("χ_pre has a bias").val();
        let logits = z.clone().slice([0..rows, 0..t]) + bias.unsqueeze_dim(0);
        let log_gates = log_softmax(logits, 1); // log χ, [R, T]
        let gates = log_gates.clone().exp(); // χ, [R, T]
                                             // s_i = Σ_k χ_k ⟨G[k,i,:], o⟩
        let states = (0..m)
            .map(|i| {
                let first = t + i * t;
                let projections = z.clone().slice([0..rows, first..first + t]); // [R, T]
                (gates.clone() * projections).sum_dim(1) // [R, 1]
            })
            .collect();
        EncoderOutput { states: Tensor::cat(states, 1), gates, log_gates }
    }

    /// Hand the gradient of the loss with respect to [`Self::fused_weights`], given
    /// transposed (`[T + M·T, N]`), to χ_pre's weight and G in `grads`, adding it to what
    /// is there (G's L1 gradient).
    pub(crate) fn add_fused_weight_grads(&self, grad_t: Tensor<2>, grads: &mut GradientsParams) {
        let [t, m, n] = self.g.lazy_shape().dims::<3>();
        let gate_grad = grad_t.clone().narrow(0, 0, t).transpose(); // [N, T]
                                                                    // Rows T + i·T + k are G[k, i, :] (see `fused_weights`).
        let g_grad = grad_t.narrow(0, t, m * t).reshape([m, t, n]).swap_dims(0, 1); // [T, M, N]
        add_grad(grads, self.gate.weight.id, gate_grad);
        add_grad(grads, self.g.id, g_grad);
    }

    /// Σ |G|: the L1 norm of φ's weights (not χ's: see `crate::loss`).
    pub fn phi_l1(&self) -> Tensor<1> {
        self.g.val().abs().sum()
    }

    /// N, T, M.
    pub fn dims(&self) -> [usize; 3] {
        let [t, m, n] = self.g.lazy_shape().dims::<3>();
        [n, t, m]
    }
}
