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
use burn::tensor::{Device, Tensor, TensorData};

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
        let gate = LinearConfig::new(self.n_inputs, self.n_gates)
            .with_initializer(xavier.clone())
            .init(device);
        let gate = Linear {
            bias: Some(Initializer::Zeros.init([self.n_gates], device)),
            ..gate
        };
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
    /// Burn's cost here is per operation and per pass over x, not per flop, so: ONE matmul
    /// of x with [χ_pre's weight | G as N × T·M] gives the gate logits and all T projections
    /// (the backward pass then transposes x once, not twice), and the gating sum over k is
    /// two tiny matmuls with constant 0/1 matrices instead of a broadcast and a reduction.
    pub fn forward(&self, x: Tensor<2>) -> EncoderOutput {
        let [rows, _] = x.dims();
        let [t, m, n] = self.g.lazy_shape().dims::<3>();
        let device = x.device();
        let g_flat = self.g.val().reshape([t * m, n]).transpose(); // [N, T·M], column k·M+i = G[k,i,:]
        let weights = Tensor::cat(vec![self.gate.weight.val(), g_flat], 1); // [N, T + T·M]
        let z = x.matmul(weights);
        let bias = self.gate.bias.as_ref().expect("χ_pre has a bias").val();
        let logits = z.clone().slice([0..rows, 0..t]) + bias.unsqueeze_dim(0);
        let projections = z.slice([0..rows, t..t + t * m]); // ⟨G[k,i,:], o⟩ at k·M+i
        let log_gates = log_softmax(logits, 1); // log χ, [R, T]
        let gates = log_gates.clone().exp(); // χ, [R, T]
        // s_i = Σ_k χ_k ⟨G[k,i,:], o⟩: repeat χ_k over i, multiply, sum over k.
        let repeat = Tensor::<2>::from_data(gating_matrix(t, m, true), &device); // [T, T·M]
        let sum_k = Tensor::<2>::from_data(gating_matrix(t, m, false), &device); // [T·M, M]
        let states = (gates.clone().matmul(repeat) * projections).matmul(sum_k);
        EncoderOutput {
            states,
            gates,
            log_gates,
        }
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

/// 0/1 matrices of the gating sum: `repeat` = true gives `[T, T·M]` with row k one on columns
/// k·M..(k+1)·M; false gives `[T·M, M]` with row k·M+i one in column i.
fn gating_matrix(t: usize, m: usize, repeat: bool) -> TensorData {
    let mut values = vec![0.0f32; t * m * if repeat { t } else { m }];
    for k in 0..t {
        for i in 0..m {
            let (row, col, width) = if repeat { (k, k * m + i, t * m) } else { (k * m + i, i, m) };
            values[row * width + col] = 1.0;
        }
    }
    let shape = if repeat { [t, t * m] } else { [t * m, m] };
    TensorData::new(values, shape)
}
