//! The pairs of a minibatch that each prior averages over.
//!
//! They are found on the CPU from actions, rewards and episodes (cheap integer work, on the
//! thread that gathers the next batch) and sent to the device once per batch, with weights
//! already divided by their pair count: a masked mean is then one product and one sum,
//! `(x · w).sum()`, and a set with no pair has all-zero weights, so its mean is 0 — never
//! 0 / 0 = NaN.
//!
//! Task coherence compares χ of every ordered pair of different episodes, nearly all B²
//! of them, so its sets are dense `[B, B]` masks. The three same-action priors need far
//! fewer pairs and are symmetric, so [`ActionPairs`] lists the unordered ones.

use burn::tensor::{Device, Int, Tensor, TensorData};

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

/// Above this many entries (16 MB of f32) the difference matrix of [`ActionPairs`] gives way
/// to gathering rows by index. It has P · B entries, up to B³ / 2 when every transition of
/// the batch has the same action: 0.5 M at the paper's B = 100, but 62 M at B = 500.
pub const MAX_DIFFERENCE_ENTRIES: usize = 1 << 22;

/// The unordered pairs {i, j}, i < j, of transitions with the same action: the pairs of
/// proportionality, causality and repeatability.
///
/// Those three priors are symmetric in i and j, and so are their pair sets, so their mean
/// over the ordered pairs (i ≠ j) of Eq. 1 equals the mean over these unordered ones. With
/// ten actions only about one pair in ten shares its action, so the pair terms are computed
/// on the ~B²/20 pairs listed here rather than on all B² pairs of the batch.
#[derive(Debug, Clone)]
pub struct ActionPairs {
    /// How [`Self::differences`] takes x_i − x_j.
    gather: PairGather,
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

// One per minibatch: the variants' sizes (a Burn tensor is 256 bytes) do not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
enum PairGather {
    /// `[P, B]`, row p = e_i − e_j for pair p = {i, j}: one matmul gives every x_i − x_j, and
    /// its gradient is one more. Gathers by index cost several times that on ndarray.
    Difference(Tensor<2>),
    /// i and j of each pair, `[P]` each: memory linear in P, for batches where the
    /// difference matrix would exceed [`MAX_DIFFERENCE_ENTRIES`].
    Indices(Tensor<1, Int>, Tensor<1, Int>),
}

impl ActionPairs {
    /// The pairs of one minibatch; `rewards[i]` is r_{t+1} of transition i.
    pub fn new(actions: &[i64], rewards: &[f32], device: &Device) -> Self {
        Self::with_limit(actions, rewards, MAX_DIFFERENCE_ENTRIES, device)
    }

    /// As [`Self::new`], gathering by index when the difference matrix would have more than
    /// `max_difference_entries` entries.
    pub fn with_limit(actions: &[i64], rewards: &[f32], max_difference_entries: usize, device: &Device) -> Self {
        let b = actions.len();
        let mut pairs = Vec::new();
        for i in 0..b {
            pairs.extend((i + 1..b).filter(|&j| actions[i] == actions[j]).map(|j| (i, j, rewards[i] != rewards[j])));
        }
        let count = pairs.len();
        let other_reward_count = pairs.iter().filter(|p| p.2).count();
        let mean_weight = |n: usize| if n > 0 { 1.0 / n as f32 } else { 0.0 };
        let (same, other) = (mean_weight(count), mean_weight(other_reward_count));
        let mut same = vec![same; count];
        let mut other: Vec<f32> = pairs.iter().map(|&(_, _, r)| if r { other } else { 0.0 }).collect();
        // Without a pair, one pair (0, 0) of weight 0: the terms are then 0, never the mean
        // over nothing, and no tensor has a zero-length dimension.
        if pairs.is_empty() {
            pairs.push((0, 0, false));
            same = vec![0.0];
            other = vec![0.0];
        }
        let column = |v: Vec<f32>| Tensor::from_data(TensorData::new(v, [pairs.len(), 1]), device);
        Self {
            gather: PairGather::new(&pairs, b, max_difference_entries, device),
            same: column(same),
            other_reward: column(other),
            count,
            other_reward_count,
        }
    }

    /// x_i − x_j for every pair, `[P, D]`, from `x` `[B, D]`.
    pub fn differences(&self, x: Tensor<2>) -> Tensor<2> {
        match &self.gather {
            PairGather::Difference(d) => d.clone().matmul(x),
            PairGather::Indices(i, j) => x.clone().select(0, i.clone()) - x.select(0, j.clone()),
        }
    }

    /// Whether the pairs are gathered by index (see [`MAX_DIFFERENCE_ENTRIES`]).
    pub fn gathers_by_index(&self) -> bool {
        matches!(self.gather, PairGather::Indices(..))
    }
}

impl PairGather {
    fn new(pairs: &[(usize, usize, bool)], b: usize, max_difference_entries: usize, device: &Device) -> Self {
        if pairs.len() * b > max_difference_entries {
            let index = |pick: fn(&(usize, usize, bool)) -> usize| {
                let v: Vec<i64> = pairs.iter().map(|p| pick(p) as i64).collect();
                Tensor::from_data(TensorData::new(v, [pairs.len()]), device)
            };
            return Self::Indices(index(|p| p.0), index(|p| p.1));
        }
        let mut difference = vec![0.0f32; pairs.len() * b];
        for (p, &(i, j, _)) in pairs.iter().enumerate() {
            difference[p * b + i] += 1.0;
            difference[p * b + j] -= 1.0;
        }
        Self::Difference(Tensor::from_data(TensorData::new(difference, [pairs.len(), b]), device))
    }
}

/// The pair sets of the robotic and task-coherence priors.
#[derive(Debug, Clone)]
pub struct PairMasks {
    /// a_i = a_j (i < j): proportionality, causality (also r_i ≠ r_j) and repeatability.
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
