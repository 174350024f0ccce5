//! Seconds per training epoch on synthetic data shaped like the paper's (and like the
//! PyTorch reference `pytorch_mtlrp.py`): 80 episodes × 100 steps, N = 768 uniform pixels,
//! 10 actions, rewards (a mod 5) · 0.2 with 5 % crashes at −10.

use burn::tensor::Device;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

use crate::batch::Transitions;
use crate::encoder::EncoderConfig;
use crate::loss::LossConfig;
use crate::normalization::NormStats;
use crate::train::{train, Silent, TrainConfig};

/// Synthetic transitions owned in memory; [`Self::transitions`] borrows them.
#[derive(Debug, Clone)]
pub struct SyntheticData {
    /// (steps + 1) frames per episode, row-major.
    pub observations: Vec<f32>,
    /// N.
    pub n_inputs: usize,
    /// Row of each o_t.
    pub rows: Vec<usize>,
    /// a_t in 0..10.
    pub actions: Vec<i64>,
    /// r_{t+1}.
    pub rewards: Vec<f32>,
    /// Episode of each transition.
    pub episodes: Vec<i64>,
}

impl SyntheticData {
    /// `episodes × steps` transitions of `n_inputs` uniform pixels.
    pub fn new(episodes: usize, steps: usize, n_inputs: usize, seed: u64) -> Self {
        let mut rng = StdRng::seed_from_u64(seed);
        let n_rows = episodes * (steps + 1);
        let observations = (0..n_rows * n_inputs).map(|_| rng.random::<f32>()).collect();
        let mut data = Self {
            observations,
            n_inputs,
            rows: Vec::new(),
            actions: Vec::new(),
            rewards: Vec::new(),
            episodes: Vec::new(),
        };
        for e in 0..episodes {
            for t in 0..steps {
                let a = rng.random_range(0..10i64);
                let crash = rng.random::<f64>() < 0.05;
                data.rows.push(e * (steps + 1) + t);
                data.actions.push(a);
                data.rewards.push(if crash { -10.0 } else { (a % 5) as f32 * 0.2 });
                data.episodes.push(e as i64);
            }
        }
        data
    }

    /// The borrowed view training takes.
    pub fn transitions(&self) -> Transitions<'_> {
        Transitions {
            observations: &self.observations,
            n_inputs: self.n_inputs,
            rows: &self.rows,
            actions: &self.actions,
            rewards: &self.rewards,
            episodes: &self.episodes,
        }
    }
}

/// Timings of [`bench_epoch`].
#[derive(Debug, Clone, PartialEq)]
pub struct BenchResult {
    /// Median seconds per epoch, the first (warm-up) epoch left out when there are more
    /// than two.
    pub median_seconds: f64,
    /// Fastest epoch.
    pub min_seconds: f64,
    /// Every epoch's seconds.
    pub epoch_seconds: Vec<f64>,
    /// Adam steps per epoch.
    pub steps_per_epoch: usize,
}

/// Train `config` for `epochs` epochs of 8 000 synthetic transitions (B = 100, no validation)
/// on `device` and report seconds per epoch.
pub fn bench_epoch(config: &EncoderConfig, epochs: usize, device: &Device) -> BenchResult {
    let data = SyntheticData::new(80, 100, config.n_inputs(), 0);
    let transitions = data.transitions();
    let device = device.clone().autodiff();
    let stats = NormStats::fit(&data.observations, data.n_inputs, &transitions.observation_rows());
    let encoder = config.init(&stats, 0, &device);
    let train_config = TrainConfig::new().with_epochs(epochs).with_validation_fraction(0.0);
    let trained =
        train(encoder, &transitions, &LossConfig::new(), &train_config, &mut Silent).expect("synthetic data train");
    let epoch_seconds: Vec<f64> = trained.history.iter().map(|r| r.seconds).collect();
    let mut timed = if epoch_seconds.len() > 2 { epoch_seconds[1..].to_vec() } else { epoch_seconds.clone() };
    timed.sort_by(f64::total_cmp);
    BenchResult {
        median_seconds: timed[timed.len() / 2],
        min_seconds: timed[0],
        steps_per_epoch: trained.history[0].steps,
        epoch_seconds,
    }
}
