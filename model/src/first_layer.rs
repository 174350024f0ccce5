//! The first layer's gradient, written by hand: the one place in the crate where a gradient
//! is not left to autodiff.
//!
//! Every linear map that reads the inputs is one matrix per member, the population's
//! [`Population::input_weights`] `[R, K_f, N]` (see [`crate::Encoder::fused_weights`]), and
//! the first layer is z = x · Wᵀ, with x the batch's normalised inputs `[G, 2B, N]`. A
//! training step ([`loss_and_grads`]) computes z outside the autodiff graph, from the weights'
//! values, and lets it enter the graph as a leaf. Autodiff then differentiates everything
//! after it — the rest of the network and the whole loss, which is always differentiated by
//! autodiff, never by hand — and stops at ∂L/∂z `[G, K, 2B, K_f]`. The gradient of the first
//! layer is then
//!
//! ∂L/∂W = (∂L/∂z)ᵀ · x,
//!
//! per member (see [`Population::add_first_layer_grads`]).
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
//! `the_first_layer_gradient_is_the_autodiff_gradient` in `model/tests/it/population.rs`).

use burn::optim::GradientsParams;

use crate::batch::Batch;
use crate::loss::{loss_of, Loss, LossWeights};
use crate::population::{project, Population};

/// Every member's loss on `batch` and the gradient of their sum with respect to every
/// parameter, as a training step computes them: the first layer's by hand (see the module
/// docs), the rest by autodiff. `model` must be on an autodiff device.
pub fn loss_and_grads(model: &Population, batch: &Batch, weights: &LossWeights) -> (Loss, GradientsParams) {
    let x = batch.inputs.clone().without_autodiff();
    let w = model.input_weights.val().without_autodiff(); // [R, K_f, N]
    let z = project(x.clone(), w).autodiff().require_grad();
    let loss = loss_of(model.head(z.clone()), model, batch, weights);
    let mut autodiff_grads = loss.total.backward();
    let dz = z.grad_remove(&mut autodiff_grads).expect("z is a leaf of the loss");
    let mut grads = GradientsParams::from_grads(autodiff_grads, model);
    model.add_first_layer_grads(dz, x, &mut grads);
    (loss, grads)
}

/// The reference for [`loss_and_grads`]: the same loss, differentiated by autodiff through
/// every member's whole network. Slower; for tests and checks.
pub fn loss_and_grads_autodiff(model: &Population, batch: &Batch, weights: &LossWeights) -> (Loss, GradientsParams) {
    let loss = loss_of(model.forward(batch.inputs.clone()), model, batch, weights);
    let grads = GradientsParams::from_grads(loss.total.backward(), model);
    (loss, grads)
}
