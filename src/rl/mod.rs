//! The RL stage: kNN-TD policies on the states of any encoder, one policy per gate unit, and
//! their greedy evaluation in the simulator.

pub mod bench;
pub mod knn_td;
pub mod neighbors;
pub mod prototypes;
pub mod stage;

use ndarray::{Array2, ArrayView2};
use rand::rngs::ChaCha8Rng;
use rand::RngExt;
use serde::{Deserialize, Serialize};

use crate::config::EnvConfig;
use crate::dataset::Dataset;
use crate::encoders::{Encoded, EncoderInput, StateEncoder};
use crate::env::SlotCarEnv;
use crate::error::{Error, Result};
use crate::policy::{Observation, Policy};
use crate::rollout::{mean_and_sem, run_rounds, EpisodeStats, Summary};
use knn_td::{Experience, KnnQ, RlConfig};

/// One Q-function per gate unit; `None` for a gate that no training transition activated.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskPolicies {
    pub per_gate: Vec<Option<KnnQ>>,
    pub n_actions: usize,
    /// Training transitions per gate.
    pub transitions_per_gate: Vec<usize>,
}

impl TaskPolicies {
    /// Learns one policy per gate from the transitions whose o_t has that gate most active.
    pub fn learn(
        encoded: &Encoded,
        dataset: &Dataset,
        n_gates: usize,
        n_actions: usize,
        cfg: &RlConfig,
        seed: u64,
    ) -> Result<Self> {
        if let Some(t) = dataset.actions.iter().position(|&a| a as usize >= n_actions) {
            let message =
                format!("row {t} holds action {}, but the scenario has {n_actions} actions", dataset.actions[t]);
            return Err(Error::Argument { arg: "--data".into(), message });
        }
        let rows = dataset.transition_rows();
        let mut per_gate = Vec::with_capacity(n_gates);
        let mut counts = Vec::with_capacity(n_gates);
        for gate in 0..n_gates {
            let mine: Vec<usize> = rows.iter().copied().filter(|&r| encoded.gates[r] == gate).collect();
            counts.push(mine.len());
            if mine.is_empty() {
                per_gate.push(None);
                continue;
            }
            let actions: Vec<usize> = mine.iter().map(|&r| dataset.actions[r] as usize).collect();
            let rewards: Vec<f32> = mine.iter().map(|&r| dataset.rewards[r + 1]).collect();
            let exp = Experience { states: encoded.states.view(), rows: &mine, actions: &actions, rewards: &rewards };
            per_gate.push(Some(KnnQ::learn(&exp, n_actions, cfg, seed.wrapping_add(gate as u64))));
        }
        Ok(TaskPolicies { per_gate, n_actions, transitions_per_gate: counts })
    }
}

/// An encoder with its per-gate policies, acting greedily. A gate without a policy acts at
/// random.
pub struct Agent<'a> {
    pub encoder: &'a dyn StateEncoder,
    pub policies: &'a TaskPolicies,
}

impl Agent<'_> {
    /// The greedy action for one observation.
    pub fn decide(&self, obs: &Observation, rng: &mut ChaCha8Rng) -> Result<usize> {
        let pixels = ArrayView2::from_shape((1, obs.pixels.len()), obs.pixels).expect("one row");
        let position = [obs.truth.position[0] as f32, obs.truth.position[1] as f32];
        let positions = ArrayView2::from_shape((1, 2), &position[..]).expect("one row");
        let encoded = self.encoder.encode(EncoderInput { pixels, positions: Some(positions) })?;
        let gate = encoded.gates[0];
        Ok(match self.policies.per_gate.get(gate).and_then(Option::as_ref) {
            Some(q) => q.greedy(encoded.states.view())[0],
            None => rng.random_range(0..self.policies.n_actions),
        })
    }
}

impl Policy for Agent<'_> {
    fn act(&mut self, obs: &Observation, rng: &mut ChaCha8Rng) -> usize {
        // Encoders only fail on input they cannot read, which the dataset stage has checked.
        self.decide(obs, rng).expect("encoding a simulator observation")
    }

    fn name(&self) -> String {
        self.encoder.name()
    }
}

/// Greedy test results: per task and overall.
#[derive(Debug, Clone, Serialize)]
pub struct Evaluation {
    #[serde(flatten)]
    pub overall: Summary,
    /// Mean episode reward of each task.
    pub per_task: Vec<f64>,
    pub per_task_sem: Vec<f64>,
}

impl Evaluation {
    pub fn of(episodes: &[EpisodeStats], n_tasks: usize) -> Self {
        let per: Vec<(f64, f64)> = (0..n_tasks)
            .map(|task| {
                let r: Vec<f64> = episodes.iter().filter(|e| e.task == task).map(|e| e.reward).collect();
                mean_and_sem(&r)
            })
            .collect();
        Evaluation {
            overall: Summary::of(episodes),
            per_task: per.iter().map(|p| p.0).collect(),
            per_task_sem: per.iter().map(|p| p.1).collect(),
        }
    }
}

/// Runs `episodes_per_task` greedy test episodes per task with `policy`.
pub fn evaluate(env_cfg: &EnvConfig, policy: &mut dyn Policy, episodes_per_task: usize, seed: u64) -> Evaluation {
    let mut env = SlotCarEnv::new(env_cfg);
    let episodes = run_rounds(&mut env, policy, episodes_per_task, seed, None, |_| {});
    Evaluation::of(&episodes, env.n_tasks())
}

/// Writes `velocity-along-lap.png`: the greedy velocity at each lap position, one line per task.
pub fn write_velocity_profile(path: &std::path::Path, agent: &Agent, env_cfg: &EnvConfig) -> Result<()> {
    let tasks = crate::env::scenario::n_tasks(env_cfg);
    let mut series = Vec::with_capacity(tasks);
    for task in 0..tasks {
        let profile = greedy_along_lap(agent, env_cfg, task, 200)?;
        let points = profile.rows().into_iter().map(|r| (r[0], r[1])).collect();
        series.push(crate::report::plot::Series { name: format!("task {task}"), points, band: None });
    }
    let labels = crate::report::plot::Labels {
        title: &format!("greedy velocity along the lap: {}", agent.encoder.name()),
        x: "lap progress of the controlled car",
        y: "commanded velocity",
    };
    crate::report::plot::line_chart(path, &labels, &series)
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
