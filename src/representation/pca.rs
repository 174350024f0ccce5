//! PCA on raw observations (the paper's PCA-20 baseline), by a symmetric eigendecomposition of
//! the covariance matrix with faer.

use faer::{Mat, Side};
use ndarray::{Array1, Array2, ArrayView2, Axis};
use serde::{Deserialize, Serialize};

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
    /// Fits `m` components to the rows of `x` (at most the input width).
    pub fn fit(x: ArrayView2<f32>, m: usize) -> Pca {
        let (n, d) = x.dim();
        let m = m.min(d);
        let mean = x.mean_axis(Axis(0)).unwrap_or_else(|| Array1::zeros(d));
        let centred = Mat::<f64>::from_fn(n, d, |i, j| (x[[i, j]] - mean[j]) as f64);
        let cov = centred.transpose() * &centred * (1.0 / (n.max(2) - 1) as f64);
        let evd = cov.self_adjoint_eigen(Side::Lower).expect("the covariance matrix is symmetric and finite");
        let values = evd.S().column_vector();
        let vectors = evd.U();
        let total: f64 = (0..d).map(|i| values[i].max(0.0)).sum();
        // faer sorts eigenvalues in increasing order: take the last m, largest first.
        let order: Vec<usize> = (0..m).map(|k| d - 1 - k).collect();
        let components = Array2::from_shape_fn((m, d), |(k, j)| vectors[(j, order[k])] as f32);
        let variances: Array1<f64> = order.iter().map(|&i| values[i].max(0.0)).collect();
        let ratio = variances.mapv(|v| if total > 0.0 { v / total } else { 0.0 });
        Pca { mean, components, variances, explained_variance_ratio: ratio }
    }

    /// Projects rows of `x` onto the components.
    pub fn transform(&self, x: ArrayView2<f32>) -> Array2<f32> {
        (&x - &self.mean.view().insert_axis(Axis(0))).dot(&self.components.t())
    }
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
        let pca = Pca::fit(x.view(), 5);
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
}
