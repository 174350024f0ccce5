//! `mtlrp bench train`: seconds per MT-LRP training epoch, on one backend or every built one.

use std::path::Path;

use mtlrp_model::Backend;

use super::training::train_encoder;
use crate::config::{Config, EncoderKind};
use crate::dataset::Dataset;
use crate::error::{Error, Result};

/// `mtlrp bench train`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct TrainBench {
    pub backend: String,
    pub data: String,
    pub transitions: usize,
    pub batch_size: usize,
    pub gates: usize,
    pub state_dim: usize,
    pub n_inputs: usize,
    /// Median over the epochs after the first (warm-up).
    pub median_seconds_per_epoch: f64,
    pub min_seconds_per_epoch: f64,
    pub steps_per_second: f64,
    /// Peak resident memory of the process (VmHWM), in MiB, where the OS tells it.
    pub peak_memory_mib: Option<f64>,
}

/// Times MT-LRP training epochs on `data` (or on 8 000 synthetic transitions) on `backend`.
pub fn bench_train(data: Option<&Path>, epochs: usize, backend: Backend) -> Result<TrainBench> {
    let device = backend.open()?;
    let cfg = Config::default();
    let encoder_cfg = cfg.model.encoder(EncoderKind::Mtlrp, 768);
    let (label, transitions, seconds, steps) = match data {
        None => {
            let r = mtlrp_model::bench::bench_epoch(&encoder_cfg, epochs, &device);
            ("synthetic".to_string(), 8000 - 80, r.epoch_seconds, r.steps_per_epoch)
        }
        Some(path) => {
            let dataset = Dataset::read_npz(path)?;
            dataset.require_pairs(path)?;
            let mut cfg = cfg.clone();
            cfg.train.epochs = epochs;
            cfg.train.validation_fraction = 0.0;
            let trained = train_encoder(&cfg, EncoderKind::Mtlrp, &dataset, 0, &device, &mut mtlrp_model::Silent)?;
            let seconds = trained.best.history.iter().map(|r| r.seconds).collect();
            (path.display().to_string(), dataset.transition_rows().len(), seconds, trained.best.history[0].steps)
        }
    };
    let mut timed: Vec<f64> = seconds.iter().skip(1).copied().collect();
    timed.sort_by(f64::total_cmp);
    let median = timed[timed.len() / 2];
    Ok(TrainBench {
        backend: backend.name().to_string(),
        data: label,
        transitions,
        batch_size: cfg.train.batch_size,
        gates: cfg.model.gates,
        state_dim: cfg.model.state_dim,
        n_inputs: 768,
        median_seconds_per_epoch: median,
        min_seconds_per_epoch: timed[0],
        steps_per_second: steps as f64 / median,
        peak_memory_mib: peak_memory_mib(),
    })
}

/// `mtlrp bench train --population R [--shared]`: a population against one encoder, in one
/// run.
#[derive(Debug, Clone, serde::Serialize)]
pub struct PopulationBench {
    pub backend: String,
    /// R, the members trained together.
    pub members: usize,
    /// One batch for all members (restarts), or one each (repetitions).
    pub shared: bool,
    pub transitions_per_member: usize,
    pub steps_per_epoch: usize,
    /// Medians over the epochs after the first (warm-up).
    pub population_seconds_per_epoch: f64,
    pub per_member_seconds_per_epoch: f64,
    /// One encoder, R = 1 (what `mtlrp bench train` times).
    pub single_seconds_per_epoch: f64,
    /// per member / single: below 1, a member costs less than training alone.
    pub per_member_over_single: f64,
    /// The population over one encoder alone.
    pub population_over_single: f64,
    /// Peak resident memory of the process (VmHWM), in MiB: the population runs first, so
    /// this is its peak.
    pub peak_memory_mib: Option<f64>,
}

/// Times a population of `members` MT-LRP encoders on `episodes` synthetic episodes of 100
/// steps each, then one encoder.
pub fn bench_population(
    members: usize,
    shared: bool,
    epochs: usize,
    episodes: usize,
    backend: Backend,
) -> Result<PopulationBench> {
    let device = backend.open()?;
    let encoder_cfg = Config::default().model.encoder(EncoderKind::Mtlrp, 768);
    let bench =
        |members| mtlrp_model::bench::bench_population(&encoder_cfg, members, shared, epochs, episodes, &device);
    let population = bench(members);
    let peak_memory_mib = peak_memory_mib();
    let single = bench(1);
    Ok(PopulationBench {
        backend: backend.name().to_string(),
        members: population.members,
        shared,
        transitions_per_member: episodes * 99,
        steps_per_epoch: population.steps_per_epoch,
        population_seconds_per_epoch: population.median_seconds,
        per_member_seconds_per_epoch: population.per_member_seconds,
        single_seconds_per_epoch: single.median_seconds,
        per_member_over_single: population.per_member_seconds / single.median_seconds,
        population_over_single: population.median_seconds / single.median_seconds,
        peak_memory_mib,
    })
}

/// `mtlrp bench train --backend all`: every built backend, back to back.
#[derive(Debug, Clone, serde::Serialize)]
pub struct BackendComparison {
    pub runs: Vec<TrainBench>,
    /// Each backend's median seconds per epoch over ndarray's (below 1: faster).
    pub relative_to_ndarray: std::collections::BTreeMap<String, f64>,
    /// Built backends that could not start here (a GPU backend without a GPU), and why.
    pub skipped: std::collections::BTreeMap<String, String>,
}

/// Runs [`bench_train`] on every built backend that starts (ndarray always does). Peak memory
/// is the process's, so after the first run it is the largest so far, not the run's own.
pub fn compare_backends(data: Option<&Path>, epochs: usize) -> Result<BackendComparison> {
    let (mut runs, mut skipped) = (Vec::new(), std::collections::BTreeMap::new());
    for backend in Backend::built() {
        match bench_train(data, epochs, backend) {
            Ok(run) => runs.push(run),
            Err(Error::Backend(e @ mtlrp_model::BackendError::Unavailable { .. })) => {
                skipped.insert(backend.name().to_string(), e.to_string());
            }
            Err(e) => return Err(e),
        }
    }
    let base = runs[0].median_seconds_per_epoch;
    let relative_to_ndarray = runs.iter().map(|r| (r.backend.clone(), r.median_seconds_per_epoch / base)).collect();
    Ok(BackendComparison { runs, relative_to_ndarray, skipped })
}

fn peak_memory_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}
