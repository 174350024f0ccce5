//! `velocity-along-lap.png`: what a policy on a 2-D state commands around the circuit.

use ndarray::Array2;
use std::path::Path;

use super::Agent;
use crate::config::EnvConfig;
use crate::error::Result;
use crate::plot::{line_chart, Labels, Series};
use crate::sim::env::scenario::n_tasks;
use crate::sim::env::SlotCarEnv;
use crate::sim::policy::Observation;

/// Writes `velocity-along-lap.png`: the greedy velocity at each lap position, one line per task.
pub fn write_velocity_profile(path: &Path, agent: &Agent, env_cfg: &EnvConfig) -> Result<()> {
    let tasks = n_tasks(env_cfg);
    let mut series = Vec::with_capacity(tasks);
    for task in 0..tasks {
        let profile = greedy_along_lap(agent, env_cfg, task, 200)?;
        let points = profile.rows().into_iter().map(|r| (r[0], r[1])).collect();
        series.push(Series { name: format!("task {task}"), points, ..Series::default() });
    }
    let title = format!("greedy velocity along the lap: {}", agent.encoder.name());
    let labels = Labels::new(&title, "lap progress of the controlled car", "commanded velocity");
    line_chart(path, &labels, &series)
}

/// The greedy velocity index along the lap: `points` lap positions of task `task`'s controlled
/// car, each encoded from a rendered observation with the other cars where `env` has them.
pub fn greedy_along_lap(agent: &Agent, env_cfg: &EnvConfig, task: usize, points: usize) -> Result<Array2<f64>> {
    let mut env = SlotCarEnv::new(env_cfg);
    let mut rng = rand::SeedableRng::seed_from_u64(0);
    let mut pixels = vec![0.0; env.observation_len()];
    let mut out = Array2::zeros((points, 2));
    env.reset(task, 0);
    for i in 0..points {
        let progress = i as f64 / points as f64;
        env.place_controlled(progress);
        env.observe(&mut pixels);
        let truth = env.ground_truth();
        let action = agent.decide(&Observation { pixels: &pixels, truth: &truth }, &mut rng)?;
        out[[i, 0]] = progress;
        out[[i, 1]] = env_cfg.velocities[action];
    }
    Ok(out)
}
