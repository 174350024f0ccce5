//! The pairs of a minibatch that each prior averages over, for every group of a population
//! (see [`crate::population`]).
//!
//! They are found on the CPU from actions, rewards and episodes (cheap integer work, on the
//! thread that gathers the next batch) and sent to the device once per batch, with weights
//! already divided by their pair count: a masked mean is then one product and one sum, and a
//! set with no pair has all-zero weights, so its mean is 0 — never 0 / 0 = NaN.
//!
//! Task separation compares χ of every ordered pair of different episodes, nearly all B²
//! of them, and task consistency reads the same pairs, so both sets are dense `[B, B]`
//! masks. The three same-action priors often need far fewer pairs and are symmetric, so a
//! group's same-action pairs are listed (the unordered ones) when that is cheaper, and are
//! masks otherwise ([`MAX_LISTED_FRACTION`]). Each group has its own form, decided from its
//! own batch alone; a population whose groups differ computes both and each group's terms
//! from its own form, the other's weights being zero for it. So a member's numbers do not
//! depend on the other groups of its population.

use burn::tensor::{Device, Tensor, TensorData};

use crate::device::ndarray_device;

/// A group's same-action pairs are listed while at most this fraction of the batch's
/// unordered pairs share an action; beyond it the `[B, B]` masks are cheaper. Chosen by
/// measurement on ndarray and flex: see model/PERFORMANCE.md, "Listed pairs vs masks" (the
/// break-even points, and how many pairs share an action in random and in greedy data). One
/// value for every population: a group's form must follow from its own batch alone.
pub const MAX_LISTED_FRACTION: f64 = 0.15;

/// A group's pairs are listed only while its difference matrix (P · B entries) stays this
/// small (16 MB of f32).
pub const MAX_DIFFERENCE_ENTRIES: usize = 1 << 22;

/// The padded pair count P of a batch whose longest list has `most` pairs, on `device`: the
/// weight-0 pairs appended to a group's list must leave every bit of its terms as they are,
/// whatever the other groups of its population hold — else a member's numbers would change
/// with the threads, a shard or a resumed run, by rounding (tested on every CPU backend built,
/// `model/tests/it/population.rs`). ndarray ([`sums_in_index_order`]) needs a multiple of 8;
/// the other backends get [`kernel_stable_pair_count`].
fn padded_pair_count(most: usize, device: &Device) -> usize {
    if sums_in_index_order(device) {
        most.max(1).next_multiple_of(8)
    } else {
        kernel_stable_pair_count(most)
    }
}

/// A multiple of 128, at least 384: each rule keeps one of flex's kernels on the same path
/// whatever the padding.
///
/// - The means sum along P in eight accumulators of up to 16 lanes (AVX-512), 128 values a
///   stride, so appended strides of zeros add exactly 0 (a length that is not a multiple of
///   128 would send some pairs through the tail loop).
/// - The column sums `[P, 2M + 1] · [2M + 1, 1]`: gemm computes a product of at most 256
///   outputs with other kernels than a larger one, so P stays above 256.
/// - The gradient of the row differences sums over P: gemm cuts the sum of a product with
///   more than 64 rows or columns into blocks whose length depends on P and on the CPU's caches,
///   but that of a product of at most 64 × 64 outputs into blocks of 512 from its start,
///   whatever P. So the difference product is cut along B into [`batch_chunks`] of at most 64
///   columns, and holds for states of 2M + 1 ≤ 64 columns (M ≤ 31).
///
/// GPU backends reduce in trees of their own and promise nothing of the kind.
fn kernel_stable_pair_count(most: usize) -> usize {
    most.max(1).next_multiple_of(128).max(384)
}

/// The chunks C the difference product is cut into along a batch of `b`: one on ndarray
/// (whose sums do not depend on the product's shape), else chunks of at most 64 transitions
/// (see [`kernel_stable_pair_count`]).
fn batch_chunks(b: usize, device: &Device) -> usize {
    if sums_in_index_order(device) {
        1
    } else {
        b.div_ceil(64).max(1)
    }
}

/// Whether `device` is ndarray's, which sums and multiplies along P in index order, with blocks
/// of a fixed length whatever the product's shape: weight-0 pairs appended anywhere past a
/// group's own then change no bit.
fn sums_in_index_order(device: &Device) -> bool {
    *device == ndarray_device()
}

/// Which form the same-action pairs take.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PairForm {
    /// Listed or masks, per group, by [`MAX_LISTED_FRACTION`] and [`MAX_DIFFERENCE_ENTRIES`].
    #[default]
    Auto,
    /// Listed whatever their number (for tests and measurements).
    Listed,
    /// Masks whatever their number (for tests and measurements).
    Masks,
}

/// A pair set of every group's batch as a dense mask, `1 / count` on the selected ordered
/// pairs of group g's batch, broadcasting over the group's K members.
#[derive(Debug, Clone)]
pub struct PairMask {
    /// `[G, 1, B, B]` weights.
    pub weights: Tensor<4>,
    /// `[G, 1, B, 1]`: each row's sum of the weights.
    pub row_sums: Tensor<4>,
}

impl PairMask {
    /// Every member's mean of `x` `[G, K, B, B]` over its group's pairs, `[G, K, 1, 1]`; 0 for
    /// a batch without such pairs.
    ///
    /// One sum over the flattened pairs (forward and backward 25 % faster on ndarray than
    /// summing the two dimensions in turn). A dot product by batched matmul instead, `[1, B²]
    /// · [B², 1]`, was 25 % slower per step: matrixmultiply packs both vectors.
    pub fn mean(&self, x: Tensor<4>) -> Tensor<4> {
        let [g, k, b, _] = x.dims();
        (x * self.weights.clone()).reshape([g, k, 1, b * b]).sum_dim(3)
    }
}

/// The unordered same-action pairs {i, j}, i < j, of the groups in the listed form, P per
/// group (padded with pairs of weight 0; all weights 0 for a group in the mask form).
///
/// The three priors are symmetric in i and j, and so are their pair sets, so their mean over
/// the ordered pairs (i ≠ j) of Eq. 1 equals the mean over these unordered ones.
#[derive(Debug, Clone)]
pub struct ListedPairs {
    /// `[G, 1, C, P, B / C]`, row p = e_i − e_j for pair p = {i, j}, its B columns cut into C
    /// chunks (C = 1 on ndarray; see [`batch_chunks`]): [`Self::differences`] is every
    /// x_i − x_j in one matmul, and its gradient is one more (cheaper than a gather by index:
    /// model/PERFORMANCE.md, "Why ops are fused").
    pub difference: Tensor<5>,
    /// `[G, 1, 3, P]`: the weights of the three means, per pair: `1 / count` for every pair
    /// (proportionality, row 0; repeatability, row 2), and `1 / other_reward_count` for the
    /// pairs with r_i ≠ r_j, 0 for the others (causality, row 1).
    pub weights: Tensor<4>,
}

impl ListedPairs {
    /// Every pair's row difference x_i − x_j of every member's `x` `[G, K, B, D]`, `[G, K, P, D]`
    /// (exact: each is one subtraction, whatever the chunks).
    pub fn differences(&self, x: Tensor<4>) -> Tensor<4> {
        let [g, k, b, d] = x.dims();
        let [_, _, c, p, chunk] = self.difference.dims();
        let x = match c * chunk - b {
            0 => x,
            missing => Tensor::cat(vec![x.clone(), Tensor::zeros([g, k, missing, d], &x.device())], 2),
        };
        let per_chunk = self.difference.clone().matmul(x.reshape([g, k, c, chunk, d])); // [G, K, C, P, D]
        match c {
            1 => per_chunk.reshape([g, k, p, d]),
            _ => per_chunk.sum_dim(2).reshape([g, k, p, d]),
        }
    }

    /// Every member's means of the three pair quantities `x` `[G, K, 3, P]` (rows in the
    /// order of [`Self::weights`]), `[G, K, 1, 3]`: one product and one sum along the pairs.
    ///
    /// The pairs are the last, contiguous dimension: ndarray sums such a run in eight lanes
    /// (a sum along another dimension is a loop over its entries, an array operation each);
    /// P is padded so that appending weight-0 pairs leaves every bit of the result as it is
    /// ([`padded_pair_count`]).
    pub fn means(&self, x: Tensor<4>) -> Tensor<4> {
        let [g, k, _, _] = x.dims();
        (x * self.weights.clone()).sum_dim(3).reshape([g, k, 1, 3])
    }
}

/// The same-action masks of the groups in the mask form (all zero for a group in the
/// listed form).
#[derive(Debug, Clone)]
pub struct ActionMasks {
    /// a_i = a_j, i ≠ j: proportionality and repeatability.
    pub same_action: PairMask,
    /// a_i = a_j and r_i ≠ r_j: causality.
    pub other_reward: PairMask,
}

/// The pair sets of the priors for every group of a batch.
#[derive(Debug, Clone)]
pub struct PairSets {
    /// The groups whose same-action pairs are listed; `None` if there are none.
    pub listed: Option<ListedPairs>,
    /// The groups whose same-action pairs are masks; `None` if there are none.
    pub masks: Option<ActionMasks>,
    /// Same episode, i ≠ j: task consistency.
    pub same_episode: PairMask,
    /// Different episodes: task separation.
    pub other_episode: PairMask,
}

/// What one group's batch contributes to the pair sets: a_t, r_{t+1} and the episode of each
/// of its B transitions.
#[derive(Debug, Clone, Default)]
pub struct PairColumns {
    /// a_t.
    pub actions: Vec<i64>,
    /// r_{t+1}.
    pub rewards: Vec<f32>,
    /// The episode ids.
    pub episodes: Vec<i64>,
}

impl PairSets {
    /// The pair sets of every group's batch (all of B transitions), the same-action pairs in
    /// `form`.
    pub fn new(groups: &[PairColumns], form: PairForm, device: &Device) -> Self {
        let b = groups.first().map_or(0, |c| c.actions.len());
        assert!(
            groups.iter().all(|c| c.actions.len() == b && c.rewards.len() == b && c.episodes.len() == b),
            "every group's batch has B transitions in every column"
        );
        let pairs: Vec<Vec<(usize, usize, bool)>> =
            groups.iter().map(|c| same_action_pairs(&c.actions, &c.rewards)).collect();
        let listed: Vec<bool> = pairs.iter().map(|p| is_listed(p.len(), b, form)).collect();
        let [same_episode, other_episode] = episode_masks(groups, b, device);
        let masks = listed.contains(&false).then(|| {
            let of = |g: usize| if listed[g] { &[][..] } else { pairs[g].as_slice() };
            action_masks(groups.len(), b, of, device)
        });
        let listed = listed.contains(&true).then(|| {
            let of = |g: usize| if listed[g] { pairs[g].as_slice() } else { &[][..] };
            listed_pairs(groups.len(), b, of, device)
        });
        Self { listed, masks, same_episode, other_episode }
    }
}

/// Whether a group's `p` same-action pairs in a batch of `b` are listed under `form`.
fn is_listed(p: usize, b: usize, form: PairForm) -> bool {
    let all = b * b.saturating_sub(1) / 2;
    match form {
        PairForm::Listed => b > 0,
        PairForm::Masks => false,
        PairForm::Auto => b > 0 && p as f64 <= MAX_LISTED_FRACTION * all as f64 && p * b <= MAX_DIFFERENCE_ENTRIES,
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

/// `1 / count` on the non-zero entries of `values` (nothing for an empty set).
fn normalise(values: &mut [f32]) {
    let count = values.iter().filter(|&&v| v != 0.0).count();
    if count > 0 {
        let w = 1.0 / count as f32;
        values.iter_mut().for_each(|v| *v *= w);
    }
}

/// The `[G, 1, B, B]` masks of row-major `[B, B]` indicators, one per group, normalised each.
fn stacked_mask(mut values: Vec<f32>, g: usize, b: usize, device: &Device) -> PairMask {
    values.chunks_mut((b * b).max(1)).for_each(normalise);
    let row_sums: Vec<f32> = values.chunks(b.max(1)).map(|row| row.iter().sum()).collect();
    PairMask {
        weights: Tensor::from_data(TensorData::new(values, [g, 1, b, b]), device),
        row_sums: Tensor::from_data(TensorData::new(row_sums, [g, 1, b, 1]), device),
    }
}

/// Same episode (i ≠ j) and other episode, for every group.
fn episode_masks(groups: &[PairColumns], b: usize, device: &Device) -> [PairMask; 2] {
    let (mut same, mut other) = (vec![0.0f32; groups.len() * b * b], vec![0.0f32; groups.len() * b * b]);
    for (g, columns) in groups.iter().enumerate() {
        let episodes = &columns.episodes;
        for i in 0..b {
            for j in 0..b {
                let at = g * b * b + i * b + j;
                if episodes[i] != episodes[j] {
                    other[at] = 1.0;
                } else if i != j {
                    same[at] = 1.0;
                }
            }
        }
    }
    [stacked_mask(same, groups.len(), b, device), stacked_mask(other, groups.len(), b, device)]
}

/// Masks over both orders (i, j) and (j, i) of each group's pairs `pairs_of(g)`.
fn action_masks<'a>(
    g: usize,
    b: usize,
    pairs_of: impl Fn(usize) -> &'a [(usize, usize, bool)],
    device: &Device,
) -> ActionMasks {
    let (mut same, mut other) = (vec![0.0f32; g * b * b], vec![0.0f32; g * b * b]);
    for group in 0..g {
        for &(i, j, other_reward) in pairs_of(group) {
            for at in [group * b * b + i * b + j, group * b * b + j * b + i] {
                same[at] = 1.0;
                if other_reward {
                    other[at] = 1.0;
                }
            }
        }
    }
    ActionMasks { same_action: stacked_mask(same, g, b, device), other_reward: stacked_mask(other, g, b, device) }
}

/// Each group's pairs `pairs_of(g)` listed, padded to a common P ([`padded_pair_count`]) with
/// pairs (0, 0) of weight 0.
fn listed_pairs<'a>(
    g: usize,
    b: usize,
    pairs_of: impl Fn(usize) -> &'a [(usize, usize, bool)],
    device: &Device,
) -> ListedPairs {
    let most = (0..g).map(|group| pairs_of(group).len()).max().unwrap_or(0);
    let p = padded_pair_count(most, device);
    let c = batch_chunks(b, device);
    let chunk = b.div_ceil(c).max(1);
    let (mut difference, mut same, mut other) =
        (vec![0.0f32; g * c * p * chunk], vec![0.0f32; g * p], vec![0.0f32; g * p]);
    for group in 0..g {
        let pairs = pairs_of(group);
        for (q, &(i, j, other_reward)) in pairs.iter().enumerate() {
            let at = |t: usize| ((group * c + t / chunk) * p + q) * chunk + t % chunk;
            difference[at(i)] += 1.0;
            difference[at(j)] -= 1.0;
            same[group * p + q] = 1.0;
            other[group * p + q] = if other_reward { 1.0 } else { 0.0 };
        }
        normalise(&mut same[group * p..(group + 1) * p]);
        normalise(&mut other[group * p..(group + 1) * p]);
    }
    let rows = |group: usize| [&same, &other, &same].map(|w| &w[group * p..(group + 1) * p]);
    let weights: Vec<f32> = (0..g).flat_map(rows).flatten().copied().collect();
    ListedPairs {
        difference: Tensor::from_data(TensorData::new(difference, [g, 1, c, p, chunk]), device),
        weights: Tensor::from_data(TensorData::new(weights, [g, 1, 3, p]), device),
    }
}

#[cfg(test)]
mod tests {
    use super::{batch_chunks, kernel_stable_pair_count, padded_pair_count};
    use crate::device::ndarray_device;

    #[test]
    fn pair_lists_pad_to_multiples_of_8_on_ndarray_and_to_kernel_stable_lengths_elsewhere() {
        assert_eq!(batch_chunks(100, &ndarray_device()), 1);
        #[cfg(feature = "flex")]
        {
            let flex = crate::Backend::Flex.device().unwrap();
            assert_eq!([1, 64, 65, 100, 129].map(|b| batch_chunks(b, &flex)), [1, 1, 2, 2, 3]);
        }
        let device = ndarray_device().autodiff();
        let on_ndarray = [0, 1, 8, 9, 495, 513].map(|p| padded_pair_count(p, &device));
        assert_eq!(on_ndarray, [8, 8, 8, 16, 496, 520]);
        let stable = [0, 1, 256, 384, 385, 512, 513, 1025].map(kernel_stable_pair_count);
        assert_eq!(stable, [384, 384, 384, 384, 512, 512, 640, 1152]);
    }
}
