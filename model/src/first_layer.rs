//! The first layer's gradient, written by hand: the one place in the crate where a gradient
//! is not left to autodiff.
//!
//! Every linear map that reads the inputs is one matrix W, the encoder's fused weights
//! `[K, N]` (see [`Encoder::fused_weights`]), and the first layer is z = x · Wᵀ, with x the
//! batch's normalised inputs `[2B, N]`. A training step ([`loss_and_grads`]) computes z outside
//! the autodiff graph, from the weights' values, and lets it enter the graph as a leaf.
//! Autodiff then differentiates everything after it — the rest of the network and the whole
//! loss, which is always differentiated by autodiff, never by hand — and stops at ∂L/∂z
//! `[2B, K]`. The gradient of the first layer is then
//!
//! ∂L/∂W = (∂L/∂z)ᵀ · x,
//!
//! which the encoder hands to the parameters W is made of (χ_pre's weight, and G or φ_pre's
//! first weight).
//!
//! Why: through autodiff, ∂L/∂W would be computed from the transposed inputs xᵀ, the largest
//! tensor of the step, and burn-ndarray's matmul first copies them, element by element, into
//! a contiguous buffer — the costliest single part of a training step. By hand only the small
//! ∂L/∂z is transposed, and x is read in its own layout. (Measurements: `model/PERFORMANCE.md`,
//! "Fused first-layer weights".)
//!
//! [`loss_and_grads_autodiff`] is the reference: the same loss, differentiated by autodiff
//! through the whole network. The two give the same loss and the same gradients, up to
//! float rounding, for every kind of encoder (the test
//! `the_training_step_gradient_is_the_autodiff_gradient` in `model/tests/it/model.rs`).

use burn::module::Module;
use burn::optim::GradientsParams;

use crate::batch::Batch;
use crate::encoder::Encoder;
use crate::loss::{loss_terms, loss_terms_of, LossConfig, LossTerms};

/// The loss of one minibatch and its gradient with respect to every trainable parameter,
/// as one training step computes them: the first layer's gradient by hand (see the module
/// docs), the rest by autodiff. The same numbers as [`loss_and_grads_autodiff`], up to
/// float rounding. `model` must be on an autodiff device.
pub fn loss_and_grads(model: &Encoder, batch: &Batch, loss: &LossConfig) -> (LossTerms, GradientsParams) {
    let x = batch.inputs.clone().without_autodiff();
    let w = model.valid().fused_weights(); // [K, N]
    let z = x.clone().matmul(w.transpose()).autodiff().require_grad();
    let terms = loss_terms_of(model.head(z.clone()), model, batch, loss);
    let mut autodiff_grads = terms.total.backward();
    let dz = z.grad_remove(&mut autodiff_grads).expect("z is a leaf of the loss");
    let mut grads = GradientsParams::from_grads(autodiff_grads, model);
    model.add_fused_weight_grads(dz.transpose().matmul(x), &mut grads);
    (terms, grads)
}

/// The reference for [`loss_and_grads`]: the loss of one minibatch ([`loss_terms`]) and its
/// gradient with respect to every trainable parameter, all of it by autodiff through the
/// whole network, `GradientsParams::from_grads(loss_terms(model, batch, loss).total.backward(),
/// model)`. Slower; for tests and checks. `model` must be on an autodiff device.
pub fn loss_and_grads_autodiff(model: &Encoder, batch: &Batch, loss: &LossConfig) -> (LossTerms, GradientsParams) {
    let terms = loss_terms(model, batch, loss);
    let grads = GradientsParams::from_grads(terms.total.backward(), model);
    (terms, grads)
}
