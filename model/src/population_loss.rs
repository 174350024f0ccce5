//! The MT-LRP objective (Eq. 3) of every member of a population at once, and its gradient.
//!
//! The same terms as [`crate::loss`], written with the leading `[G, K]` dimensions of
//! [`crate::population`]: each pair term is a batched `[B, B]` matrix per member, each masked
//! mean a product with the group's mask and two sums. What backward runs on is the sum of the
//! members' weighted totals, so each member's gradient is its own. The loss is differentiated
//! by autodiff; only the first layer's gradient is written by hand, as in
//! [`crate::first_layer`] (same seam, same reason), with [`loss_and_grads_autodiff`] as its
//! reference.

use burn::module::Module;
use burn::optim::GradientsParams;
use burn::tensor::{Tensor, TensorData};

use crate::loss::{LossConfig, N_TERMS};
use crate::output::PopulationOutput;
use crate::population::{project, Population};
use crate::population_batch::{PopulationBatch, StackedMasks};

/// Every member's loss terms on one batch, nothing read back yet.
#[derive(Debug, Clone)]
pub struct PopulationLoss {
    /// `[R, 7]`: member r's unweighted terms in the order of [`crate::TERM_NAMES`].
    pub terms: Tensor<2>,
    /// `[R]`: member r's weighted total.
    pub totals: Tensor<1>,
    /// `[1]`: the sum of the totals, what backward runs on.
    pub total: Tensor<1>,
}

/// The weights of every member's terms, `[R, 7]` ([`LossConfig::weights`] row by row), and
/// the ε of ‖Δs‖, which members share.
#[derive(Debug, Clone)]
pub struct LossWeights {
    /// `[R, 7]`.
    pub coefficients: Tensor<2>,
    /// ε inside the square root of ‖Δs‖.
    pub norm_epsilon: f64,
}

impl LossWeights {
    /// The weights of `losses` (one per member) for encoders of `n_gates` gates; `None` when
    /// the members' ε of ‖Δs‖ differ.
    pub fn new(losses: &[LossConfig], n_gates: usize, device: &burn::tensor::Device) -> Option<Self> {
        let norm_epsilon = losses.first()?.norm_epsilon;
        if losses.iter().any(|l| l.norm_epsilon != norm_epsilon) {
            return None;
        }
        let values: Vec<f32> = losses.iter().flat_map(|l| l.weights(n_gates).map(|w| w as f32)).collect();
        let coefficients = Tensor::from_data(TensorData::new(values, [losses.len(), N_TERMS]), device);
        Some(Self { coefficients, norm_epsilon })
    }
}

/// Every member's loss on `batch` from its output `out` on `batch.inputs`.
pub fn population_loss_of(
    out: PopulationOutput,
    model: &Population,
    batch: &PopulationBatch,
    weights: &LossWeights,
) -> PopulationLoss {
    let b = batch.len();
    let r = model.len();
    let s = out.states.clone().narrow(2, 0, b);
    let s_next = out.states.narrow(2, b, b);
    let [temporal, proportionality, causality, repeatability] =
        robotic_priors(s, s_next, &batch.masks, weights.norm_epsilon);
    // Task coherence looks at χ(o_t) only, as in `crate::loss`.
    let [consistency, separation] =
        task_coherence(out.gates.narrow(2, 0, b), out.log_gates.narrow(2, 0, b), &batch.masks);
    let [g, k, _, _] = temporal.dims();
    let l1 = model.phi_l1().reshape([g, k, 1, 1]);
    let terms = Tensor::cat(vec![temporal, proportionality, causality, repeatability, consistency, separation, l1], 3)
        .reshape([r, N_TERMS]);
    let totals = (terms.clone() * weights.coefficients.clone()).sum_dim(1).reshape([r]);
    PopulationLoss { terms, total: totals.clone().sum(), totals }
}

/// Eq. 1's four terms per member (`[G, K, 1, 1]` each) for states `s` and next states `s_next`
/// `[G, K, B, M]`; see [`crate::priors`].
///
/// The same means as there, written so that few operations touch the `[B, B]` pair matrices,
/// the largest tensors of a population's step. Every pair set is symmetric, and so is every
/// pair quantity, which turns two of the three same-action terms into matrix products with
/// the mask W (row sums r = W·1):
///
/// - proportionality: Σᵢⱼ Wᵢⱼ (nᵢ − nⱼ)² = 2 Σᵢ rᵢ nᵢ² − 2 nᵀ W n, with n = ‖Δs‖;
/// - repeatability: Σᵢⱼ Aᵢⱼ ‖Δsᵢ − Δsⱼ‖² = 2 Σᵢ ‖Δsᵢ‖² (A·1)ᵢ − 2 Σᵢ Δsᵢ · (A Δs)ᵢ, with
///   A = W ⊙ exp(−‖sᵢ − sⱼ‖²): one product of A with [1 | Δs].
///
/// Rounding differs from the pairwise form by about 1e-7 of ‖Δs‖² (as in
/// [`crate::pairs::pairwise_sq_dist`]).
fn robotic_priors(s: Tensor<4>, s_next: Tensor<4>, masks: &StackedMasks, norm_eps: f64) -> [Tensor<4>; 4] {
    let ds = s_next - s.clone(); // Δs, [G, K, B, M]
    let ds_sq = ds.clone().square().sum_dim(3); // ‖Δs_i‖², [G, K, B, 1]
    let temporal = ds_sq.clone().mean_dim(2);
    let n_sq = ds_sq.clone().add_scalar(norm_eps); // n² = ‖Δs‖² + ε
    let n = n_sq.clone().sqrt();
    let same = &masks.same_action;
    let wn = same.weights.clone().matmul(n.clone()); // W n, [G, K, B, 1]
    let proportionality = (n_sq * same.row_sums.clone() - n * wn).sum_dim(2).mul_scalar(2.0);

    let similarity = neg_pairwise_sq_dist(s).exp(); // exp(−‖s_j − s_i‖²), [G, K, B, B]
    let causality = masks.other_reward.mean(similarity.clone());
    let a = similarity * same.weights.clone(); // A
    let ones = Tensor::ones_like(&ds_sq);
    let ay = a.matmul(Tensor::cat(vec![ones, ds.clone()], 3)); // [A·1 | A Δs], [G, K, B, 1 + M]
    let z = Tensor::cat(vec![ds_sq, ds.neg()], 3); // [‖Δs‖² | −Δs]
    let repeatability = (z * ay).sum_dim(3).sum_dim(2).mul_scalar(2.0);
    [temporal, proportionality, causality, repeatability]
}

/// Eqs. 5 and 6 per member (`[G, K, 1, 1]` each) from χ and log χ `[G, K, B, T]`; see
/// [`crate::task_coherence`]. Consistency, Σᵢⱼ Wᵢⱼ Σₖ χᵢₖ log χⱼₖ, is Σᵢₖ χᵢₖ (W log χ)ᵢₖ: a
/// product with the mask rather than a pass over the `[B, B]` cross-entropies.
fn task_coherence(gates: Tensor<4>, log_gates: Tensor<4>, masks: &StackedMasks) -> [Tensor<4>; 2] {
    let w_log = masks.same_episode.weights.clone().matmul(log_gates.clone()); // [G, K, B, T]
    let consistency = (gates.clone() * w_log).sum_dim(3).sum_dim(2).neg();
    let neg_h = gates.matmul(log_gates.swap_dims(2, 3)); // −H(χ(o_i), χ(o_j)), [G, K, B, B]
    [consistency, masks.other_episode.mean(neg_h.exp())]
}

/// −‖x_i − x_j‖² for all pairs of rows of every member's `x` `[G, K, B, D]`: `[G, K, B, B]`,
/// one batched matmul [x_i, ‖x_i‖², 1] · [2x_j, −1, −‖x_j‖²] as in
/// [`crate::pairs::pairwise_sq_dist`], with the sign folded in.
fn neg_pairwise_sq_dist(x: Tensor<4>) -> Tensor<4> {
    let sq = x.clone().square().sum_dim(3); // [G, K, B, 1]
    let ones = Tensor::ones_like(&sq);
    let left = Tensor::cat(vec![x.clone(), sq.clone(), ones.clone()], 3);
    let right = Tensor::cat(vec![x.mul_scalar(2.0), ones.neg(), sq.neg()], 3);
    left.matmul(right.swap_dims(2, 3))
}

/// Every member's loss on `batch` and the gradient of their sum with respect to every
/// parameter, as a population training step computes them: the first layer's by hand (see
/// [`crate::first_layer`]), the rest by autodiff. `model` must be on an autodiff device.
pub fn loss_and_grads(
    model: &Population,
    batch: &PopulationBatch,
    weights: &LossWeights,
) -> (PopulationLoss, GradientsParams) {
    let x = batch.inputs.clone().without_autodiff();
    let w = model.first.val().without_autodiff(); // [R, K_f, N]
    let z = project(x.clone(), w).autodiff().require_grad();
    let loss = population_loss_of(model.head(z.clone()), model, batch, weights);
    let mut autodiff_grads = loss.total.backward();
    let dz = z.grad_remove(&mut autodiff_grads).expect("z is a leaf of the loss");
    let mut grads = GradientsParams::from_grads(autodiff_grads, model);
    model.add_first_layer_grads(dz, x, &mut grads);
    (loss, grads)
}

/// The reference for [`loss_and_grads`]: the same loss, differentiated by autodiff through
/// every member's whole network. For tests and checks.
pub fn loss_and_grads_autodiff(
    model: &Population,
    batch: &PopulationBatch,
    weights: &LossWeights,
) -> (PopulationLoss, GradientsParams) {
    let loss = population_loss_of(model.forward(batch.inputs.clone()), model, batch, weights);
    let grads = GradientsParams::from_grads(loss.total.backward(), model);
    (loss, grads)
}

/// Every member's loss on `batch`, without autodiff (for validation and the final loss).
pub fn evaluate(model: &Population, batch: &PopulationBatch, weights: &LossWeights) -> PopulationLoss {
    let model = model.valid();
    population_loss_of(model.forward(batch.inputs.clone()), &model, batch, weights)
}
