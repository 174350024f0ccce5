//! What an encoder computes, and how the networks hand back hand-written gradients.
//!
//! A leaf of the crate: it imports nothing from it, so that [`crate::gated`],
//! [`crate::linear`], [`crate::encoder`] and [`crate::loss`] all build on it and none of
//! them on each other's internals.

use burn::module::ParamId;
use burn::optim::GradientsParams;
use burn::tensor::Tensor;

/// What an encoder computes for a batch of R observations.
#[derive(Debug, Clone)]
pub struct EncoderOutput {
    /// s = φ(o), `[R, M]`.
    pub states: Tensor<2>,
    /// χ(o), `[R, T]` (T = 1 and χ = 1 for LRP).
    pub gates: Tensor<2>,
    /// log χ(o) from a log-softmax, `[R, T]` (never the log of a rounded zero).
    pub log_gates: Tensor<2>,
}

/// `grads[id] += grad` (or `= grad` when there is none yet).
pub(crate) fn add_grad<const D: usize>(grads: &mut GradientsParams, id: ParamId, grad: Tensor<D>) {
    let sum = match grads.remove::<D>(id) {
        Some(other) => other + grad,
        None => grad,
    };
    grads.register(id, sum);
}

/// What a population computes: every member's output for its group's observations, as
/// `[G, K, rows, ·]` (G batch groups of K members, see [`crate::population`]).
#[derive(Debug, Clone)]
pub struct PopulationOutput {
    /// s = φ(o), `[G, K, rows, M]`.
    pub states: Tensor<4>,
    /// χ(o), `[G, K, rows, T]` (T = 1 and χ = 1 for LRP).
    pub gates: Tensor<4>,
    /// log χ(o) from a log-softmax, `[G, K, rows, T]`.
    pub log_gates: Tensor<4>,
}

impl PopulationOutput {
    /// The output of a population of one member for one group, `[1, 1, rows, ·]`, as an
    /// encoder's `[rows, ·]`.
    pub fn squeeze_member(self) -> EncoderOutput {
        let flat = |x: Tensor<4>| -> Tensor<2> { x.squeeze_dim::<3>(0).squeeze_dim(0) };
        EncoderOutput { states: flat(self.states), gates: flat(self.gates), log_gates: flat(self.log_gates) }
    }
}
