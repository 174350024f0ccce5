//! The RL stage as a whole: from a dataset and a representation (a saved encoder, or a
//! baseline fitted here) to per-gate policies, their greedy evaluation in the simulator, and
//! the files that keep them (`eval.json`, `agent.json`, see [`super::saved`]).

use serde::Serialize;
use std::path::Path;
use std::time::Instant;

use super::profile::write_velocity_profile;
use super::saved::{EncoderSpec, SavedAgent};
use super::{evaluate, Agent, Evaluation, TaskPolicies};
use crate::config::{EnvConfig, Method, RlConfig};
use crate::dataset::Dataset;
use crate::error::{Error, Result};
use crate::io::write_json;
use crate::representation::learned::LearnedEncoder;
use crate::representation::pca::Pca;
use crate::representation::{EncoderInput, StateEncoder};
use crate::sim::policy::{OraclePolicy, Policy, RandomPolicy};

/// What `eval.json` holds.
#[derive(Debug, Clone, Serialize)]
pub struct RlReport {
    pub method: String,
    pub transitions: usize,
    pub state_dim: usize,
    pub test_episodes_per_task: usize,
    pub evaluation_seed: u64,
    pub evaluation: Evaluation,
    /// Seconds to fit the representation (PCA) and encode the dataset.
    pub encode_seconds: f64,
    /// Seconds to learn every policy.
    pub learn_seconds: f64,
    pub prototypes_per_policy: Vec<usize>,
    pub sweeps_per_policy: Vec<usize>,
    /// For PCA: the fraction of variance the components explain, in total.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub explained_variance: Option<f64>,
}

/// The evaluation seed for a run seed: apart from every training and collection seed.
pub fn evaluation_seed(seed: u64) -> u64 {
    crate::stats::derive_seed(seed, u64::MAX, 0xE7A1)
}

/// The representation of a method that is not learned with the robotic priors, fitted on
/// `data`: PCA, raw pixels or the true position. `None` for the methods without one (random,
/// oracle, and MT-LRP and LRP, which are trained, see `representation::training`).
pub fn fitted_representation(method: Method, data: &Dataset) -> Option<EncoderSpec> {
    match method {
        Method::Pca(m) => Some(EncoderSpec::Pca(Pca::fit(data.observations.view(), m))),
        Method::Raw => Some(EncoderSpec::Raw { n_inputs: data.observation_len() }),
        Method::TruePosition => Some(EncoderSpec::TruePosition),
        Method::Mtlrp(_) | Method::Lrp(_) | Method::Random | Method::Oracle => None,
    }
}

/// The policy of a method that learns none: uniformly random actions, or the oracle's fastest
/// safe velocity at the true position. `None` for every method that learns policies.
pub fn fixed_policy(method: Method, env: &EnvConfig) -> Option<Box<dyn Policy>> {
    match method {
        Method::Random => Some(Box::new(RandomPolicy { n_actions: env.velocities.len() })),
        Method::Oracle => Some(Box::new(OraclePolicy::new(env))),
        _ => None,
    }
}

/// Learns policies on `encoder`'s states of `data`, and evaluates them greedily.
pub fn learn_and_evaluate(
    method: &str,
    encoder: &dyn StateEncoder,
    data: &Dataset,
    env: &EnvConfig,
    rl: &RlConfig,
    seed: u64,
) -> Result<(TaskPolicies, RlReport)> {
    let started = Instant::now();
    let encoded = encoder.encode(EncoderInput::of_dataset(data))?;
    let encode_seconds = started.elapsed().as_secs_f64();
    let started = Instant::now();
    let n_actions = env.velocities.len();
    let policies = TaskPolicies::learn(&encoded, data, encoder.n_gates(), n_actions, rl, seed)?;
    let learn_seconds = started.elapsed().as_secs_f64();
    let eval_seed = evaluation_seed(seed);
    let evaluation = evaluate(env, &mut Agent { encoder, policies: &policies }, rl.test_episodes_per_task, eval_seed);
    let learned = policies.per_gate.iter().flatten();
    let report = RlReport {
        method: method.to_string(),
        transitions: data.transition_rows().len(),
        state_dim: encoder.state_dim(),
        test_episodes_per_task: rl.test_episodes_per_task,
        evaluation_seed: eval_seed,
        evaluation,
        encode_seconds,
        learn_seconds,
        prototypes_per_policy: learned.clone().map(|q| q.prototypes.nrows()).collect(),
        sweeps_per_policy: learned.map(|q| q.sweeps).collect(),
        explained_variance: None,
    };
    Ok((policies, report))
}

/// Evaluates a policy-free baseline (random, oracle).
pub fn evaluate_fixed(
    method: &str,
    policy: &mut dyn Policy,
    data: &Dataset,
    env: &EnvConfig,
    rl: &RlConfig,
    seed: u64,
) -> RlReport {
    let eval_seed = evaluation_seed(seed);
    RlReport {
        method: method.to_string(),
        transitions: data.transition_rows().len(),
        state_dim: 0,
        test_episodes_per_task: rl.test_episodes_per_task,
        evaluation_seed: eval_seed,
        evaluation: evaluate(env, policy, rl.test_episodes_per_task, eval_seed),
        encode_seconds: 0.0,
        learn_seconds: 0.0,
        prototypes_per_policy: vec![],
        sweeps_per_policy: vec![],
        explained_variance: None,
    }
}

/// Runs a method that needs no encoder checkpoint (PCA, raw pixels, the true position,
/// random, oracle) end to end on `data`, and writes `eval.json` (and `agent.json` for learned
/// policies) into `out`.
pub fn run_baseline(
    method: Method,
    data: &Dataset,
    env: &EnvConfig,
    rl: &RlConfig,
    seed: u64,
    out: &Path,
) -> Result<RlReport> {
    let name = method.to_string();
    let report = match (fitted_representation(method, data), fixed_policy(method, env)) {
        (Some(spec), _) => {
            // A baseline is never a checkpoint: no Burn device is involved.
            let encoder = spec.build(out, &mtlrp_model::ndarray_device())?;
            let mut report = learn_and_save(&name, encoder.as_ref(), spec.clone(), data, env, rl, seed, out)?;
            if let EncoderSpec::Pca(pca) = &spec {
                report.explained_variance = Some(pca.explained_variance_ratio.sum());
            }
            report
        }
        (None, Some(mut policy)) => evaluate_fixed(&name, policy.as_mut(), data, env, rl, seed),
        (None, None) => {
            let message = "is trained with the robotic priors: train it (`mtlrp train`) and pass the checkpoint";
            return Err(Error::input(format!("method {name}"), message));
        }
    };
    write_json(&out.join("eval.json"), &report)?;
    Ok(report)
}

/// Runs the RL stage on a learned encoder and writes `eval.json` and `agent.json` into `out`.
pub fn run_learned(
    encoder: &LearnedEncoder,
    data: &Dataset,
    env: &EnvConfig,
    rl: &RlConfig,
    seed: u64,
    out: &Path,
) -> Result<RlReport> {
    let spec =
        EncoderSpec::Checkpoint { path: std::path::absolute(&encoder.path).map_err(|e| Error::io(&encoder.path, e))? };
    let report = learn_and_save(&encoder.name(), encoder, spec, data, env, rl, seed, out)?;
    write_json(&out.join("eval.json"), &report)?;
    Ok(report)
}

/// Learns and evaluates policies, then writes `agent.json` (and the velocity profile of a 2-D
/// state) into `out`.
#[allow(clippy::too_many_arguments)]
fn learn_and_save(
    name: &str,
    encoder: &dyn StateEncoder,
    spec: EncoderSpec,
    data: &Dataset,
    env: &EnvConfig,
    rl: &RlConfig,
    seed: u64,
    out: &Path,
) -> Result<RlReport> {
    let (policies, report) = learn_and_evaluate(name, encoder, data, env, rl, seed)?;
    if encoder.state_dim() == 2 {
        let agent = Agent { encoder, policies: &policies };
        write_velocity_profile(&out.join("velocity-along-lap.png"), &agent, env)?;
    }
    write_json(&out.join("agent.json"), &SavedAgent { method: name.to_string(), encoder: spec, policies })?;
    Ok(report)
}
