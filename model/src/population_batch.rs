//! The minibatch of a population step: one batch per group (see [`crate::population`]),
//! stacked.

use burn::tensor::{Device, Tensor, TensorData};

use crate::batch::Transitions;
use crate::normalization::NormStats;
use crate::pairs::dense_pair_weights;

/// A pair set of every group's batch: `[G, 1, B, B]`, `1 / count` on the selected pairs of
/// group g's batch, so that it broadcasts over the group's K members.
#[derive(Debug, Clone)]
pub struct StackedMask {
    /// `[G, 1, B, B]` weights.
    pub weights: Tensor<4>,
    /// `[G, 1, B, 1]`: each row's sum of the weights.
    pub row_sums: Tensor<4>,
}

impl StackedMask {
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

/// The pair sets of the priors, as dense masks (the same sets as [`crate::pairs::PairMasks`]).
#[derive(Debug, Clone)]
pub struct StackedMasks {
    /// a_i = a_j, i ≠ j: proportionality and repeatability.
    pub same_action: StackedMask,
    /// a_i = a_j and r_i ≠ r_j: causality.
    pub other_reward: StackedMask,
    /// Same episode, i ≠ j: task consistency.
    pub same_episode: StackedMask,
    /// Different episodes: task separation.
    pub other_episode: StackedMask,
}

/// One minibatch per group on the device.
#[derive(Debug, Clone)]
pub struct PopulationBatch {
    /// `[G, 2B, N]` normalised inputs: in group g, rows 0..B are o_t and rows B..2B the
    /// matching o_{t+1}.
    pub inputs: Tensor<3>,
    /// The pair sets of every group's B transitions.
    pub masks: StackedMasks,
}

/// What one group contributes to a batch: its data, the transitions to take, and the
/// normalisation of its members.
#[derive(Debug, Clone, Copy)]
pub struct GroupRows<'a> {
    /// The group's transitions.
    pub data: &'a Transitions<'a>,
    /// Which of them, B of them (the same B for every group).
    pub indices: &'a [usize],
    /// The input statistics of the group's members.
    pub stats: &'a NormStats,
}

impl PopulationBatch {
    /// Every group's transitions `indices`, normalised with the group's statistics while they
    /// are copied.
    pub fn gather(groups: &[GroupRows], device: &Device) -> Self {
        let g = groups.len();
        let b = groups.first().map_or(0, |rows| rows.indices.len());
        assert!(groups.iter().all(|rows| rows.indices.len() == b), "every group's batch has B transitions");
        let n = groups.first().map_or(0, |rows| rows.data.n_inputs);
        let mut inputs = Vec::with_capacity(g * 2 * b * n);
        let mut masks: [Vec<f32>; 4] = std::array::from_fn(|_| Vec::with_capacity(g * b * b));
        for group in groups {
            let (data, indices) = (group.data, group.indices);
            let now = indices.iter().map(|&i| data.rows[i]);
            for r in now.clone().chain(now.map(|r| r + 1)) {
                group.stats.extend_normalized(&data.observations[r * n..(r + 1) * n], &mut inputs);
            }
            let pick = |col: &[i64]| indices.iter().map(|&i| col[i]).collect::<Vec<_>>();
            let rewards: Vec<f32> = indices.iter().map(|&i| data.rewards[i]).collect();
            let sets = dense_pair_weights(&pick(data.actions), &rewards, &pick(data.episodes));
            for (all, set) in masks.iter_mut().zip(sets) {
                all.extend(set);
            }
        }
        let [same_action, other_reward, same_episode, other_episode] = masks.map(|values| {
            let row_sums: Vec<f32> = values.chunks(b.max(1)).map(|row| row.iter().sum()).collect();
            StackedMask {
                weights: Tensor::from_data(TensorData::new(values, [g, 1, b, b]), device),
                row_sums: Tensor::from_data(TensorData::new(row_sums, [g, 1, b, 1]), device),
            }
        });
        Self {
            inputs: Tensor::from_data(TensorData::new(inputs, [g, 2 * b, n]), device),
            masks: StackedMasks { same_action, other_reward, same_episode, other_episode },
        }
    }

    /// G, the number of groups.
    pub fn n_groups(&self) -> usize {
        self.inputs.dims()[0]
    }

    /// B, transitions per group.
    pub fn len(&self) -> usize {
        self.inputs.dims()[1] / 2
    }

    /// Whether the batches are empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}
