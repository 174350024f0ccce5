//! Prototype states on which kNN-TD keeps its Q-values.
//!
//! The original kNN-TD puts prototypes on a grid over the state space. A grid is the right
//! choice for a low-dimensional state (2-D positions, MT-LRP and LRP states): a few dozen cells
//! cover it, and each cell's Q-values average many samples. A grid in 20 or 768 dimensions is
//! out of the question, so there the prototypes are a seeded random sample of the stored
//! states, which lie where the data are.

use ndarray::{Array2, ArrayView2, Axis};
use rand::rngs::ChaCha8Rng;
use rand::seq::index::sample;
use rand::SeedableRng;

/// The largest state dimension `Auto` puts on a grid.
pub const MAX_GRID_DIM: usize = 3;

/// A `size`^M grid spanning the per-dimension range of `states` (cell centres).
pub fn grid(states: ArrayView2<f32>, size: usize) -> Array2<f32> {
    let m = states.ncols();
    let lo: Vec<f32> = states.axis_iter(Axis(1)).map(|c| c.iter().copied().fold(f32::INFINITY, f32::min)).collect();
    let hi: Vec<f32> = states.axis_iter(Axis(1)).map(|c| c.iter().copied().fold(f32::NEG_INFINITY, f32::max)).collect();
    let n = size.pow(m as u32);
    Array2::from_shape_fn((n, m), |(i, d)| {
        let cell = (i / size.pow(d as u32)) % size;
        lo[d] + (hi[d] - lo[d]) * (cell as f32 + 0.5) / size as f32
    })
}

/// `n` distinct rows of `states` (all of them if there are fewer), chosen with `seed`.
pub fn sample_rows(states: ArrayView2<f32>, n: usize, seed: u64) -> Array2<f32> {
    let n = n.min(states.nrows());
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut rows = sample(&mut rng, states.nrows(), n).into_vec();
    rows.sort_unstable();
    states.select(Axis(0), &rows)
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::array;

    #[test]
    fn grid_covers_the_range_with_cell_centres() {
        let states = array![[0.0f32, 10.0], [4.0, 20.0]];
        let g = grid(states.view(), 2);
        assert_eq!(g, array![[1.0, 12.5], [3.0, 12.5], [1.0, 17.5], [3.0, 17.5]]);
    }

    #[test]
    fn sample_is_distinct_rows_and_seeded() {
        let states = Array2::from_shape_fn((100, 3), |(i, d)| (i * 3 + d) as f32);
        let a = sample_rows(states.view(), 10, 4);
        assert_eq!(a, sample_rows(states.view(), 10, 4));
        let mut firsts: Vec<i64> = a.column(0).iter().map(|&v| v as i64).collect();
        firsts.dedup();
        assert_eq!(firsts.len(), 10);
    }
}
