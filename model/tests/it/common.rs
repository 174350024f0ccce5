//! Plain-f64 reference implementations (loops, no tensors) the tests check Burn against.

use burn::module::Param;
use burn::nn::Linear;
use burn::tensor::{Device, Tensor, TensorData};
use mtlrp_model::{Encoder, Gated, Net, NormStats, Normalization, Transitions};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

/// Parameters of a gated network as plain numbers.
#[derive(Clone, Debug)]
pub struct Params {
    pub n: usize,
    pub t: usize,
    pub m: usize,
    /// χ_pre weight, [N][T] row-major (Burn layout).
    pub w: Vec<f64>,
    /// χ_pre bias, [T].
    pub b: Vec<f64>,
    /// G, [T][M][N] row-major.
    pub g: Vec<f64>,
}

impl Params {
    pub fn random(n: usize, t: usize, m: usize, seed: u64) -> Self {
        let mut rng = StdRng::seed_from_u64(seed);
        let mut draw =
            |k: usize, scale: f64| -> Vec<f64> { (0..k).map(|_| (rng.random::<f64>() * 2.0 - 1.0) * scale).collect() };
        Self { n, t, m, w: draw(n * t, 0.8), b: draw(t, 0.3), g: draw(t * m * n, 0.5) }
    }

    pub fn gated(&self, device: &Device) -> Gated {
        let f = |v: &[f64]| v.iter().map(|&x| x as f32).collect::<Vec<f32>>();
        let (n, t, m) = (self.n, self.t, self.m);
        Gated {
            gate: Linear {
                weight: Param::from_data(TensorData::new(f(&self.w), [n, t]), device),
                bias: Some(Param::from_data(TensorData::new(f(&self.b), [t]), device)),
            },
            g: Param::from_data(TensorData::new(f(&self.g), [t, m, n]), device),
            phi_pre: Vec::new(),
        }
    }

    pub fn encoder(&self, device: &Device) -> Encoder {
        Encoder {
            normalization: Normalization::new(&NormStats::identity(self.n), device),
            net: Net::Gated(self.gated(device)),
        }
    }

    /// Eq. 2 as an explicit triple loop: (states [M], χ [T]) of one observation.
    pub fn forward(&self, o: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let (n, t, m) = (self.n, self.t, self.m);
        let logits: Vec<f64> =
            (0..t).map(|k| self.b[k] + (0..n).map(|j| o[j] * self.w[j * t + k]).sum::<f64>()).collect();
        let max = logits.iter().cloned().fold(f64::MIN, f64::max);
        let z: f64 = logits.iter().map(|l| (l - max).exp()).sum();
        let chi: Vec<f64> = logits.iter().map(|l| (l - max).exp() / z).collect();
        let mut s = vec![0.0; m];
        for (i, s_i) in s.iter_mut().enumerate() {
            for (k, chi_k) in chi.iter().enumerate() {
                let dot: f64 = (0..n).map(|j| self.g[(k * m + i) * n + j] * o[j]).sum();
                *s_i += chi_k * dot;
            }
        }
        (s, chi)
    }

    pub fn l1(&self) -> f64 {
        self.g.iter().map(|x| x.abs()).sum()
    }
}

/// A minibatch as plain numbers.
#[derive(Clone, Debug)]
pub struct PlainBatch {
    pub o: Vec<Vec<f64>>,
    pub o_next: Vec<Vec<f64>>,
    pub actions: Vec<i64>,
    pub rewards: Vec<f32>,
    pub episodes: Vec<i64>,
}

impl PlainBatch {
    pub fn random(b: usize, n: usize, seed: u64) -> Self {
        let mut rng = StdRng::seed_from_u64(seed);
        let mut obs = || (0..n).map(|_| rng.random::<f64>() * 2.0 - 1.0).collect::<Vec<_>>();
        let o = (0..b).map(|_| obs()).collect();
        let o_next = (0..b).map(|_| obs()).collect();
        Self {
            o,
            o_next,
            actions: (0..b).map(|i| (i % 3) as i64).collect(),
            rewards: (0..b).map(|i| if i % 4 == 0 { -10.0 } else { 0.5 }).collect(),
            episodes: (0..b).map(|i| (i / 3) as i64).collect(),
        }
    }

    /// The observation matrix [o; o_next] and rows so that o_{t+1} of transition i is row
    /// 2i + 1 of an interleaved matrix.
    /// The batch as borrowed training transitions over `obs` and `rows` (from `interleaved`).
    pub fn transitions<'a>(&'a self, obs: &'a [f32], rows: &'a [usize]) -> Transitions<'a> {
        Transitions {
            observations: obs,
            n_inputs: self.o[0].len(),
            rows,
            actions: &self.actions,
            rewards: &self.rewards,
            episodes: &self.episodes,
        }
    }

    pub fn interleaved(&self) -> (Vec<f32>, Vec<usize>) {
        let mut obs = Vec::new();
        for (a, b) in self.o.iter().zip(&self.o_next) {
            obs.extend(a.iter().map(|&x| x as f32));
            obs.extend(b.iter().map(|&x| x as f32));
        }
        (obs, (0..self.o.len()).map(|i| 2 * i).collect())
    }

    /// The [2B, N] input tensor (o_t rows, then o_{t+1} rows).
    pub fn inputs(&self, device: &Device) -> Tensor<2> {
        let n = self.o[0].len();
        let values: Vec<f32> = self.o.iter().chain(&self.o_next).flatten().map(|&x| x as f32).collect();
        Tensor::from_data(TensorData::new(values, [2 * self.o.len(), n]), device)
    }
}

pub fn sq_dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum()
}

/// Masked mean over ordered pairs i ≠ j selected by `sel`, 0 when none.
pub fn pair_mean(b: usize, sel: impl Fn(usize, usize) -> bool, f: impl Fn(usize, usize) -> f64) -> f64 {
    let (mut sum, mut count) = (0.0, 0);
    for i in 0..b {
        for j in 0..b {
            if i != j && sel(i, j) {
                sum += f(i, j);
                count += 1;
            }
        }
    }
    if count == 0 {
        0.0
    } else {
        sum / count as f64
    }
}

/// The four robotic priors (Eq. 1): temporal, proportionality, causality, repeatability.
pub fn priors(s: &[Vec<f64>], s1: &[Vec<f64>], a: &[i64], r: &[f32]) -> [f64; 4] {
    let b = s.len();
    let ds: Vec<Vec<f64>> = s.iter().zip(s1).map(|(x, y)| y.iter().zip(x).map(|(p, q)| p - q).collect()).collect();
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let temporal = ds.iter().map(|d| d.iter().map(|x| x * x).sum::<f64>()).sum::<f64>() / b as f64;
    let same_a = |i: usize, j: usize| a[i] == a[j];
    let prop = pair_mean(b, same_a, |i, j| (norm(&ds[j]) - norm(&ds[i])).powi(2));
    let caus = pair_mean(b, |i, j| same_a(i, j) && r[i] != r[j], |i, j| (-sq_dist(&s[j], &s[i])).exp());
    let rep = pair_mean(b, same_a, |i, j| (-sq_dist(&s[j], &s[i])).exp() * sq_dist(&ds[j], &ds[i]));
    [temporal, prop, caus, rep]
}

/// Cross-entropy H(p, q) = −Σ p log q.
pub fn cross_entropy(p: &[f64], q: &[f64]) -> f64 {
    -p.iter().zip(q).map(|(p, q)| p * q.ln()).sum::<f64>()
}

/// Task consistency (Eq. 5) and separation (Eq. 6).
pub fn task_coherence(chi: &[Vec<f64>], episodes: &[i64]) -> [f64; 2] {
    let b = chi.len();
    let con = pair_mean(b, |i, j| episodes[i] == episodes[j], |i, j| cross_entropy(&chi[i], &chi[j]));
    let sep = pair_mean(b, |i, j| episodes[i] != episodes[j], |i, j| (-cross_entropy(&chi[i], &chi[j])).exp());
    [con, sep]
}

/// All seven terms and the total with the paper's weights (both task-coherence terms).
pub fn full_loss(p: &Params, batch: &PlainBatch) -> ([f64; 7], f64) {
    let fw: Vec<_> = batch.o.iter().map(|o| p.forward(o)).collect();
    let s: Vec<_> = fw.iter().map(|x| x.0.clone()).collect();
    let chi: Vec<_> = fw.iter().map(|x| x.1.clone()).collect();
    let s1: Vec<_> = batch.o_next.iter().map(|o| p.forward(o).0).collect();
    let [t, pr, c, r] = priors(&s, &s1, &batch.actions, &batch.rewards);
    let [con, sep] = task_coherence(&chi, &batch.episodes);
    let terms = [t, pr, c, r, con, sep, p.l1()];
    let w = [1.0, 5.0, 1.0, 5.0, 10.0, 10.0, 0.001];
    let total = terms.iter().zip(w).map(|(x, w)| x * w).sum();
    (terms, total)
}

pub use mtlrp_model::f64_values as to_vec;

pub fn assert_close(got: f64, want: f64, tol: f64, what: &str) {
    let err = (got - want).abs() / want.abs().max(1.0);
    assert!(err < tol, "{what}: got {got}, want {want} (rel err {err:.2e})");
}

/// The one value of a `[1, 1, 1, 1]` term (one member's).
pub fn scalar4(t: Tensor<4>) -> f64 {
    to_vec(t)[0]
}

/// The loss weights of `r` members with the default loss, for encoders of `n_gates` gates.
pub fn default_weights(r: usize, n_gates: usize, device: &Device) -> mtlrp_model::LossWeights {
    mtlrp_model::LossWeights::new(&vec![mtlrp_model::LossConfig::new(); r], n_gates, device).unwrap()
}

/// The gradients `grads` holds for `model`'s parameters, in module order, as numbers (`None`
/// for a parameter without one).
pub fn gradients_of<M: burn::module::Module>(model: &M, grads: &burn::optim::GradientsParams) -> Vec<Option<Vec<f64>>> {
    struct Collect<'a>(&'a burn::optim::GradientsParams, Vec<Option<Vec<f64>>>);
    impl burn::module::ModuleVisitor for Collect<'_> {
        fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
            self.1.push(self.0.get::<D>(param.id).map(to_vec));
        }
    }
    let mut collect = Collect(grads, Vec::new());
    model.visit(&mut collect);
    collect.1
}

/// Member 0 of `model` with every parameter replaced by its gradient in `grads` (zeros where
/// there is none): the gradients in the shapes and layouts of an encoder's own parameters.
pub fn grads_as_encoder(model: &mtlrp_model::Population, grads: &burn::optim::GradientsParams) -> Encoder {
    struct Replace<'a>(&'a burn::optim::GradientsParams);
    impl burn::module::ModuleMapper for Replace<'_> {
        fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
            let value = param.val();
            let grad = self.0.get::<D>(param.id).unwrap_or_else(|| value.zeros_like().inner());
            Param::from_tensor(grad)
        }
    }
    use burn::module::Module;
    let n = model.input_weights.lazy_shape().dims::<3>()[2];
    model.valid().map(&mut Replace(grads)).member(0, &NormStats::identity(n))
}
