//! The pairs of a minibatch that each prior averages over.
//!
//! They are found on the CPU from actions, rewards and episodes (cheap integer work, on the
//! thread that gathers the next batch) and sent to the device once per batch, with weights
//! already divided by their pair count: a masked mean is then one product and one sum,
//! `(x · w).sum()`, and a set with no pair has all-zero weights, so its mean is 0 — never
//! 0 / 0 = NaN.
//!
//! Task separation compares χ of every ordered pair of different episodes, nearly all B²
//! of them, and task consistency reads the same `[B, B]` matrix of cross-entropies, so
//! both sets are dense `[B, B]` masks. The three same-action priors often need
//! far fewer pairs and are symmetric, so [`ActionPairs`] lists the unordered ones when that
//! is cheaper.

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

/// The same-action pairs are listed while at most this fraction of the batch's unordered
/// pairs share an action; beyond it the `[B, B]` masks are cheaper. Chosen by measurement
/// on the default backend: see model/PERFORMANCE.md, "Listed pairs vs masks" (the break-even
/// points, and how many pairs share an action in random and in greedy data).
pub const MAX_LISTED_FRACTION: f64 = 0.2;

/// Pairs are listed only while their difference matrix (P · B entries) stays this small
/// (16 MB of f32).
pub const MAX_DIFFERENCE_ENTRIES: usize = 1 << 22;

/// The pairs of transitions with the same action, which proportionality, causality and
/// repeatability average over, in one of two forms that give the same means: the listed
/// pairs when they are few, else `[B, B]` masks.
// One per minibatch: the variants' sizes (a Burn tensor is 256 bytes) do not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum ActionPairs {
    /// The unordered pairs, listed.
    Listed(ListedPairs),
    /// Masks over the ordered pairs (i ≠ j).
    Masks {
        /// a_i = a_j, i ≠ j: proportionality and repeatability.
        same_action: PairMask,
        /// a_i = a_j and r_i ≠ r_j: causality.
        other_reward: PairMask,
    },
}

/// The unordered pairs {i, j}, i < j, with a_i = a_j.
///
/// The three priors are symmetric in i and j, and so are their pair sets, so their mean over
/// the ordered pairs (i ≠ j) of Eq. 1 equals the mean over these unordered ones.
#[derive(Debug, Clone)]
pub struct ListedPairs {
    /// `[P, B]`, row p = e_i − e_j for pair p = {i, j}: `difference · x` is every x_i − x_j
    /// in one matmul, and its gradient is one more (cheaper than a gather by index:
    /// model/PERFORMANCE.md, "Why ops are fused").
    pub difference: Tensor<2>,
    /// `[P, 1]`: `1 / count` for every pair, the weights of the mean over all of them
    /// (proportionality, repeatability).
    pub same: Tensor<2>,
    /// `[P, 1]`: `1 / other_reward_count` for the pairs with r_i ≠ r_j, 0 for the others
    /// (causality).
    pub other_reward: Tensor<2>,
    /// Unordered pairs with a_i = a_j.
    pub count: usize,
    /// Unordered pairs with a_i = a_j and r_i ≠ r_j.
    pub other_reward_count: usize,
}

impl ActionPairs {
    /// The pairs of one minibatch, listed or as masks by [`MAX_LISTED_FRACTION`] and
    /// [`MAX_DIFFERENCE_ENTRIES`]; `rewards[i]` is r_{t+1} of transition i.
    pub fn new(actions: &[i64], rewards: &[f32], device: &Device) -> Self {
        let b = actions.len();
        let pairs = same_action_pairs(actions, rewards);
        let all = b * b.saturating_sub(1) / 2;
        let few = pairs.len() as f64 <= MAX_LISTED_FRACTION * all as f64;
        if b > 0 && few && pairs.len() * b <= MAX_DIFFERENCE_ENTRIES {
            Self::Listed(ListedPairs::new(pairs, b, device))
        } else {
            Self::masks_of(&pairs, b, device)
        }
    }

    /// The pairs, listed whatever their number (as masks for an empty batch, which has no
    /// row for the placeholder pair).
    pub fn listed(actions: &[i64], rewards: &[f32], device: &Device) -> Self {
        let (pairs, b) = (same_action_pairs(actions, rewards), actions.len());
        if b == 0 {
            return Self::masks_of(&pairs, b, device);
        }
        Self::Listed(ListedPairs::new(pairs, b, device))
    }

    /// The pairs as `[B, B]` masks whatever their number.
    pub fn masks(actions: &[i64], rewards: &[f32], device: &Device) -> Self {
        Self::masks_of(&same_action_pairs(actions, rewards), actions.len(), device)
    }

    /// Masks over both orders (i, j) and (j, i) of each listed pair.
    fn masks_of(pairs: &[(usize, usize, bool)], b: usize, device: &Device) -> Self {
        let (mut same_a, mut other_r) = (vec![0.0f32; b * b], vec![0.0f32; b * b]);
        for &(i, j, other_reward) in pairs {
            for at in [i * b + j, j * b + i] {
                same_a[at] = 1.0;
                if other_reward {
                    other_r[at] = 1.0;
                }
            }
        }
        Self::Masks {
            same_action: PairMask::from_indicator(same_a, b, device),
            other_reward: PairMask::from_indicator(other_r, b, device),
        }
    }
}

/// (i, j, r_i ≠ r_j) for i < j with a_i = a_j.
fn same_action_pairs(actions: &[i64], rewards: &[f32]) -> Vec<(usize, usize, bool)> {
    let b = actions.len();
    let mut pairs = Vec::new();
    for i in 0..b {
        pairs.extend((i + 1..b).filter(|&j| actions[i] == actions[j]).map(|j| (i, j, rewards[i] != rewards[j])));
    }
    pairs
}

impl ListedPairs {
    fn new(mut pairs: Vec<(usize, usize, bool)>, b: usize, device: &Device) -> Self {
        let count = pairs.len();
        let other_reward_count = pairs.iter().filter(|p| p.2).count();
        let mean_weight = |n: usize| if n > 0 { 1.0 / n as f32 } else { 0.0 };
        let (same_weight, other_weight) = (mean_weight(count), mean_weight(other_reward_count));
        let mut same = vec![same_weight; count];
        let mut other: Vec<f32> = pairs.iter().map(|&(_, _, r)| if r { other_weight } else { 0.0 }).collect();
        // Without a pair, one pair (0, 0) of weight 0: the terms are then 0, never the mean
        // over nothing, and no tensor has a zero-length dimension.
        if pairs.is_empty() {
            pairs.push((0, 0, false));
            same = vec![0.0];
            other = vec![0.0];
        }
        let mut difference = vec![0.0f32; pairs.len() * b];
        for (p, &(i, j, _)) in pairs.iter().enumerate() {
            difference[p * b + i] += 1.0;
            difference[p * b + j] -= 1.0;
        }
        let column = |v: Vec<f32>| Tensor::from_data(TensorData::new(v, [pairs.len(), 1]), device);
        Self {
            difference: Tensor::from_data(TensorData::new(difference, [pairs.len(), b]), device),
            same: column(same),
            other_reward: column(other),
            count,
            other_reward_count,
        }
    }
}

/// The pair sets of the robotic and task-coherence priors.
#[derive(Debug, Clone)]
pub struct PairMasks {
    /// a_i = a_j: proportionality, causality (also r_i ≠ r_j) and repeatability; listed as
    /// i < j, or masks over i ≠ j.
    pub same_action: ActionPairs,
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
        // Both episode indicators in one pass over the pairs (this runs every training step).
        let (mut same_e, mut other_e) = (vec![0.0f32; b * b], vec![0.0f32; b * b]);
        for i in 0..b {
            for j in 0..b {
                if episodes[i] != episodes[j] {
                    other_e[i * b + j] = 1.0;
                } else if i != j {
                    same_e[i * b + j] = 1.0;
                }
            }
        }
        Self {
            same_action: ActionPairs::new(actions, rewards, device),
            same_episode: PairMask::from_indicator(same_e, b, device),
            other_episode: PairMask::from_indicator(other_e, b, device),
        }
    }
}

/// ‖x_i − x_j‖² for all pairs of rows of `x` `[B, D]`: `[B, B]`.
///
/// One matmul, [x_i, ‖x_i‖², 1] · [−2x_j, 1, ‖x_j‖²] = ‖x_i‖² + ‖x_j‖² − 2 x_i·x_j, rather than
/// a `[B, B, D]` broadcast: a broadcasting op over B²·D elements and the reduction in its
/// backward pass cost more than a small matmul (model/PERFORMANCE.md, "Why ops are fused").
/// (The rounding error, ~1e-7 ‖x‖², does not matter inside exp(−·) and a mean of squares.)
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

/// Every pair set of one minibatch as row-major `[B, B]` weights `1 / count` (0 elsewhere), on
/// the CPU: a_i = a_j (i ≠ j), a_i = a_j with r_i ≠ r_j, same episode (i ≠ j), other
/// episode — the dense masks a population stacks (see [`crate::population_batch`]).
pub(crate) fn dense_pair_weights(actions: &[i64], rewards: &[f32], episodes: &[i64]) -> [Vec<f32>; 4] {
    let b = actions.len();
    let mut sets: [Vec<f32>; 4] = std::array::from_fn(|_| vec![0.0f32; b * b]);
    for i in 0..b {
        for j in (0..b).filter(|&j| j != i) {
            let at = i * b + j;
            if actions[i] == actions[j] {
                sets[0][at] = 1.0;
                if rewards[i] != rewards[j] {
                    sets[1][at] = 1.0;
                }
            }
            sets[if episodes[i] == episodes[j] { 2 } else { 3 }][at] = 1.0;
        }
    }
    for set in &mut sets {
        let count = set.iter().filter(|&&v| v != 0.0).count();
        if count > 0 {
            let w = 1.0 / count as f32;
            set.iter_mut().for_each(|v| *v *= w);
        }
    }
    sets
}
