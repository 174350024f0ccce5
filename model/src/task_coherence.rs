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
    let [g, k, _, t] = gates.dims();
    if t == 1 {
        return single_gate(pairs, [g, k]);
    }
    from_cross_entropies(gates, log_gates, pairs)
}

/// Eqs. 5 and 6 for any number of gates.
fn from_cross_entropies(gates: Tensor<4>, log_gates: Tensor<4>, pairs: &PairSets) -> [Tensor<4>; 2] {
    let w_log = pairs.same_episode.weights.clone().matmul(log_gates.clone()); // [G, K, B, T]
    let consistency = along_batch((gates.clone() * w_log).sum_dim(3)).sum_dim(3).neg();
    let neg_h = gates.matmul(log_gates.swap_dims(2, 3)); // [G, K, B, B]
    [consistency, pairs.other_episode.mean(neg_h.exp())]
}

/// The two terms of a single-gate encoder (LRP), `[G, K, 1, 1]` each: χ ≡ 1 and log χ ≡ 0
/// exactly (a softmax over one logit), so consistency is 0 and separation the mean of
/// exp(0) = 1 over the other-episode pairs: the same values, to the bit, as the general form,
/// without its `[G, K, B, B]` matmul and exp. No gradient is lost: a log-softmax over one
/// logit passes none back (g − 1 · g = 0).
fn single_gate(pairs: &PairSets, [g, k]: [usize; 2]) -> [Tensor<4>; 2] {
    let weights = pairs.other_episode.weights.clone(); // [G, 1, B, B]
    let b = weights.dims()[2];
    let separation = weights.reshape([g, 1, 1, b * b]).sum_dim(3).repeat_dim(1, k);
    [Tensor::zeros([g, k, 1, 1], &separation.device()), separation]
}

#[cfg(test)]
mod tests {
    use super::{from_cross_entropies, single_gate};
    use crate::device::Backend;
    use crate::pairs::{PairColumns, PairForm, PairSets};
    use crate::values::f32_values;
    use burn::tensor::Tensor;

    #[test]
    fn one_gate_gives_the_general_forms_bits_on_every_cpu_backend() {
        let (g, k, b) = (2, 3, 24);
        // Episodes of uneven lengths, so that the two groups' pair counts differ.
        let columns = |group: i64| PairColumns {
            actions: vec![0; b],
            rewards: vec![0.0; b],
            episodes: (0..b as i64).map(|t| t / (3 + 2 * group)).collect(),
        };
        for backend in Backend::built().into_iter().filter(|b| b.runs_on_cpu()) {
            let device = backend.device().unwrap();
            let pairs = PairSets::new(&[columns(0), columns(1)], PairForm::Auto, &device);
            let ones = Tensor::<4>::ones([g, k, b, 1], &device);
            let general = from_cross_entropies(ones.clone(), ones.zeros_like(), &pairs).map(f32_values);
            let shortcut = single_gate(&pairs, [g, k]).map(f32_values);
            assert_eq!(general[0], vec![0.0; g * k], "consistency, {backend:?}");
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&shortcut[1]), bits(&general[1]), "separation, {backend:?}");
            let (first, second) = (shortcut[1][0], shortcut[1][k]);
            assert!((first - 1.0).abs() < 1e-6 && (second - 1.0).abs() < 1e-6, "{first}, {second}");
        }
    }
}
