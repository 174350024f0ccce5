//! ε-greedy data collection with any policy: rounds of one episode per task, recorded as a
//! [`Dataset`].

use std::time::Instant;

use super::env::SlotCarEnv;
use super::policy::{EpsilonGreedy, Policy};
use super::rollout::{run_rounds, EpisodeStats, EpisodeSummary};
use crate::config::EnvConfig;
use crate::dataset::{Dataset, DatasetBuilder};

/// What a collection run did.
#[derive(Debug, Clone, serde::Serialize)]
pub struct CollectReport {
    pub rows: usize,
    pub tasks: usize,
    #[serde(flatten)]
    pub summary: EpisodeSummary,
    pub seconds: f64,
}

/// Collects `episodes_per_task` rounds with `policy` under ε-greedy exploration.
/// `on_episode` is called after each episode (for progress bars).
pub fn collect(
    cfg: &EnvConfig,
    policy: impl Policy,
    epsilon: f64,
    episodes_per_task: usize,
    seed: u64,
    on_episode: impl FnMut(&EpisodeStats),
) -> (Dataset, CollectReport) {
    let started = Instant::now();
    let mut env = SlotCarEnv::new(cfg);
    let n_actions = env.n_actions();
    let mut explorer = EpsilonGreedy { inner: policy, epsilon, n_actions };
    let mut builder = DatasetBuilder::in_scenario(cfg);
    let episodes = run_rounds(&mut env, &mut explorer, episodes_per_task, seed, Some(&mut builder), on_episode);
    let dataset = builder.finish();
    let report = CollectReport {
        rows: dataset.len(),
        tasks: env.n_tasks(),
        summary: EpisodeSummary::of(&episodes),
        seconds: started.elapsed().as_secs_f64(),
    };
    (dataset, report)
}
