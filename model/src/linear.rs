//! The LRP baseline (Jonschkowski & Brock): one linear map s = W o, no gate.

use burn::config::Config;
use burn::module::{Module, Param};
use rand::rngs::ChaCha8Rng;

use burn::optim::GradientsParams;
use burn::tensor::{Device, Tensor};

use crate::init::xavier_uniform;
use crate::output::{add_grad, EncoderOutput};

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
    /// States of (already normalised) inputs `x` `[R, N]`: the head applied to
    /// z = x · [`Self::fused_weights`]ᵀ.
    pub fn forward(&self, x: Tensor<2>) -> EncoderOutput {
        self.head(x.matmul(self.fused_weights().transpose()))
    }

    /// W itself, `[M, N]`.
    pub fn fused_weights(&self) -> Tensor<2> {
        self.w.val()
    }

    /// The output for the projections `z` = x Wᵀ `[R, M]`, which are the states. With no
    /// gate, χ is the one-unit distribution (1): `gates` are ones and `log_gates` zeros,
    /// constants without gradient.
    pub fn head(&self, z: Tensor<2>) -> EncoderOutput {
        let [rows, _] = z.dims();
        let device = z.device();
        EncoderOutput {
            states: z,
            gates: Tensor::ones([rows, 1], &device),
            log_gates: Tensor::zeros([rows, 1], &device),
        }
    }

    /// Hand the gradient of the loss with respect to [`Self::fused_weights`] (`[M, N]`) to W
    /// in `grads`, adding it to what is there.
    pub(crate) fn add_fused_weight_grads(&self, grad: Tensor<2>, grads: &mut GradientsParams) {
        add_grad(grads, self.w.id, grad);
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
