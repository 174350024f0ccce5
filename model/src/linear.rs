//! The LRP baseline (Jonschkowski & Brock): one linear map s = W o, no gate.

use burn::config::Config;
use burn::module::{Module, Param};
use rand::rngs::ChaCha8Rng;

use burn::tensor::{Device, Tensor};

use crate::init::xavier_uniform;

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
    pub fn init(&self, rng: &mut ChaCha8Rng, device: &Device) -> Lrp {
        let (n, m) = (self.n_inputs, self.state_dim);
        Lrp { w: xavier_uniform(rng, [m, n], n, m, device) }
    }
}

impl Lrp {
    /// W itself, `[M, N]`.
    pub fn fused_weights(&self) -> Tensor<2> {
        self.w.val()
    }

    /// N, M.
    pub fn dims(&self) -> [usize; 2] {
        let [m, n] = self.w.lazy_shape().dims::<2>();
        [n, m]
    }
}
