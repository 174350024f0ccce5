//! The task-coherence prior of MT-LRP (paper §4.2, Eqs. 4–6), for every member of a
//! population at once (leading `[G, K]` dimensions, see [`crate::population`]).
//!
//! - task consistency (Eq. 5): E[H(χ(o_{t1}), χ(o_{t2})) | episode_{t1} = episode_{t2}]
//! - task separation  (Eq. 6): E[exp(−H(χ(o_{t1}), χ(o_{t2}))) | episode_{t1} ≠ episode_{t2}]
//!
//! with the cross-entropy H(p, q) = −Σ_k p_k log q_k. Eq. 4 adds the two: L_τ = L_con + L_sep,
//! and Eq. 3 weights the sum by ω_τ.

use burn::tensor::Tensor;

use crate::pairs::PairSets;
use crate::priors::along_batch;

/// Eqs. 5 and 6 per member (`[G, K, 1, 1]` each) from χ(o) `gates` and log χ(o) `log_gates`
/// `[G, K, B, T]` (from a log-softmax, so no log of a rounded zero).
///
/// Consistency, Σᵢⱼ Wᵢⱼ Σₖ χᵢₖ log χⱼₖ (negated), is Σᵢₖ χᵢₖ (W log χ)ᵢₖ: a product with the
/// mask rather than a pass over the `[B, B]` cross-entropies. Separation needs them:
/// neg_h[i, j] = Σ_k χ_k(o_i) log χ_k(o_j) = −H(χ(o_i), χ(o_j)), one matmul for every pair.
pub fn task_coherence(gates: Tensor<4>, log_gates: Tensor<4>, pairs: &PairSets) -> [Tensor<4>; 2] {
    let w_log = pairs.same_episode.weights.clone().matmul(log_gates.clone()); // [G, K, B, T]
    let consistency = along_batch((gates.clone() * w_log).sum_dim(3)).sum_dim(3).neg();
    let neg_h = gates.matmul(log_gates.swap_dims(2, 3)); // [G, K, B, B]
    [consistency, pairs.other_episode.mean(neg_h.exp())]
}
