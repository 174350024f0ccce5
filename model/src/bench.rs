//! Seconds per training epoch on synthetic data shaped like the paper's (and like the
//! PyTorch and JAX references in `bench/reference/`): 80 episodes × 100 steps, N = 768 uniform pixels,
//! 10 actions, rewards (a mod 5) · 0.2 with 5 % crashes at −10.

use burn::tensor::Device;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

use crate::batch::Transitions;
use crate::encoder::EncoderConfig;
use crate::loss::LossConfig;
use crate::normalization::NormStats;
use crate::train::{train_population, Group, Member, Silent, TrainConfig};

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

    /// The input statistics of every observation its transitions use.
    pub fn stats(&self) -> NormStats {
        NormStats::fit(&self.observations, self.n_inputs, &self.transitions().observation_rows())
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
    bench_epoch_on(config, epochs, 80, device)
}

/// [`bench_epoch`] on `episodes` synthetic episodes of 100 steps.
pub fn bench_epoch_on(config: &EncoderConfig, epochs: usize, episodes: usize, device: &Device) -> BenchResult {
    let one = bench_population(config, 1, true, epochs, episodes, device);
    let timed = after_warm_up(&one.epoch_seconds);
    BenchResult {
        median_seconds: one.median_seconds,
        min_seconds: timed.into_iter().fold(f64::INFINITY, f64::min),
        steps_per_epoch: one.steps_per_epoch,
        epoch_seconds: one.epoch_seconds,
    }
}

/// Timings of [`bench_population`].
#[derive(Debug, Clone, PartialEq)]
pub struct PopulationBenchResult {
    /// Members trained together.
    pub members: usize,
    /// Whether they shared one batch (restarts) or had one each (repetitions).
    pub shared: bool,
    /// Median seconds per epoch of the whole population, the first (warm-up) epoch left out
    /// when there are more than two.
    pub median_seconds: f64,
    /// `median_seconds / members`.
    pub per_member_seconds: f64,
    /// Every epoch's seconds.
    pub epoch_seconds: Vec<f64>,
    /// Adam steps per epoch.
    pub steps_per_epoch: usize,
}

/// Train a population of `members` encoders of `config` for `epochs` epochs of `episodes`
/// synthetic episodes of 100 steps each (80: 8 000 transitions; B = 100, no validation) on
/// `device`: one dataset and one batch
/// for all of them when `shared` (restarts), else a dataset of its own per member
/// (repetitions). Reports seconds per epoch.
pub fn bench_population(
    config: &EncoderConfig,
    members: usize,
    shared: bool,
    epochs: usize,
    episodes: usize,
    device: &Device,
) -> PopulationBenchResult {
    let n_datasets = if shared { 1 } else { members.max(1) };
    let data: Vec<SyntheticData> =
        (0..n_datasets).map(|g| SyntheticData::new(episodes, 100, config.n_inputs(), g as u64)).collect();
    let per_group = if shared { members.max(1) } else { 1 };
    let groups: Vec<Group> = data
        .iter()
        .enumerate()
        .map(|(g, d)| Group {
            data: d.transitions(),
            seed: g as u64,
            members: (0..per_group).map(|k| Member::seeded((g * per_group + k) as u64, LossConfig::new())).collect(),
        })
        .collect();
    let train_config = TrainConfig::new().with_epochs(epochs).with_validation_fraction(0.0);
    let trained = train_population(config, &groups, &train_config, device, &mut Silent).expect("synthetic data train");
    let history = &trained[0].as_ref().expect("a finite synthetic loss").history;
    let epoch_seconds: Vec<f64> = history.iter().map(|r| r.seconds).collect();
    let median_seconds = median_after_warm_up(&epoch_seconds);
    PopulationBenchResult {
        members: members.max(1),
        shared,
        median_seconds,
        per_member_seconds: median_seconds / members.max(1) as f64,
        steps_per_epoch: history[0].steps,
        epoch_seconds,
    }
}

/// `seconds` without the first (warm-up) one when there are more than two.
fn after_warm_up(seconds: &[f64]) -> Vec<f64> {
    if seconds.len() > 2 {
        seconds[1..].to_vec()
    } else {
        seconds.to_vec()
    }
}

/// The median of [`after_warm_up`]`(seconds)`.
fn median_after_warm_up(seconds: &[f64]) -> f64 {
    let mut timed = after_warm_up(seconds);
    timed.sort_by(f64::total_cmp);
    timed[timed.len() / 2]
}
