//! Training data as borrowed slices, and the minibatches drawn from it.

use burn::tensor::{Device, Tensor, TensorData};

use crate::normalization::NormStats;
use crate::pairs::PairMasks;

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

/// One minibatch on the device.
#[derive(Debug, Clone)]
pub struct Batch {
    /// `[2B, N]` normalised inputs: rows 0..B are o_t, rows B..2B the matching o_{t+1}, so
    /// that both go through the encoder in one pass.
    pub inputs: Tensor<2>,
    /// The pair masks of the B transitions.
    pub masks: PairMasks,
}

impl Batch {
    /// Transitions `indices` of `data`, normalised with `stats` while they are copied.
    pub fn gather(data: &Transitions, indices: &[usize], stats: &NormStats, device: &Device) -> Self {
        let (b, n) = (indices.len(), data.n_inputs);
        // Appended row by row rather than written into a zeroed buffer: the batch is 2B·N
        // values (600 kB at B = 100), and zeroing it first is a pass over memory of its own.
        let mut inputs = Vec::with_capacity(2 * b * n);
        let now = indices.iter().map(|&i| data.rows[i]);
        for r in now.clone().chain(now.map(|r| r + 1)) {
            stats.extend_normalized(&data.observations[r * n..(r + 1) * n], &mut inputs);
        }
        let pick = |col: &[i64]| indices.iter().map(|&i| col[i]).collect::<Vec<_>>();
        let rewards: Vec<f32> = indices.iter().map(|&i| data.rewards[i]).collect();
        let masks = PairMasks::new(&pick(data.actions), &rewards, &pick(data.episodes), device);
        let inputs = Tensor::from_data(TensorData::new(inputs, [2 * b, n]), device);
        Self { inputs, masks }
    }

    /// B, the number of transitions.
    pub fn len(&self) -> usize {
        self.inputs.dims()[0] / 2
    }

    /// Whether the batch is empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}
