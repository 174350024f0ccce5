//! Exact k-nearest prototypes of many states at once, and their kNN-TD weights.
//!
//! The neighbours are searched among the prototypes (dozens to a few hundred), not among the
//! stored states, so one blocked distance matrix ‖x‖² + ‖p‖² − 2 x·pᵀ (a matmul) is exact and
//! cheaper than building a tree, for any state dimension from 1 to 768.

use ndarray::{s, Array1, Array2, ArrayView2, Axis};

/// The `k` nearest prototypes of each query and their normalised weights p ∝ 1/(1 + d²).
#[derive(Debug, Clone, PartialEq)]
pub struct Neighbors {
    pub k: usize,
    /// Row-major [n, k]: prototype indices, nearest first.
    pub index: Vec<u32>,
    /// Row-major [n, k]: weights, summing to 1 per query.
    pub weight: Vec<f32>,
}

impl Neighbors {
    pub fn len(&self) -> usize {
        self.index.len() / self.k.max(1)
    }

    pub fn is_empty(&self) -> bool {
        self.index.is_empty()
    }

    /// Indices and weights of query `i`.
    pub fn of(&self, i: usize) -> (&[u32], &[f32]) {
        let range = i * self.k..(i + 1) * self.k;
        (&self.index[range.clone()], &self.weight[range])
    }
}

/// Squared distances from every query to every prototype, [n, p], in blocks of rows.
pub fn squared_distances(queries: ArrayView2<f32>, prototypes: ArrayView2<f32>) -> Array2<f32> {
    let q_sq: Array1<f32> = queries.map_axis(Axis(1), |r| r.dot(&r));
    let p_sq: Array1<f32> = prototypes.map_axis(Axis(1), |r| r.dot(&r));
    let mut out = Array2::zeros((queries.nrows(), prototypes.nrows()));
    const BLOCK: usize = 2048;
    for start in (0..queries.nrows()).step_by(BLOCK) {
        let end = (start + BLOCK).min(queries.nrows());
        let mut block = out.slice_mut(s![start..end, ..]);
        block.assign(&queries.slice(s![start..end, ..]).dot(&prototypes.t()));
        for (r, mut row) in block.rows_mut().into_iter().enumerate() {
            let qq = q_sq[start + r];
            for (d, pp) in row.iter_mut().zip(&p_sq) {
                // The expansion can dip below zero by rounding; a distance cannot.
                *d = (qq + pp - 2.0 * *d).max(0.0);
            }
        }
    }
    out
}

/// The `k` nearest prototypes of each query (k is capped at the number of prototypes), with
/// distances divided by `scale` before weighting.
pub fn k_nearest(queries: ArrayView2<f32>, prototypes: ArrayView2<f32>, k: usize, scale: f32) -> Neighbors {
    let k = k.min(prototypes.nrows()).max(1);
    let d2 = squared_distances(queries, prototypes);
    let inv_scale_sq = 1.0 / (scale * scale);
    let mut index = Vec::with_capacity(queries.nrows() * k);
    let mut weight = Vec::with_capacity(queries.nrows() * k);
    let mut order: Vec<u32> = Vec::with_capacity(prototypes.nrows());
    for row in d2.rows() {
        order.clear();
        order.extend(0..prototypes.nrows() as u32);
        let by_distance = |a: &u32, b: &u32| row[*a as usize].total_cmp(&row[*b as usize]).then(a.cmp(b));
        if k < order.len() {
            order.select_nth_unstable_by(k - 1, by_distance);
        }
        order.truncate(k);
        order.sort_unstable_by(by_distance);
        let raw: Vec<f32> = order.iter().map(|&j| 1.0 / (1.0 + row[j as usize] * inv_scale_sq)).collect();
        let total: f32 = raw.iter().sum();
        index.extend_from_slice(&order);
        weight.extend(raw.iter().map(|w| w / total));
    }
    Neighbors { k, index, weight }
}

/// Median distance from a query to its nearest prototype (1 if that is 0): the unit in which
/// kNN-TD measures distances, so that 1/(1 + d²) is local whatever the encoder's scale.
pub fn median_nearest_distance(queries: ArrayView2<f32>, prototypes: ArrayView2<f32>) -> f32 {
    let d2 = squared_distances(queries, prototypes);
    let mut nearest: Vec<f32> =
        d2.rows().into_iter().map(|r| r.iter().copied().fold(f32::INFINITY, f32::min)).collect();
    if nearest.is_empty() {
        return 1.0;
    }
    let mid = nearest.len() / 2;
    let (_, median, _) = nearest.select_nth_unstable_by(mid, f32::total_cmp);
    let median = median.sqrt();
    if median > 0.0 && median.is_finite() {
        median
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::ChaCha8Rng;
    use rand::{RngExt, SeedableRng};

    fn random(n: usize, m: usize, rng: &mut ChaCha8Rng) -> Array2<f32> {
        Array2::from_shape_fn((n, m), |_| rng.random::<f32>() * 4.0 - 2.0)
    }

    #[test]
    fn k_nearest_agrees_with_brute_force() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for m in [1, 2, 20, 768] {
            let queries = random(200, m, &mut rng);
            let protos = random(57, m, &mut rng);
            let nn = k_nearest(queries.view(), protos.view(), 10, 1.0);
            for (i, q) in queries.rows().into_iter().enumerate() {
                let mut brute: Vec<(f64, usize)> = protos
                    .rows()
                    .into_iter()
                    .enumerate()
                    .map(|(j, p)| (q.iter().zip(p).map(|(a, b)| ((a - b) as f64).powi(2)).sum(), j))
                    .collect();
                brute.sort_by(|a, b| a.0.total_cmp(&b.0));
                let (idx, w) = nn.of(i);
                let expected: Vec<u32> = brute[..10].iter().map(|&(_, j)| j as u32).collect();
                assert_eq!(idx, &expected[..], "m = {m}, query {i}");
                // Weights follow 1/(1 + d²), normalised.
                let raw: Vec<f64> = brute[..10].iter().map(|&(d2, _)| 1.0 / (1.0 + d2)).collect();
                let total: f64 = raw.iter().sum();
                for (got, want) in w.iter().zip(&raw) {
                    assert!((*got as f64 - want / total).abs() < 1e-4, "m = {m}: {got} vs {}", want / total);
                }
                assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-5);
            }
        }
    }

    #[test]
    fn scale_divides_distances() {
        let queries = ndarray::array![[0.0f32, 0.0]];
        let protos = ndarray::array![[1.0f32, 0.0], [0.0, 2.0]];
        let nn = k_nearest(queries.view(), protos.view(), 2, 2.0);
        // d/scale = 0.5 and 1: raw weights 1/1.25 and 1/2.
        let (w0, w1) = (0.8f32 / 1.3, 0.5f32 / 1.3);
        assert_eq!(nn.of(0).0, &[0, 1]);
        assert!((nn.of(0).1[0] - w0).abs() < 1e-6 && (nn.of(0).1[1] - w1).abs() < 1e-6);
    }
}
