//! The task-coherence prior of MT-LRP (paper §4.2, Eqs. 4–6).
//!
//! - task consistency (Eq. 5): E[H(χ(o_{t1}), χ(o_{t2})) | episode_{t1} = episode_{t2}]
//! - task separation  (Eq. 6): E[exp(−H(χ(o_{t1}), χ(o_{t2}))) | episode_{t1} ≠ episode_{t2}]
//!
//! with the cross-entropy H(p, q) = −Σ_k p_k log q_k. Eq. 4 adds the two: L_τ = L_con + L_sep,
//! and Eq. 3 weights the sum by ω_τ.

use burn::tensor::Tensor;

use crate::pairs::PairMasks;

/// Task consistency and task separation (unweighted), each a `[1]` tensor.
#[derive(Debug, Clone)]
pub struct TaskCoherenceTerms {
    /// Eq. 5.
    pub consistency: Tensor<1>,
    /// Eq. 6.
    pub separation: Tensor<1>,
}

/// Eqs. 5 and 6 for χ(o) `gates` `[B, T]` and log χ(o) `log_gates` `[B, T]` (from a
/// log-softmax, so no log of a rounded zero).
pub fn task_coherence(gates: Tensor<2>, log_gates: Tensor<2>, masks: &PairMasks) -> TaskCoherenceTerms {
    // One matmul gives every pair: neg_h[i, j] = Σ_k χ_k(o_i) log χ_k(o_j) = −H(χ(o_i), χ(o_j)).
    let neg_h = gates.matmul(log_gates.transpose());
    TaskCoherenceTerms {
        consistency: masks.same_episode.mean(neg_h.clone()).neg(),
        separation: masks.other_episode.mean(neg_h.exp()),
    }
}
