//! PCA on raw observations (the paper's PCA-20 baseline), by a symmetric eigendecomposition
//! with faer: of the d × d covariance where there are more rows than inputs, else of the n × n
//! Gram matrix of the centred rows, which has the same nonzero spectrum (wide observations).

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatRef, Par, Side};
use ndarray::{Array1, Array2, ArrayView2, Axis};
use serde::{Deserialize, Serialize};
use std::ops::Range;

/// Largest min(rows, width) that PCA decomposes: the matrix it decomposes is that side squared
/// in f64 (16 384: 2 GiB).
pub const MAX_PCA_SIDE: usize = 16_384;

/// Rows (or columns) of the centred data held in f64 at a time. A dataset of at most this many
/// rows is one block, whose sums are those of the unblocked product.
const BLOCK: usize = 8192;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Pca {
    pub mean: Array1<f32>,
    /// [M, N], orthonormal rows, by decreasing variance.
    pub components: Array2<f32>,
    /// Variance along each component.
    pub variances: Array1<f64>,
    /// Fraction of the total variance each component explains.
    pub explained_variance_ratio: Array1<f64>,
}

impl Pca {
    /// `Ok` when PCA can fit `n` rows `d` wide: when one of them is at most [`MAX_PCA_SIDE`].
    pub fn check_size(n: usize, d: usize) -> Result<(), String> {
        let side = n.min(d);
        if side <= MAX_PCA_SIDE {
            return Ok(());
        }
        Err(format!(
            "PCA of {n} rows {d} wide would decompose a {side} × {side} matrix ({} GiB); \
             it takes at most {MAX_PCA_SIDE} rows or inputs",
            side.saturating_mul(side).saturating_mul(8) >> 30
        ))
    }

    /// Fits `m` components (at most the input width and the row count) to the rows of `x`; an
    /// error where both exceed [`MAX_PCA_SIDE`].
    pub fn fit(x: ArrayView2<f32>, m: usize) -> Result<Pca, String> {
        let (n, d) = x.dim();
        Self::check_size(n, d)?;
        // Centred in f64, so that centred rows span exactly what they should (n − 1 directions
        // at most): f32 rounding would give the null directions variances to pick up.
        let mut mean = Array1::<f64>::zeros(d);
        for row in x.rows() {
            mean.zip_mut_with(&row, |m, &v| *m += v as f64);
        }
        mean /= n.max(1) as f64;
        let scale = 1.0 / (n.max(2) - 1) as f64;
        let centred = |rows: Range<usize>, cols: Range<usize>| {
            Mat::<f64>::from_fn(rows.len(), cols.len(), |i, j| {
                x[[rows.start + i, cols.start + j]] as f64 - mean[cols.start + j]
            })
        };
        let (values, components) = if d <= n {
            let mut cov = Mat::<f64>::zeros(d, d);
            for start in (0..n).step_by(BLOCK) {
                let block = centred(start..(start + BLOCK).min(n), 0..d);
                // In place: the sum and one block are all the f64 memory besides the
                // decomposition's.
                matmul(cov.as_mut(), Accum::Add, block.transpose(), &block, scale, Par::Seq);
            }
            let evd = cov.self_adjoint_eigen(Side::Lower).map_err(|e| format!("{e:?}"))?;
            let values: Vec<f64> = (0..d).map(|i| evd.S().column_vector()[i]).collect();
            // faer sorts eigenvalues in increasing order: take the last m, largest first.
            let m = m.min(d);
            let components = Array2::from_shape_fn((m, d), |(k, j)| evd.U()[(j, d - 1 - k)] as f32);
            (values, components)
        } else {
            let mut gram = Mat::<f64>::zeros(n, n);
            for start in (0..d).step_by(BLOCK) {
                let block = centred(0..n, start..(start + BLOCK).min(d));
                matmul(gram.as_mut(), Accum::Add, &block, block.transpose(), scale, Par::Seq);
            }
            let evd = gram.self_adjoint_eigen(Side::Lower).map_err(|e| format!("{e:?}"))?;
            let values: Vec<f64> = (0..n).map(|i| evd.S().column_vector()[i]).collect();
            let components = gram_components(&centred, (n, d), evd.U(), &values, m.min(d), scale);
            (values, components)
        };
        let total: f64 = values.iter().map(|v| v.max(0.0)).sum();
        let variance = |k: usize| values.len().checked_sub(k + 1).map_or(0.0, |i| values[i].max(0.0));
        let variances: Array1<f64> = (0..components.nrows()).map(variance).collect();
        let ratio = variances.mapv(|v| if total > 0.0 { v / total } else { 0.0 });
        Ok(Pca { mean: mean.mapv(|v| v as f32), components, variances, explained_variance_ratio: ratio })
    }

    /// Projects rows of `x` onto the components.
    pub fn transform(&self, x: ArrayView2<f32>) -> Array2<f32> {
        (&x - &self.mean.view().insert_axis(Axis(0))).dot(&self.components.t())
    }
}

/// The `m` leading components from the eigenvectors `u` (by increasing `values`) of the Gram
/// matrix of the n centred rows: component k is Xᵀu_k / √(λ_k (n − 1)), the unit vector u_k
/// maps to. Directions of no variance (rounding's eigenvalues, and those past the n − 1 that
/// centred rows span) are left zero.
/// `centred(rows, cols)` is that block of the centred data, n × d.
fn gram_components(
    centred: &dyn Fn(Range<usize>, Range<usize>) -> Mat<f64>,
    (n, d): (usize, usize),
    u: MatRef<f64>,
    values: &[f64],
    m: usize,
    scale: f64,
) -> Array2<f32> {
    let largest = values.last().copied().unwrap_or(0.0);
    let kept = (0..m.min(n)).take_while(|&k| values[n - 1 - k] > largest * n as f64 * 1e3 * f64::EPSILON).count();
    let top = Mat::<f64>::from_fn(n, kept, |i, k| u[(i, n - 1 - k)]);
    let mut components = Array2::<f32>::zeros((m, d));
    for start in (0..d).step_by(BLOCK) {
        let end = (start + BLOCK).min(d);
        let projected = centred(0..n, start..end).transpose() * top.as_ref();
        for k in 0..kept {
            let norm = (values[n - 1 - k] / scale).sqrt();
            for j in start..end {
                components[[k, j]] = (projected[(j - start, k)] / norm) as f32;
            }
        }
    }
    components
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::ChaCha8Rng;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn components_are_orthonormal_and_variances_sorted() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        // Anisotropic data: column j has scale (j + 1).
        let x = Array2::from_shape_fn((500, 12), |(_, j)| (rng.random::<f32>() - 0.5) * (j + 1) as f32);
        let pca = Pca::fit(x.view(), 5).unwrap();
        let gram = pca.components.dot(&pca.components.t());
        for ((i, j), v) in gram.indexed_iter() {
            let expected = if i == j { 1.0 } else { 0.0 };
            assert!((v - expected).abs() < 1e-5, "gram[{i},{j}] = {v}");
        }
        assert!(pca.variances.windows(2).into_iter().all(|w| w[0] >= w[1]), "{:?}", pca.variances);
        // The first component is (nearly) the widest axis, variance ≈ 12²/12 = 12.
        assert!(pca.components[[0, 11]].abs() > 0.95);
        assert!((pca.variances[0] - 12.0).abs() < 2.0, "{}", pca.variances[0]);
        // Projections have the component variances.
        let z = pca.transform(x.view());
        let var0 = z.column(0).mapv(|v| (v as f64).powi(2)).sum() / 499.0;
        assert!((var0 - pca.variances[0]).abs() < 1e-3 * pca.variances[0]);
        let total: f64 = pca.explained_variance_ratio.sum();
        assert!(total > 0.0 && total <= 1.0 + 1e-9);
    }

    /// More components asked than centred rows span: those past n − 1 are zero (not rounding
    /// noise divided by a rounding eigenvalue), the others orthonormal.
    #[test]
    fn wide_data_with_more_components_than_rows_give_zero_rows_past_the_rank() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let x = Array2::from_shape_fn((10, 30), |_| rng.random::<f32>());
        // Row 9 repeats row 8, so the centred rows span 8 directions.
        let x =
            ndarray::concatenate(Axis(0), &[x.slice(ndarray::s![..9, ..]), x.slice(ndarray::s![8..9, ..])]).unwrap();
        let pca = Pca::fit(x.view(), 20).unwrap();
        assert_eq!(pca.components.dim(), (20, 30));
        let norms: Vec<f32> = pca.components.rows().into_iter().map(|r| r.dot(&r)).collect();
        for (k, norm) in norms.iter().enumerate() {
            let expected = if k < 8 { 1.0 } else { 0.0 };
            assert!((norm - expected).abs() < 1e-5, "component {k}: squared norm {norm}");
        }
        let gram = pca.components.slice(ndarray::s![..8, ..]).dot(&pca.components.slice(ndarray::s![..8, ..]).t());
        assert!(gram.indexed_iter().all(|((i, j), v)| (v - f32::from(i == j)).abs() < 1e-5), "{gram}");
    }

    /// Wider than long: the Gram route gives the covariance route's components (up to sign)
    /// and variances.
    #[test]
    fn wide_data_go_through_the_gram_matrix_to_the_same_components() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let x = Array2::from_shape_fn((40, 60), |(_, j)| (rng.random::<f32>() - 0.5) * (1.0 + j as f32 / 10.0));
        let wide = Pca::fit(x.view(), 4).unwrap();
        // The same rows repeated make the data long (n = 120 > d = 60) with the same
        // covariance up to the factor (n − 1): compare directions and variance ratios.
        let long = ndarray::concatenate(Axis(0), &[x.view(), x.view(), x.view()]).unwrap();
        let reference = Pca::fit(long.view(), 4).unwrap();
        for k in 0..4 {
            let cos: f32 = wide.components.row(k).dot(&reference.components.row(k));
            assert!((cos.abs() - 1.0).abs() < 1e-4, "component {k}: |cos| = {}", cos.abs());
            let (a, b) = (wide.explained_variance_ratio[k], reference.explained_variance_ratio[k]);
            assert!((a - b).abs() < 1e-9, "ratio {k}: {a} vs {b}");
        }
        let gram = wide.components.dot(&wide.components.t());
        for ((i, j), v) in gram.indexed_iter() {
            assert!((v - if i == j { 1.0 } else { 0.0 }).abs() < 1e-4, "gram[{i},{j}] = {v}");
        }
    }

    #[test]
    fn data_too_large_in_both_directions_is_an_error_not_an_allocation() {
        let side = MAX_PCA_SIDE + 1;
        // A broadcast view: no memory behind it.
        let zero = ndarray::Array0::<f32>::zeros(());
        let x = zero.broadcast((side, side)).unwrap();
        let message = Pca::fit(x, 20).unwrap_err();
        assert!(message.contains(&format!("{side} rows {side} wide")), "{message}");
    }
}
