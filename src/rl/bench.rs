//! `mtlrp bench rl`: how long the RL stage takes to learn a policy from 8 000 transitions.

use serde::Serialize;
use std::time::Instant;

use super::knn_td::{Experience, KnnQ};
use crate::config::Config;
use crate::representation::pca::Pca;
use crate::sim::collect::collect;
use crate::sim::policy::RandomPolicy;

#[derive(Debug, Serialize)]
pub struct RlBench {
    pub transitions: usize,
    pub threads: usize,
    pub sizes: Vec<RlBenchRow>,
}

#[derive(Debug, Serialize)]
pub struct RlBenchRow {
    pub state_dim: usize,
    pub representation: &'static str,
    pub prototypes: usize,
    /// Median seconds to learn one policy (neighbour search and sweeps), over the repeats.
    pub median_learn_seconds: f64,
    pub min_learn_seconds: f64,
    pub sweeps: usize,
}

/// Learns policies for M = 2 (true position), 20 (PCA) and 768 (raw pixels) `repeats` times.
pub fn bench_rl(cfg: &Config, repeats: usize) -> RlBench {
    let (data, _) = collect(&cfg.env, RandomPolicy { n_actions: cfg.env.velocities.len() }, 1.0, 40, 1, |_| {});
    let positions = data.positions().expect("collected data has ground truth").clone();
    let pca =
        Pca::fit(data.observations.view(), 20).expect("8 000 rows of 768 fit").transform(data.observations.view());
    let transitions = data.transition_arrays();
    let (rows, rewards) = (&transitions.rows, &transitions.rewards);
    let actions: Vec<usize> = transitions.actions.iter().map(|&a| a as usize).collect();
    let mut sizes = Vec::new();
    for (representation, states) in [("true position", &positions), ("pca", &pca), ("raw", &data.observations)] {
        let exp = Experience { states: states.view(), rows, actions: &actions, rewards };
        let mut times = Vec::with_capacity(repeats);
        let mut last = None;
        for _ in 0..repeats {
            let started = Instant::now();
            last = Some(KnnQ::learn(&exp, cfg.env.velocities.len(), &cfg.rl, 0));
            times.push(started.elapsed().as_secs_f64());
        }
        times.sort_by(f64::total_cmp);
        let q = last.expect("at least one repeat");
        sizes.push(RlBenchRow {
            state_dim: states.ncols(),
            representation,
            prototypes: q.prototypes.nrows(),
            median_learn_seconds: times[times.len() / 2],
            min_learn_seconds: times[0],
            sweeps: q.sweeps,
        });
    }
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    RlBench { transitions: rows.len(), threads, sizes }
}
