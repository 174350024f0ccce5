//! The RL stage: kNN-TD policies on the states of any encoder, one policy per gate unit, and
//! their greedy evaluation in the simulator.

pub mod act;
pub mod bench;
pub mod knn_td;
pub mod learn;
pub mod neighbors;
pub mod profile;
pub mod prototypes;
pub mod saved;

use ndarray::ArrayView2;
use rand::rngs::ChaCha8Rng;
use rand::RngExt;
use serde::{Deserialize, Serialize};

use crate::config::{EnvConfig, RlConfig};
use crate::dataset::Dataset;
use crate::error::{Error, Result};
use crate::representation::{Encoded, EncoderInput, StateEncoder};
use crate::sim::env::SlotCarEnv;
use crate::sim::policy::{Observation, Policy};
use crate::sim::rollout::{run_rounds, EpisodeStats, EpisodeSummary};
use crate::stats::mean_and_sem;
use knn_td::{Experience, KnnQ};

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
        if let Some(message) = dataset.action_outside(n_actions) {
            return Err(Error::input("the dataset's `actions`", message));
        }
        let all = dataset.transition_arrays();
        let mut per_gate = Vec::with_capacity(n_gates);
        let mut counts = Vec::with_capacity(n_gates);
        for gate in 0..n_gates {
            let mine: Vec<usize> = (0..all.rows.len()).filter(|&t| encoded.gates[all.rows[t]] == gate).collect();
            counts.push(mine.len());
            if mine.is_empty() {
                per_gate.push(None);
                continue;
            }
            let actions: Vec<usize> = mine.iter().map(|&t| all.actions[t] as usize).collect();
            let rewards: Vec<f32> = mine.iter().map(|&t| all.rewards[t]).collect();
            let mine: Vec<usize> = mine.iter().map(|&t| all.rows[t]).collect();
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
    pub overall: EpisodeSummary,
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
            overall: EpisodeSummary::of(episodes),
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
