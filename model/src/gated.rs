//! The MT-LRP network (paper §4.1, Eq. 2).
//!
//! χ(o) = softmax(χ_pre(o)) with χ_pre a linear map N → T (with bias); φ_pre is the identity;
//! a gating tensor G `[T, M, N]` holds T linear observation-state maps, and
//!
//! s_i = Σ_k χ_k(o) ⟨G[k, i, :], o⟩.                                             (Eq. 2)

use burn::config::Config;
use burn::module::{Initializer, Module, Param};
use burn::nn::{Linear, LinearConfig};
use burn::tensor::activation::log_softmax;
use burn::tensor::{Device, Tensor};

use crate::encoder::EncoderOutput;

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
    pub fn init(&self, device: &Device) -> Gated {
        let xavier = Initializer::XavierUniform { gain: 1.0 };
        let gate = LinearConfig::new(self.n_inputs, self.n_gates).with_initializer(xavier.clone()).init(device);
        let gate = Linear { bias: Some(Initializer::Zeros.init([self.n_gates], device)), ..gate };
        let g = xavier.init_with(
            [self.n_gates, self.state_dim, self.n_inputs],
            Some(self.n_inputs),
            Some(self.state_dim),
            device,
        );
        Gated { gate, g }
    }
}

impl Gated {
    /// Eq. 2 on a batch of (already normalised) inputs `x` `[R, N]`.
    ///
    /// Burn's cost here is per operation and per pass over x, not per flop, so ONE matmul of
    /// x with [χ_pre's weight | G as N × M·T] gives the gate logits and all projections: the
    /// backward pass then copies x transposed once (burn-ndarray's matmul makes its operands
    /// contiguous), not twice. The gating sum over k is M small row sums on `[R, T]`.
    pub fn forward(&self, x: Tensor<2>) -> EncoderOutput {
        let [rows, _] = x.dims();
        let [t, m, n] = self.g.lazy_shape().dims::<3>();
        // [N, M·T], column i·T + k = G[k, i, :]: state dimension i's T projections side by side.
        let g_flat = self.g.val().swap_dims(0, 1).reshape([m * t, n]).transpose();
        let weights = Tensor::cat(vec![self.gate.weight.val(), g_flat], 1); // [N, T + M·T]
        let z = x.matmul(weights);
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
