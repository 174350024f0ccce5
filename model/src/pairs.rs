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

use burn::tensor::{Device, Int, Tensor, TensorData};

use crate::device::ndarray_device;

/// A group's same-action pairs are listed while at most this fraction of the batch's
/// unordered pairs share an action; beyond it the `[B, B]` masks are cheaper. Chosen by
/// measurement on ndarray: see model/PERFORMANCE.md, "Listed pairs vs masks" (the break-even
/// points, and how many pairs share an action in random and in greedy data; flex, which selects
/// the listed rows, breaks even later). One value for every population: a group's form must
/// follow from its own batch alone.
pub const MAX_LISTED_FRACTION: f64 = 0.15;

/// A group's pairs are listed only while its difference matrix (P · B entries) stays this
/// small (16 MB of f32). flex, which selects the rows instead, keeps the same bound, so that
/// a batch's form does not depend on whether the backend builds the matrix.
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
///
/// The row differences themselves are two selects on flex ([`selects_rows`]), exact, and their
/// gradient adds into each row in pair order, the padding's zeros last. GPU backends reduce in
/// trees of their own and promise nothing of the kind.
fn kernel_stable_pair_count(most: usize) -> usize {
    most.max(1).next_multiple_of(128).max(384)
}

/// Whether `device` is ndarray's, which sums and multiplies along P in index order, with blocks
/// of a fixed length whatever the product's shape: weight-0 pairs appended anywhere past a
/// group's own then change no bit.
fn sums_in_index_order(device: &Device) -> bool {
    *device == ndarray_device()
}

/// Whether [`ListedPairs::differences`] takes the pairs' rows by index on `device` rather than
/// by a product with the `[P, B]` difference matrix: on flex, where two selects and their
/// gradient took 0.3 × the product's time (model/PERFORMANCE.md, "Listed pairs by index on
/// flex"). ndarray's selects cost four times its product, and a GPU's sums into rows by index
/// need not add in a fixed order.
fn selects_rows(device: &Device) -> bool {
    #[cfg(feature = "flex")]
    if let Ok(flex) = crate::Backend::Flex.device() {
        return *device == flex;
    }
    let _ = device;
    false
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
    /// How [`Self::differences`] takes each pair's rows.
    rows: PairRows,
    /// `[G, 1, 3, P]`: the weights of the three means, per pair: `1 / count` for every pair
    /// (proportionality, row 0; repeatability, row 2), and `1 / other_reward_count` for the
    /// pairs with r_i ≠ r_j, 0 for the others (causality, row 1).
    pub weights: Tensor<4>,
}

/// A listed pair set's rows, in the form that is cheaper on its backend ([`selects_rows`]).
#[derive(Debug, Clone)]
enum PairRows {
    /// `[G, 1, P, B]`, row p = e_i − e_j for pair p = {i, j}: every x_i − x_j in one matmul,
    /// and its gradient in one more (on ndarray cheaper than a select by index:
    /// model/PERFORMANCE.md, "Why ops are fused").
    Difference(Box<Tensor<4>>),
    /// The i and the j of every group's P pairs, group by group (`[G·P]` each).
    Indices { first: Vec<usize>, second: Vec<usize> },
}

impl ListedPairs {
    /// Every pair's row difference x_i − x_j of every member's `x` `[G, K, B, D]`, `[G, K, P, D]`
    /// (exact: each is one subtraction, in either form).
    pub fn differences(&self, x: Tensor<4>) -> Tensor<4> {
        let [g, k, b, d] = x.dims();
        match &self.rows {
            PairRows::Difference(difference) => difference.as_ref().clone().matmul(x),
            PairRows::Indices { first, second } => {
                let p = first.len() / g.max(1);
                // Row i of member (g, k) is row (g·K + k)·B + i of the flattened x.
                let rows_of = |pairs: &[usize]| -> Tensor<1, Int> {
                    let at = (0..g * k * p).map(|n| ((n / p) * b + pairs[(n / (k * p)) * p + n % p]) as i64);
                    Tensor::from_data(TensorData::new(at.collect::<Vec<_>>(), [g * k * p]), &x.device())
                };
                let flat = x.clone().reshape([g * k * b, d]);
                let difference = flat.clone().select(0, rows_of(first)) - flat.select(0, rows_of(second));
                difference.reshape([g, k, p, d])
            }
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
    let (mut first, mut second) = (vec![0usize; g * p], vec![0usize; g * p]);
    let (mut same, mut other) = (vec![0.0f32; g * p], vec![0.0f32; g * p]);
    for group in 0..g {
        for (q, &(i, j, other_reward)) in pairs_of(group).iter().enumerate() {
            let at = group * p + q;
            (first[at], second[at]) = (i, j);
            same[at] = 1.0;
            other[at] = if other_reward { 1.0 } else { 0.0 };
        }
        normalise(&mut same[group * p..(group + 1) * p]);
        normalise(&mut other[group * p..(group + 1) * p]);
    }
    let rows = |group: usize| [&same, &other, &same].map(|w| &w[group * p..(group + 1) * p]);
    let weights: Vec<f32> = (0..g).flat_map(rows).flatten().copied().collect();
    let rows = if selects_rows(device) {
        PairRows::Indices { first, second }
    } else {
        let mut difference = vec![0.0f32; g * p * b];
        for (at, (&i, &j)) in first.iter().zip(&second).enumerate() {
            // A padding pair (0, 0) adds 1 and takes it away: its row stays 0.
            difference[at * b + i] += 1.0;
            difference[at * b + j] -= 1.0;
        }
        PairRows::Difference(Box::new(Tensor::from_data(TensorData::new(difference, [g, 1, p, b]), device)))
    };
    ListedPairs { rows, weights: Tensor::from_data(TensorData::new(weights, [g, 1, 3, p]), device) }
}

#[cfg(test)]
mod tests {
    use super::{kernel_stable_pair_count, listed_pairs, padded_pair_count, selects_rows};
    use crate::device::ndarray_device;
    use crate::values::f32_values;
    use burn::tensor::{Device, Tensor, TensorData};

    #[test]
    fn pair_lists_pad_to_multiples_of_8_on_ndarray_and_to_kernel_stable_lengths_elsewhere() {
        let device = ndarray_device().autodiff();
        assert!(!selects_rows(&device));
        let on_ndarray = [0, 1, 8, 9, 495, 513].map(|p| padded_pair_count(p, &device));
        assert_eq!(on_ndarray, [8, 8, 8, 16, 496, 520]);
        let stable = [0, 1, 256, 384, 385, 512, 513, 1025].map(kernel_stable_pair_count);
        assert_eq!(stable, [384, 384, 384, 384, 512, 512, 640, 1152]);
    }

    /// `[G, K, B, D]` of distinct values, and the row differences of two groups' pairs (one
    /// group with fewer, so that the padding shows) with their gradient against weights `c`.
    fn differences_and_gradient(device: &Device) -> (Vec<f32>, Vec<f32>, usize) {
        let (g, k, b, d) = (2, 3, 7, 2);
        let pairs: [&[(usize, usize, bool)]; 2] = [&[(0, 1, true), (2, 6, false), (3, 4, true)], &[(1, 5, false)]];
        let listed = listed_pairs(g, b, |group| pairs[group], device);
        let values: Vec<f32> = (0..g * k * b * d).map(|v| (v as f32 * 0.37).sin()).collect();
        let x = Tensor::<4>::from_data(TensorData::new(values, [g, k, b, d]), device).require_grad();
        let diff = listed.differences(x.clone());
        let [_, _, p, _] = diff.dims();
        // c depends on (member, pair, column), not on P: the same on every backend's padding.
        let c: Vec<f32> =
            (0..g * k * p * d).map(|v| 1.0 + (v / (p * d)) as f32 * 0.1 + (v % (p * d)) as f32 * 0.01).collect();
        let c = Tensor::<4>::from_data(TensorData::new(c, [g, k, p, d]), device);
        let grads = (diff.clone().square() * c).sum().backward();
        let grad = x.grad(&grads).expect("x reaches the loss");
        (f32_values(diff.without_autodiff()), f32_values(grad), p)
    }

    #[test]
    fn listed_row_differences_are_exact_and_both_forms_give_the_same_gradient() {
        let ndarray = ndarray_device().autodiff();
        let (diff, grad, p) = differences_and_gradient(&ndarray);
        assert_eq!(p, 8);
        // Group 0, member 0, pair (2, 6): x_2 − x_6, rows of D = 2 values at 2i and 2i + 1.
        let x = |v: usize| (v as f32 * 0.37).sin();
        assert_eq!(&diff[2..4], &[x(4) - x(12), x(5) - x(13)]);
        // Member (1, 2) (the last), its one pair (1, 5): the padding pairs after it are 0.
        let last = &diff[diff.len() - diff.len() / 6..];
        let base = 5 * 14;
        assert_eq!(&last[..2], &[x(base + 2) - x(base + 10), x(base + 3) - x(base + 11)]);
        assert!(last[2..].iter().all(|&v| v == 0.0));
        // ∂/∂x_2 of c (x_2 − x_6)² at member 0's pair 1, column 0 (c = 1 + 0.01 · 2): its one pair.
        let want = 2.0 * 1.02 * (x(4) - x(12));
        assert!((grad[4] - want).abs() < 1e-6, "{} vs {want}", grad[4]);
        #[cfg(feature = "flex")]
        {
            let flex = crate::Backend::Flex.device().unwrap().autodiff();
            assert!(selects_rows(&flex));
            let (flex_diff, flex_grad, flex_p) = differences_and_gradient(&flex);
            assert_eq!(flex_p, 384);
            // Every member's first three pairs (the real ones and padding) hold the same bits.
            for member in 0..6 {
                let first = |v: &[f32], p: usize| v[member * p * 2..][..6].to_vec();
                assert_eq!(first(&flex_diff, 384), first(&diff, 8), "member {member}");
            }
            let worst = flex_grad.iter().zip(&grad).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
            assert!(worst < 1e-6, "select and product gradients differ by {worst}");
        }
    }
}
