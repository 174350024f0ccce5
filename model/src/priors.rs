//! The robotic priors of LRP (paper §3, Eq. 1), as masked means over minibatch pairs.
//!
//! With s = φ(o_t), s' = φ(o_{t+1}) and Δs = s' − s:
//! - temporal coherence:  E[‖Δs_t‖²]
//! - proportionality:     E[(‖Δs_{t2}‖ − ‖Δs_{t1}‖)² | a_{t1} = a_{t2}]
//! - causality:           E[exp(−‖s_{t2} − s_{t1}‖²) | a_{t1} = a_{t2}, r_{t1+1} ≠ r_{t2+1}]
//! - repeatability:       E[exp(−‖s_{t2} − s_{t1}‖²) ‖Δs_{t2} − Δs_{t1}‖² | a_{t1} = a_{t2}]

use burn::tensor::Tensor;

use crate::pairs::{pairwise_sq_diff, pairwise_sq_dist, PairMasks};

/// The four terms of Eq. 1 (unweighted), each a `[1]` tensor.
#[derive(Debug, Clone)]
pub struct PriorTerms {
    /// E‖Δs‖².
    pub temporal: Tensor<1>,
    /// Same action ⇒ same magnitude of state change.
    pub proportionality: Tensor<1>,
    /// Same action, different reward ⇒ dissimilar states.
    pub causality: Tensor<1>,
    /// Same action in similar states ⇒ similar state change.
    pub repeatability: Tensor<1>,
}

/// Eq. 1's terms for states `s` `[B, M]` and next states `s_next` `[B, M]`.
///
/// `norm_eps` goes inside the square root of ‖Δs‖: the root's derivative is infinite at 0,
/// and a transition whose state does not move is common (e.g. velocity-0 actions).
pub fn robotic_priors(s: Tensor<2>, s_next: Tensor<2>, masks: &PairMasks, norm_eps: f64) -> PriorTerms {
    let [b, _] = s.dims();
    let ds = s_next - s.clone(); // Δs, [B, M]
    let ds_sq = ds.clone().square().sum_dim(1); // ‖Δs_i‖², [B, 1]
    let temporal = ds_sq.clone().sum().div_scalar(b as f64);

    let ds_norm = ds_sq.add_scalar(norm_eps).sqrt(); // ‖Δs_i‖, [B, 1]
    let norm_diff_sq = pairwise_sq_diff(ds_norm); // (‖Δs_j‖ − ‖Δs_i‖)²
    let proportionality = masks.same_action.mean(norm_diff_sq);

    let similarity = pairwise_sq_dist(s).neg().exp(); // exp(−‖s_j − s_i‖²)
    let causality = masks.same_action_other_reward.mean(similarity.clone());
    let ds_dist = pairwise_sq_dist(ds); // ‖Δs_j − Δs_i‖²
    let repeatability = masks.same_action.mean(similarity * ds_dist);

    PriorTerms { temporal, proportionality, causality, repeatability }
}
