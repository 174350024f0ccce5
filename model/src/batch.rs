//! Training data as borrowed slices, and the minibatches of a population's groups drawn from
//! it.

use burn::tensor::{Device, Tensor, TensorData};

use crate::normalization::NormStats;
use crate::pairs::{PairColumns, PairForm, PairSets};

/// Transitions (o_t, a_t, r_{t+1}, o_{t+1}, episode), borrowed from the caller: the
/// observation matrix is never copied as a whole. One entry per transition in `rows`,
/// `actions`, `rewards` and `episodes`.
#[derive(Debug, Clone, Copy)]
pub struct Transitions<'a> {
    /// n_rows × n_inputs, row-major.
    pub observations: &'a [f32],
    /// N, values per observation.
    pub n_inputs: usize,
    /// Row of o_t; o_{t+1} is the next row.
    pub rows: &'a [usize],
    /// a_t.
    pub actions: &'a [i64],
    /// r_{t+1}.
    pub rewards: &'a [f32],
    /// Episode id of the transition (any integer; equal ids = same episode).
    pub episodes: &'a [i64],
}

impl Transitions<'_> {
    /// Number of transitions.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// Check that the columns agree and every o_t, o_{t+1} is inside the matrix.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.len();
        if self.n_inputs == 0 || !self.observations.len().is_multiple_of(self.n_inputs) {
            return Err(format!(
                "{} observation values are not a whole number of rows of {}",
                self.observations.len(),
                self.n_inputs
            ));
        }
        if self.actions.len() != n || self.rewards.len() != n || self.episodes.len() != n {
            return Err(format!(
                "columns differ in length: {n} rows, {} actions, {} rewards, {} episodes",
                self.actions.len(),
                self.rewards.len(),
                self.episodes.len()
            ));
        }
        let n_rows = self.observations.len() / self.n_inputs;
        if let Some(r) = self.rows.iter().find(|&&r| r + 1 >= n_rows) {
            return Err(format!("row {r} has no next observation ({n_rows} rows)"));
        }
        Ok(())
    }

    /// Every observation row the transitions use (o_t and o_{t+1}), sorted, no repeats: what
    /// the input normalisation is fitted on.
    pub fn observation_rows(&self) -> Vec<usize> {
        let mut rows: Vec<usize> = self.rows.iter().flat_map(|&r| [r, r + 1]).collect();
        rows.sort_unstable();
        rows.dedup();
        rows
    }

    /// `NormStats::fit` over [`Self::observation_rows`] of the transitions `subset`
    /// (indices into this set).
    pub fn fit_normalization(&self, subset: &[usize]) -> NormStats {
        let mut rows: Vec<usize> = subset.iter().flat_map(|&i| [self.rows[i], self.rows[i] + 1]).collect();
        rows.sort_unstable();
        rows.dedup();
        NormStats::fit(self.observations, self.n_inputs, &rows)
    }
}

/// One minibatch per group of a population (see [`crate::population`]), on the device.
#[derive(Debug, Clone)]
pub struct Batch {
    /// `[G, 2B, N]` normalised inputs: in group g, rows 0..B are o_t and rows B..2B the
    /// matching o_{t+1}, so that both go through the encoder in one pass.
    pub inputs: Tensor<3>,
    /// The pair sets of every group's B transitions.
    pub pairs: PairSets,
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

impl Batch {
    /// Every group's transitions `indices`, normalised with the group's statistics while they
    /// are copied.
    pub fn gather(groups: &[GroupRows], device: &Device) -> Self {
        Self::gather_as(groups, PairForm::Auto, device)
    }

    /// [`Self::gather`] with the same-action pairs in `form`.
    pub fn gather_as(groups: &[GroupRows], form: PairForm, device: &Device) -> Self {
        let g = groups.len();
        let b = groups.first().map_or(0, |rows| rows.indices.len());
        assert!(groups.iter().all(|rows| rows.indices.len() == b), "every group's batch has B transitions");
        let n = groups.first().map_or(0, |rows| rows.data.n_inputs);
        // Appended row by row rather than written into a zeroed buffer: the batch is 2B·N
        // values per group (600 kB at B = 100), and zeroing it first is a pass of its own.
        let mut inputs = Vec::with_capacity(g * 2 * b * n);
        let mut columns = Vec::with_capacity(g);
        for group in groups {
            let (data, indices) = (group.data, group.indices);
            let now = indices.iter().map(|&i| data.rows[i]);
            for r in now.clone().chain(now.map(|r| r + 1)) {
                group.stats.extend_normalized(&data.observations[r * n..(r + 1) * n], &mut inputs);
            }
            columns.push(PairColumns {
                actions: indices.iter().map(|&i| data.actions[i]).collect(),
                rewards: indices.iter().map(|&i| data.rewards[i]).collect(),
                episodes: indices.iter().map(|&i| data.episodes[i]).collect(),
            });
        }
        Self {
            inputs: Tensor::from_data(TensorData::new(inputs, [g, 2 * b, n]), device),
            pairs: PairSets::new(&columns, form, device),
        }
    }

    /// One group's batch: the transitions `indices` of `data`, normalised with `stats`.
    pub fn of_one(data: &Transitions, indices: &[usize], stats: &NormStats, device: &Device) -> Self {
        Self::gather(&[GroupRows { data, indices, stats }], device)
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
