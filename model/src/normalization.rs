//! Input normalisation, part of every encoder and saved in its record.
//!
//! The original LRP code subtracts the per-pixel mean and divides by ONE global standard
//! deviation (not a per-pixel one: pixels that hardly vary, such as the background, must not
//! be blown up to unit variance). The global deviation here is that of the *centred* data,
//! `sqrt(mean over rows and pixels of (x - mean_pixel)^2)`, so normalised inputs have unit
//! variance overall. Both statistics come from the training observations.
//!
//! They are stored as [`Param`]s so that they travel in the burnpack record, but with
//! `require_grad = false`: autodiff computes no gradient for them, so Adam never updates them,
//! and the L1 term (which names φ's weights explicitly) never sees them.

use burn::module::{Module, Param};
use burn::tensor::{Device, Tensor, TensorData};

use crate::values::f32_values;

/// A deviation below this is treated as "constant inputs": dividing by it would only amplify
/// rounding noise, so the normalisation then only centres.
const MIN_STD: f64 = 1e-8;

/// `x ↦ (x − mean) · (1 / std)` with a per-pixel mean `[N]` and one global std `[1]`.
#[derive(Module, Debug)]
pub struct Normalization {
    /// Per-pixel mean of the training observations, `[N]`.
    pub mean: Param<Tensor<1>>,
    /// Global standard deviation of the centred training observations, `[1]`.
    pub std: Param<Tensor<1>>,
}

/// The normalisation's statistics as plain numbers, for normalising on the CPU.
#[derive(Debug, Clone, PartialEq)]
pub struct NormStats {
    /// Per-pixel mean, length N.
    pub mean: Vec<f32>,
    /// Global standard deviation.
    pub std: f32,
}

impl NormStats {
    /// Mean 0, std 1: leaves inputs as they are.
    pub fn identity(n_inputs: usize) -> Self {
        Self { mean: vec![0.0; n_inputs], std: 1.0 }
    }

    /// Statistics of the observation rows `rows` of the row-major matrix `observations`
    /// (`n_inputs` values per row). Accumulates in f64.
    pub fn fit(observations: &[f32], n_inputs: usize, rows: &[usize]) -> Self {
        if rows.is_empty() {
            return Self::identity(n_inputs);
        }
        let row = |r: usize| &observations[r * n_inputs..(r + 1) * n_inputs];
        let mut sum = vec![0.0f64; n_inputs];
        for &r in rows {
            sum.iter_mut().zip(row(r)).for_each(|(s, &x)| *s += x as f64);
        }
        let mean: Vec<f64> = sum.iter().map(|s| s / rows.len() as f64).collect();
        let mut sq = 0.0f64;
        for &r in rows {
            sq += row(r).iter().zip(&mean).map(|(&x, m)| (x as f64 - m).powi(2)).sum::<f64>();
        }
        let std = (sq / (rows.len() * n_inputs) as f64).sqrt();
        Self { mean: mean.iter().map(|&m| m as f32).collect(), std: if std < MIN_STD { 1.0 } else { std as f32 } }
    }

    /// Normalise one row into `out` — the same arithmetic as [`Normalization::forward`].
    ///
    /// Multiplies by 1/std rather than dividing: the training loop normalises 2B rows per
    /// step here, and a product vectorises to a fraction of a division's cost
    /// (model/PERFORMANCE.md, "The gather thread").
    pub fn apply_row(&self, row: &[f32], out: &mut [f32]) {
        let inv_std = 1.0 / self.std;
        for ((o, &x), &m) in out.iter_mut().zip(row).zip(&self.mean) {
            *o = (x - m) * inv_std;
        }
    }
}

impl NormStats {
    /// Append the normalised `row` to `out` — the same arithmetic as [`Self::apply_row`].
    pub(crate) fn extend_normalized(&self, row: &[f32], out: &mut Vec<f32>) {
        let inv_std = 1.0 / self.std;
        out.extend(row.iter().zip(&self.mean).map(|(&x, &m)| (x - m) * inv_std));
    }
}

impl Normalization {
    /// A normalisation module holding `stats`.
    pub fn new(stats: &NormStats, device: &Device) -> Self {
        let n = stats.mean.len();
        let constant = |values: Vec<f32>, len: usize| {
            let tensor = Tensor::<1>::from_data(TensorData::new(values, [len]), device);
            Param::from_tensor(tensor).set_require_grad(false)
        };
        Self { mean: constant(stats.mean.clone(), n), std: constant(vec![stats.std], 1) }
    }

    /// Number of inputs N.
    pub fn n_inputs(&self) -> usize {
        self.mean.lazy_shape().dims::<1>()[0]
    }

    /// The statistics as plain numbers.
    pub fn stats(&self) -> NormStats {
        let mean = f32_values(self.mean.val());
        let std = f32_values(self.std.val())[0];
        NormStats { mean, std }
    }

    /// Normalise a batch of raw observations `[B, N]`.
    pub fn forward(&self, x: Tensor<2>) -> Tensor<2> {
        (x - self.mean.val().unsqueeze_dim(0)) * self.std.val().recip().unsqueeze_dim(0)
    }
}
