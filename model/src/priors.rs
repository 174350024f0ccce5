//! The robotic priors of LRP (paper §3, Eq. 1), as masked means over minibatch pairs, for
//! every member of a population at once (leading `[G, K]` dimensions, see
//! [`crate::population`]).
//!
//! With s = φ(o_t), s' = φ(o_{t+1}) and Δs = s' − s:
//! - temporal coherence:  E[‖Δs_t‖²]
//! - proportionality:     E[(‖Δs_{t2}‖ − ‖Δs_{t1}‖)² | a_{t1} = a_{t2}]
//! - causality:           E[exp(−‖s_{t2} − s_{t1}‖²) | a_{t1} = a_{t2}, r_{t1+1} ≠ r_{t2+1}]
//! - repeatability:       E[exp(−‖s_{t2} − s_{t1}‖²) ‖Δs_{t2} − Δs_{t1}‖² | a_{t1} = a_{t2}]

use burn::tensor::{Device, Tensor, TensorData};

use crate::pairs::{ActionMasks, ListedPairs, PairSets};

/// Eq. 1's four terms per member, `[G, K, 1, 4]` in the order of the list above, for states
/// `s` and next states `s_next` `[G, K, B, M]`.
///
/// `norm_eps` goes inside the square root of ‖Δs‖: the root's derivative is infinite at 0,
/// and a transition whose state does not move is common (e.g. velocity-0 actions).
pub fn robotic_priors(s: Tensor<4>, s_next: Tensor<4>, pairs: &PairSets, norm_eps: f64) -> Tensor<4> {
    let ds = s_next - s.clone(); // Δs, [G, K, B, M]
    let ds_sq = ds.clone().square().sum_dim(3); // ‖Δs_i‖², [G, K, B, 1]
    let temporal = along_batch(ds_sq.clone()).mean_dim(3);
    let n_sq = ds_sq.clone().add_scalar(norm_eps); // n² = ‖Δs‖² + ε
    let n = n_sq.clone().sqrt(); // n = ‖Δs‖
                                 // Each group's terms come from its own form; the other form's weights are 0 for it.
    let listed = pairs.listed.as_ref().map(|l| listed_terms(s.clone(), ds.clone(), n.clone(), l));
    let masked = pairs.masks.as_ref().map(|m| masked_terms(s, ds, ds_sq, n_sq, n, m));
    let same_action = match (listed, masked) {
        (Some(l), Some(m)) => l + m,
        (Some(terms), None) | (None, Some(terms)) => terms,
        (None, None) => unreachable!("every group's same-action pairs have a form"),
    };
    Tensor::cat(vec![temporal, same_action], 3)
}

/// Proportionality, causality and repeatability over listed pairs, `[G, K, 1, 3]`.
///
/// Every pair quantity is a squared distance between rows i and j of [s | Δs | ‖Δs‖]: the
/// pairs' row differences, squared, and three small matmuls that add up their columns give
/// ‖s_j − s_i‖², ‖Δs_j − Δs_i‖² and (‖Δs_j‖ − ‖Δs_i‖)². Training is bound by the number and
/// the kind of tensor operations, so this is written for few of them, and for ones that are
/// cheap on every CPU backend: no column slices and no reductions along the pair dimension
/// (model/PERFORMANCE.md, "Why ops are fused").
fn listed_terms(s: Tensor<4>, ds: Tensor<4>, n: Tensor<4>, pairs: &ListedPairs) -> Tensor<4> {
    let m = s.dims()[3];
    let rows = Tensor::cat(vec![s, ds, n], 3); // [G, K, B, 2M + 1]
    let diff_sq = pairs.differences(rows).square(); // [G, K, P, 2M + 1]
    let device = diff_sq.device();
    let sum_of = |columns: std::ops::Range<usize>| diff_sq.clone().matmul(selector(2 * m + 1, columns, &device));
    let state_dist = sum_of(0..m); // ‖s_j − s_i‖², [G, K, P, 1]
    let change_dist = sum_of(m..2 * m); // ‖Δs_j − Δs_i‖²
    let norm_diff = sum_of(2 * m..2 * m + 1); // (‖Δs_j‖ − ‖Δs_i‖)²
    let similarity = state_dist.neg().exp(); // exp(−‖s_j − s_i‖²)
    let row = |x: Tensor<4>| -> Tensor<4> {
        let [g, k, p, _] = x.dims();
        x.reshape([g, k, 1, p])
    };
    let pair_terms = Tensor::cat(vec![row(norm_diff), row(similarity.clone()), row(similarity * change_dist)], 2);
    pairs.means(pair_terms) // of [G, K, 3, P]
}

/// `[1, 1, n, 1]`: ones at `columns`, so that `x · selector` sums those columns of x.
fn selector(n: usize, columns: std::ops::Range<usize>, device: &Device) -> Tensor<4> {
    let v: Vec<f32> = (0..n).map(|r| if columns.contains(&r) { 1.0 } else { 0.0 }).collect();
    Tensor::from_data(TensorData::new(v, [1, 1, n, 1]), device)
}

/// Proportionality, causality and repeatability over `[B, B]` masks, `[G, K, 1, 3]`, written so that few
/// operations touch the pair matrices. Every pair set is symmetric, and so is every pair
/// quantity, which turns two of the three terms into matrix products with the mask W (row
/// sums r = W·1):
///
/// - proportionality: Σᵢⱼ Wᵢⱼ (nᵢ − nⱼ)² = 2 Σᵢ rᵢ nᵢ² − 2 nᵀ W n, with n = ‖Δs‖;
/// - repeatability: Σᵢⱼ Aᵢⱼ ‖Δsᵢ − Δsⱼ‖² = 2 Σᵢ ‖Δsᵢ‖² (A·1)ᵢ − 2 Σᵢ Δsᵢ · (A Δs)ᵢ, with
///   A = W ⊙ exp(−‖sᵢ − sⱼ‖²): one product of A with [1 | Δs].
///
/// Rounding differs from the pairwise form by about 1e-7 of ‖Δs‖² (as in
/// [`neg_pairwise_sq_dist`]).
fn masked_terms(
    s: Tensor<4>,
    ds: Tensor<4>,
    ds_sq: Tensor<4>,
    n_sq: Tensor<4>,
    n: Tensor<4>,
    masks: &ActionMasks,
) -> Tensor<4> {
    let same = &masks.same_action;
    let wn = same.weights.clone().matmul(n.clone()); // W n, [G, K, B, 1]
    let proportionality = along_batch(n_sq * same.row_sums.clone() - n * wn).sum_dim(3).mul_scalar(2.0);
    let similarity = neg_pairwise_sq_dist(s).exp(); // exp(−‖s_j − s_i‖²), [G, K, B, B]
    let causality = masks.other_reward.mean(similarity.clone());
    let a = similarity * same.weights.clone(); // A
    let ones = Tensor::ones_like(&ds_sq);
    let ay = a.matmul(Tensor::cat(vec![ones, ds.clone()], 3)); // [A·1 | A Δs], [G, K, B, 1 + M]
    let z = Tensor::cat(vec![ds_sq, ds.neg()], 3); // [‖Δs‖² | −Δs]
    let repeatability = along_batch((z * ay).sum_dim(3)).sum_dim(3).mul_scalar(2.0);
    Tensor::cat(vec![proportionality, causality, repeatability], 3)
}

/// A per-transition column `[G, K, B, 1]` as a row `[G, K, 1, B]` (the same memory), so that a
/// sum over the batch runs along the last, contiguous dimension: ndarray sums that in eight
/// lanes, where a sum along another dimension is a loop over its B entries.
pub(crate) fn along_batch(x: Tensor<4>) -> Tensor<4> {
    let [g, k, b, _] = x.dims();
    x.reshape([g, k, 1, b])
}

/// −‖x_i − x_j‖² for all pairs of rows of every member's `x` `[G, K, B, D]`: `[G, K, B, B]`.
///
/// One batched matmul, [x_i, ‖x_i‖², 1] · [2x_j, −1, −‖x_j‖²] = −(‖x_i‖² + ‖x_j‖² − 2 x_i·x_j),
/// rather than a `[B, B, D]` broadcast: a broadcasting op over B²·D elements and the
/// reduction in its backward pass cost more than a small matmul (model/PERFORMANCE.md, "Why
/// ops are fused"). The rounding error, ~1e-7 ‖x‖², does not matter inside exp(−·).
pub fn neg_pairwise_sq_dist(x: Tensor<4>) -> Tensor<4> {
    let sq = x.clone().square().sum_dim(3); // [G, K, B, 1]
    let ones = Tensor::ones_like(&sq);
    let left = Tensor::cat(vec![x.clone(), sq.clone(), ones.clone()], 3);
    let right = Tensor::cat(vec![x.mul_scalar(2.0), ones.neg(), sq.neg()], 3);
    left.matmul(right.swap_dims(2, 3))
}
