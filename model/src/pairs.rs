//! The B × B pairs of a minibatch that each prior averages over.
//!
//! Masks are built on the CPU from actions, rewards and episodes (cheap integer work) and
//! sent to the device once per batch as f32 matrices that are already divided by their pair
//! count: a masked mean is then one product and one sum, `(x · m).sum()`, and a mask with no
//! pair is all zeros, so its mean is 0 — never 0 / 0 = NaN.

use burn::tensor::{Device, Tensor, TensorData};

/// Pairs (i, j) selected by a predicate, as weights `1 / count` (0 elsewhere).
#[derive(Debug, Clone)]
pub struct PairMask {
    /// `[B, B]`, `1 / count` on selected pairs, 0 elsewhere.
    pub weights: Tensor<2>,
    /// Number of selected (ordered) pairs.
    pub count: usize,
}

impl PairMask {
    /// `[B, B]` mask of the ordered pairs (i, j) for which `select(i, j)` holds.
    pub fn new(b: usize, device: &Device, select: impl Fn(usize, usize) -> bool) -> Self {
        let mut values = vec![0.0f32; b * b];
        for i in 0..b {
            for j in 0..b {
                if select(i, j) {
                    values[i * b + j] = 1.0;
                }
            }
        }
        Self::from_indicator(values, b, device)
    }

    /// The mask of a row-major `[B, B]` 0/1 indicator.
    fn from_indicator(mut values: Vec<f32>, b: usize, device: &Device) -> Self {
        let count = values.iter().filter(|&&v| v != 0.0).count();
        if count > 0 {
            let w = 1.0 / count as f32;
            values.iter_mut().for_each(|v| *v *= w);
        }
        let weights = Tensor::from_data(TensorData::new(values, [b, b]), device);
        Self { weights, count }
    }

    /// Mean of `x` `[B, B]` over the selected pairs; 0 when there are none.
    pub fn mean(&self, x: Tensor<2>) -> Tensor<1> {
        (x * self.weights.clone()).sum()
    }
}

/// The four pair sets of the robotic and task-coherence priors.
#[derive(Debug, Clone)]
pub struct PairMasks {
    /// a_i = a_j, i ≠ j: proportionality and repeatability.
    pub same_action: PairMask,
    /// a_i = a_j and r_i ≠ r_j: causality.
    pub same_action_other_reward: PairMask,
    /// Same episode, i ≠ j: task consistency.
    pub same_episode: PairMask,
    /// Different episodes: task separation.
    pub other_episode: PairMask,
}

impl PairMasks {
    /// Masks of one minibatch; `rewards[i]` is r_{t+1} of transition i.
    pub fn new(actions: &[i64], rewards: &[f32], episodes: &[i64], device: &Device) -> Self {
        let b = actions.len();
        assert!(rewards.len() == b && episodes.len() == b, "batch columns differ in length");
        // All four indicators in one pass over the pairs (this runs every training step).
        let mut masks = [(); 4].map(|_| vec![0.0f32; b * b]);
        let [same_a, same_a_other_r, same_e, other_e] = &mut masks;
        for i in 0..b {
            for j in 0..b {
                let at = i * b + j;
                if episodes[i] != episodes[j] {
                    other_e[at] = 1.0;
                } else if i != j {
                    same_e[at] = 1.0;
                }
                if i != j && actions[i] == actions[j] {
                    same_a[at] = 1.0;
                    if rewards[i] != rewards[j] {
                        same_a_other_r[at] = 1.0;
                    }
                }
            }
        }
        let [same_a, same_a_other_r, same_e, other_e] = masks.map(|m| PairMask::from_indicator(m, b, device));
        Self {
            same_action: same_a,
            same_action_other_reward: same_a_other_r,
            same_episode: same_e,
            other_episode: other_e,
        }
    }
}

/// ‖x_i − x_j‖² for all pairs of rows of `x` `[B, D]`: `[B, B]`.
///
/// One matmul, [x_i, ‖x_i‖², 1] · [−2x_j, 1, ‖x_j‖²] = ‖x_i‖² + ‖x_j‖² − 2 x_i·x_j, rather than
/// a `[B, B, D]` broadcast: on ndarray a broadcasting op over B²·D elements, and the
/// reduction in its backward pass, cost several times a small matmul. (The rounding error,
/// ~1e-7 ‖x‖², does not matter inside exp(−·) and a mean of squares.)
pub fn pairwise_sq_dist(x: Tensor<2>) -> Tensor<2> {
    let sq = x.clone().square().sum_dim(1); // [B, 1]
    let ones = Tensor::ones_like(&sq);
    let left = Tensor::cat(vec![x.clone(), sq.clone(), ones.clone()], 1);
    let right = Tensor::cat(vec![x.mul_scalar(-2.0), ones, sq], 1);
    left.matmul(right.transpose())
}

/// (a_j − a_i)² for all pairs of a column `a` `[B, 1]`: `[B, B]`, element [i, j].
pub fn pairwise_sq_diff(a: Tensor<2>) -> Tensor<2> {
    (a.clone().transpose() - a).square()
}
