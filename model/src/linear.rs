//! The LRP baseline (Jonschkowski & Brock): one linear map s = W o, no gate.

use burn::config::Config;
use burn::module::{Initializer, Module, Param};
use burn::tensor::{Device, Tensor};

use crate::encoder::EncoderOutput;

/// Shape of an LRP network.
#[derive(Config, Debug, PartialEq)]
pub struct LrpConfig {
    /// N: inputs per observation.
    #[config(default = 768)]
    pub n_inputs: usize,
    /// M: state dimension (the paper reports M = 4; M = 2 is the other variant).
    #[config(default = 4)]
    pub state_dim: usize,
}

/// s = W o with W `[M, N]`.
#[derive(Module, Debug)]
pub struct Lrp {
    /// W: `[M, N]`, row i maps an observation to state dimension i.
    pub w: Param<Tensor<2>>,
}

impl LrpConfig {
    /// Glorot (Xavier) uniform W with fans (N, M).
    pub fn init(&self, device: &Device) -> Lrp {
        let w = Initializer::XavierUniform { gain: 1.0 }.init_with(
            [self.state_dim, self.n_inputs],
            Some(self.n_inputs),
            Some(self.state_dim),
            device,
        );
        Lrp { w }
    }
}

impl Lrp {
    /// States of (already normalised) inputs `x` `[R, N]`. With no gate, χ is the one-unit
    /// distribution (1): `gates` are ones and `log_gates` zeros, constants without gradient.
    pub fn forward(&self, x: Tensor<2>) -> EncoderOutput {
        let [rows, _] = x.dims();
        let device = x.device();
        let states = x.matmul(self.w.val().transpose());
        EncoderOutput { states, gates: Tensor::ones([rows, 1], &device), log_gates: Tensor::zeros([rows, 1], &device) }
    }

    /// Σ |W|: the L1 norm of φ's weights.
    pub fn phi_l1(&self) -> Tensor<1> {
        self.w.val().abs().sum()
    }

    /// N, M.
    pub fn dims(&self) -> [usize; 2] {
        let [m, n] = self.w.lazy_shape().dims::<2>();
        [n, m]
    }
}
