//! The robotic priors of LRP (paper §3, Eq. 1), as masked means over minibatch pairs.
//!
//! With s = φ(o_t), s' = φ(o_{t+1}) and Δs = s' − s:
//! - temporal coherence:  E[‖Δs_t‖²]
//! - proportionality:     E[(‖Δs_{t2}‖ − ‖Δs_{t1}‖)² | a_{t1} = a_{t2}]
//! - causality:           E[exp(−‖s_{t2} − s_{t1}‖²) | a_{t1} = a_{t2}, r_{t1+1} ≠ r_{t2+1}]
//! - repeatability:       E[exp(−‖s_{t2} − s_{t1}‖²) ‖Δs_{t2} − Δs_{t1}‖² | a_{t1} = a_{t2}]

use std::ops::Range;

use burn::tensor::{Device, Tensor, TensorData};

use crate::pairs::{pairwise_sq_diff, pairwise_sq_dist, ActionPairs, ListedPairs, PairMasks};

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
    let ds = s_next - s.clone(); // Δs, [B, M]
    let ds_sq = ds.clone().square().sum_dim(1); // ‖Δs_i‖², [B, 1]
    let temporal = ds_sq.clone().mean();
    let ds_norm = ds_sq.add_scalar(norm_eps).sqrt(); // ‖Δs_i‖, [B, 1]
    let [proportionality, causality, repeatability] = match &masks.same_action {
        ActionPairs::Listed(pairs) => listed_pair_terms(s, ds, ds_norm, pairs),
        ActionPairs::Masks { same_action, other_reward } => {
            let similarity = pairwise_sq_dist(s).neg().exp(); // exp(−‖s_j − s_i‖²)
            [
                same_action.mean(pairwise_sq_diff(ds_norm)), // (‖Δs_j‖ − ‖Δs_i‖)²
                other_reward.mean(similarity.clone()),
                same_action.mean(similarity * pairwise_sq_dist(ds)), // ·‖Δs_j − Δs_i‖²
            ]
        }
    };
    PriorTerms { temporal, proportionality, causality, repeatability }
}

/// Proportionality, causality and repeatability over listed pairs.
///
/// Every pair quantity is a squared distance between rows i and j of [s | Δs | ‖Δs‖]: the
/// pairs' row differences, squared, and three small matmuls that add up their columns give
/// ‖s_j − s_i‖², ‖Δs_j − Δs_i‖² and (‖Δs_j‖ − ‖Δs_i‖)². Training is bound by the number and
/// the kind of tensor operations, so this is written for few of them, and for ones that are
/// cheap on every CPU backend: no column slices and no reductions along the pair dimension
/// (model/PERFORMANCE.md, "Why ops are fused").
fn listed_pair_terms(s: Tensor<2>, ds: Tensor<2>, ds_norm: Tensor<2>, pairs: &ListedPairs) -> [Tensor<1>; 3] {
    let [_, m] = s.dims();
    let rows = Tensor::cat(vec![s, ds, ds_norm], 1); // [B, 2M + 1]
    let diff_sq = pairs.difference.clone().matmul(rows).square(); // [P, 2M + 1]
    let device = diff_sq.device();
    let sum_of = |columns: Range<usize>| diff_sq.clone().matmul(selector(2 * m + 1, columns, &device));
    let state_dist = sum_of(0..m); // ‖s_j − s_i‖², [P, 1]
    let change_dist = sum_of(m..2 * m); // ‖Δs_j − Δs_i‖²
    let norm_diff = sum_of(2 * m..2 * m + 1); // (‖Δs_j‖ − ‖Δs_i‖)²
    let similarity = state_dist.neg().exp(); // exp(−‖s_j − s_i‖²)
    let mean = |x: Tensor<2>, weights: &Tensor<2>| (x * weights.clone()).sum();
    [
        mean(norm_diff, &pairs.same),
        mean(similarity.clone(), &pairs.other_reward),
        mean(similarity * change_dist, &pairs.same),
    ]
}

/// `[n, 1]`: ones at `columns`, so that `x · selector` sums those columns of x.
fn selector(n: usize, columns: Range<usize>, device: &Device) -> Tensor<2> {
    let v: Vec<f32> = (0..n).map(|r| if columns.contains(&r) { 1.0 } else { 0.0 }).collect();
    Tensor::from_data(TensorData::new(v, [n, 1]), device)
}
