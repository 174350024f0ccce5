//! Running episodes: a policy drives one task's car for a whole episode, optionally recording
//! every step as dataset rows. Every episode has its own seeds, derived from a run seed and
//! the episode's index, so an episode's outcome does not depend on what ran before it.

use rand::rngs::ChaCha8Rng;
use rand::SeedableRng;

use super::env::SlotCarEnv;
use super::policy::{Observation, Policy};
use crate::dataset::DatasetBuilder;
use crate::stats::{derive_seed, mean_and_sem};

/// What one episode earned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeStats {
    pub task: usize,
    pub reward: f64,
    pub crashes: usize,
    pub steps: usize,
}

/// Runs episode number `index` of a run with seed `seed` on `task`. When `record` is given,
/// appends one row per step: the observation before the action, the action, and the reward
/// that followed the previous action (0 on the first row). The reward of the episode's last
/// action has no row to go into; it counts in the returned stats only.
pub fn run_episode(
    env: &mut SlotCarEnv,
    policy: &mut dyn Policy,
    task: usize,
    seed: u64,
    index: u64,
    mut record: Option<&mut DatasetBuilder>,
) -> EpisodeStats {
    env.reset(task, derive_seed(seed, index, 0));
    let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(seed, index, 1));
    let mut pixels = vec![0.0; env.observation_len()];
    let mut stats = EpisodeStats { task, reward: 0.0, crashes: 0, steps: 0 };
    let mut previous_reward = 0.0;
    loop {
        env.observe(&mut pixels);
        let truth = env.ground_truth();
        let action = policy.act(&Observation { pixels: &pixels, truth: &truth }, &mut rng);
        if let Some(builder) = record.as_deref_mut() {
            builder.push(&pixels, action, previous_reward, stats.steps == 0, &truth);
        }
        let step = env.step(action);
        stats.reward += step.reward;
        stats.crashes += step.crashed as usize;
        stats.steps += 1;
        previous_reward = step.reward;
        if step.done {
            return stats;
        }
    }
}

/// Mean episode reward with its standard error, and the crash rate per step.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct EpisodeSummary {
    pub episodes: usize,
    pub mean_reward: f64,
    pub sem_reward: f64,
    pub crash_rate: f64,
}

impl EpisodeSummary {
    pub fn of(episodes: &[EpisodeStats]) -> EpisodeSummary {
        let n = episodes.len();
        let rewards: Vec<f64> = episodes.iter().map(|e| e.reward).collect();
        let (mean, sem) = mean_and_sem(&rewards);
        let steps: usize = episodes.iter().map(|e| e.steps).sum();
        let crashes: usize = episodes.iter().map(|e| e.crashes).sum();
        let crash_rate = if steps == 0 { 0.0 } else { crashes as f64 / steps as f64 };
        EpisodeSummary { episodes: n, mean_reward: mean, sem_reward: sem, crash_rate }
    }
}

/// Runs `rounds` rounds of one episode per task (episode index = round · tasks + task).
pub fn run_rounds(
    env: &mut SlotCarEnv,
    policy: &mut dyn Policy,
    rounds: usize,
    seed: u64,
    mut record: Option<&mut DatasetBuilder>,
    mut on_episode: impl FnMut(&EpisodeStats),
) -> Vec<EpisodeStats> {
    let tasks = env.n_tasks();
    let mut all = Vec::with_capacity(rounds * tasks);
    for round in 0..rounds {
        for task in 0..tasks {
            let index = (round * tasks + task) as u64;
            let stats = run_episode(env, policy, task, seed, index, record.as_deref_mut());
            on_episode(&stats);
            all.push(stats);
        }
    }
    all
}
