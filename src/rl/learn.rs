//! The RL stage as a whole: from a dataset and a representation (a saved encoder, or a
//! baseline fitted here) to per-gate policies, their greedy evaluation in the simulator (or
//! none, for recorded data of any robot), and the files that keep them (`eval.json` or
//! `learn.json`, `agent.json`, see [`super::saved`]).

use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

use super::profile::write_velocity_profile;
use super::saved::{relative_path, EncoderSpec, SavedAgent};
use super::{evaluate, Agent, Evaluation, TaskPolicies};
use crate::config::{EnvConfig, Method, RlConfig};
use crate::dataset::Dataset;
use crate::error::{Error, Result};
use crate::io::write_json;
use crate::representation::learned::LearnedEncoder;
use crate::representation::pca::Pca;
use crate::representation::{EncoderInput, StateEncoder};
use crate::sim::env::SlotCarEnv;
use crate::sim::policy::{OraclePolicy, Policy, RandomPolicy};

/// What `learn.json` holds, and `eval.json` beside the evaluation: how the policies were learnt.
#[derive(Debug, Clone, Serialize)]
pub struct LearnReport {
    pub method: String,
    pub transitions: usize,
    pub state_dim: usize,
    pub n_actions: usize,
    /// Seconds to fit the representation (PCA) and encode the dataset.
    pub encode_seconds: f64,
    /// Seconds to learn every policy.
    pub learn_seconds: f64,
    pub prototypes_per_policy: Vec<usize>,
    pub sweeps_per_policy: Vec<usize>,
    /// Training transitions per gate (a gate with none has no policy).
    pub transitions_per_gate: Vec<usize>,
    /// For PCA: the fraction of variance the components explain, in total.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub explained_variance: Option<f64>,
}

/// What `eval.json` holds.
#[derive(Debug, Clone, Serialize)]
pub struct RlReport {
    #[serde(flatten)]
    pub learning: LearnReport,
    pub test_episodes_per_task: usize,
    pub evaluation_seed: u64,
    pub evaluation: Evaluation,
}

/// Whether the RL stage ends with a greedy evaluation in the simulator of the config, or
/// learns its policies only (from recorded data of any robot).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Evaluate {
    InSimulator,
    /// No simulator: the number of actions comes from the user.
    No {
        n_actions: usize,
    },
}

/// The evaluation seed for a run seed: apart from every training and collection seed.
pub fn evaluation_seed(seed: u64) -> u64 {
    crate::stats::derive_seed(seed, u64::MAX, 0xE7A1)
}

/// The representation of a method that is not learned with the robotic priors, fitted on
/// `data`: PCA, raw pixels or the true position. `None` for the methods without one (random,
/// oracle, and MT-LRP and LRP, which are trained, see `representation::training`).
pub fn fitted_representation(method: Method, data: &Dataset) -> Result<Option<EncoderSpec>> {
    Ok(match method {
        Method::Pca(m) => Some(EncoderSpec::Pca(
            Pca::fit(data.observations.view(), m).map_err(|message| Error::input(method.to_string(), message))?,
        )),
        Method::Raw => Some(EncoderSpec::Raw { n_inputs: data.observation_len() }),
        Method::TruePosition => Some(EncoderSpec::TruePosition),
        Method::Mtlrp(_) | Method::Lrp(_) | Method::Random | Method::Oracle => None,
    })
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

/// Learns policies with `n_actions` actions on `encoder`'s states of `data`.
pub fn learn_policies(
    method: &str,
    encoder: &dyn StateEncoder,
    data: &Dataset,
    n_actions: usize,
    rl: &RlConfig,
    seed: u64,
) -> Result<(TaskPolicies, LearnReport)> {
    let started = Instant::now();
    let encoded = encoder.encode(EncoderInput::of_dataset(data))?;
    let encode_seconds = started.elapsed().as_secs_f64();
    let started = Instant::now();
    let policies = TaskPolicies::learn(&encoded, data, encoder.n_gates(), n_actions, rl, seed)?;
    let learn_seconds = started.elapsed().as_secs_f64();
    let learned = policies.per_gate.iter().flatten();
    let report = LearnReport {
        method: method.to_string(),
        transitions: data.transition_rows().len(),
        state_dim: encoder.state_dim(),
        n_actions,
        encode_seconds,
        learn_seconds,
        prototypes_per_policy: learned.clone().map(|q| q.prototypes.nrows()).collect(),
        sweeps_per_policy: learned.map(|q| q.sweeps).collect(),
        transitions_per_gate: policies.transitions_per_gate.clone(),
        explained_variance: None,
    };
    Ok((policies, report))
}

/// Refuses an encoder that cannot read the observations the simulator of `env` renders, before
/// any episode runs.
pub fn check_fits_simulator(encoder: &dyn StateEncoder, env: &EnvConfig) -> Result<()> {
    let width = SlotCarEnv::new(env).observation_len();
    match encoder.n_inputs() {
        Some(n) if n != width => Err(Error::input(
            format!("representation {}", encoder.name()),
            format!(
                "it takes observations of width {n}, and the simulator of the config renders width {width} \
                 ({0}×{0} RGB): learn from recorded data only with --no-eval, or give the config of the \
                 scenario it was made for",
                env.image_size
            ),
        )),
        _ => Ok(()),
    }
}

/// Learns policies on `encoder`'s states of `data`, and evaluates them greedily in the simulator.
pub fn learn_and_evaluate(
    method: &str,
    encoder: &dyn StateEncoder,
    data: &Dataset,
    env: &EnvConfig,
    rl: &RlConfig,
    seed: u64,
) -> Result<(TaskPolicies, RlReport)> {
    check_fits_simulator(encoder, env)?;
    let (policies, learning) = learn_policies(method, encoder, data, env.velocities.len(), rl, seed)?;
    let eval_seed = evaluation_seed(seed);
    let evaluation = evaluate(env, &mut Agent { encoder, policies: &policies }, rl.test_episodes_per_task, eval_seed);
    let report = RlReport {
        learning,
        test_episodes_per_task: rl.test_episodes_per_task,
        evaluation_seed: eval_seed,
        evaluation,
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
    let learning = LearnReport {
        method: method.to_string(),
        transitions: data.transition_rows().len(),
        state_dim: 0,
        n_actions: env.velocities.len(),
        encode_seconds: 0.0,
        learn_seconds: 0.0,
        prototypes_per_policy: vec![],
        sweeps_per_policy: vec![],
        transitions_per_gate: vec![],
        explained_variance: None,
    };
    RlReport {
        learning,
        test_episodes_per_task: rl.test_episodes_per_task,
        evaluation_seed: eval_seed,
        evaluation: evaluate(env, policy, rl.test_episodes_per_task, eval_seed),
    }
}

/// What the RL stage of `mtlrp rl` found: with an evaluation (`eval.json`) or without one
/// (`learn.json`).
#[derive(Debug, Clone)]
pub enum RlOutcome {
    Evaluated(RlReport),
    Learned(LearnReport),
}

impl RlOutcome {
    pub fn learning(&self) -> &LearnReport {
        match self {
            RlOutcome::Evaluated(r) => &r.learning,
            RlOutcome::Learned(l) => l,
        }
    }

    fn learning_mut(&mut self) -> &mut LearnReport {
        match self {
            RlOutcome::Evaluated(r) => &mut r.learning,
            RlOutcome::Learned(l) => l,
        }
    }

    /// Writes `eval.json` or `learn.json` into `out`; returns its path.
    fn write(&self, out: &Path) -> Result<PathBuf> {
        let path = match self {
            RlOutcome::Evaluated(report) => {
                let path = out.join("eval.json");
                write_json(&path, report)?;
                path
            }
            RlOutcome::Learned(report) => {
                let path = out.join("learn.json");
                write_json(&path, report)?;
                path
            }
        };
        Ok(path)
    }
}

/// Runs a method that needs no encoder checkpoint (PCA, raw pixels, the true position,
/// random, oracle) end to end on `data`, and writes `eval.json` (or `learn.json`) and, for
/// learned policies, `agent.json` into `out`. Returns what it found and the report's path.
pub fn run_baseline(
    method: Method,
    data: &Dataset,
    env: &EnvConfig,
    rl: &RlConfig,
    seed: u64,
    out: &Path,
    evaluate: Evaluate,
) -> Result<(RlOutcome, PathBuf)> {
    let name = method.to_string();
    let outcome = match (fitted_representation(method, data)?, fixed_policy(method, env)) {
        (Some(spec), _) => {
            // A baseline is never a checkpoint: no Burn device is involved.
            let encoder = spec.build(out, &mtlrp_model::ndarray_device())?;
            let explained = match &spec {
                EncoderSpec::Pca(pca) => Some(pca.explained_variance_ratio.sum()),
                _ => None,
            };
            let mut outcome = learn_and_save(&name, encoder.as_ref(), spec, data, env, rl, seed, out, evaluate)?;
            outcome.learning_mut().explained_variance = explained;
            outcome
        }
        (None, Some(mut policy)) => match evaluate {
            Evaluate::InSimulator => RlOutcome::Evaluated(evaluate_fixed(&name, policy.as_mut(), data, env, rl, seed)),
            Evaluate::No { .. } => {
                let message = "learns no policy: without the simulator (--no-eval) there is nothing to do";
                return Err(Error::input(format!("baseline {name}"), message));
            }
        },
        (None, None) => {
            let message = "is trained with the robotic priors: train it (`mtlrp train`) and pass the checkpoint";
            return Err(Error::input(format!("method {name}"), message));
        }
    };
    let path = outcome.write(out)?;
    Ok((outcome, path))
}

/// Runs the RL stage on a learned encoder and writes `eval.json` (or `learn.json`) and
/// `agent.json` into `out`; `agent.json` names the checkpoint relative to `out`, so that the
/// two can move together. An evaluation in the simulator of `env` needs the scenario the
/// encoder was trained on.
pub fn run_learned(
    encoder: &LearnedEncoder,
    data: &Dataset,
    env: &EnvConfig,
    rl: &RlConfig,
    seed: u64,
    out: &Path,
    evaluate: Evaluate,
) -> Result<(RlOutcome, PathBuf)> {
    if evaluate == Evaluate::InSimulator && encoder.checkpoint.config.env != *env {
        return Err(Error::input(
            format!("encoder {}", encoder.path.display()),
            "it was trained on another scenario than the config's [env] (see its config.json): evaluate \
             it with the config it was trained with, or learn from the data only with --no-eval",
        ));
    }
    let spec = EncoderSpec::Checkpoint { path: relative_path(out, &encoder.path)? };
    let outcome = learn_and_save(&encoder.name(), encoder, spec, data, env, rl, seed, out, evaluate)?;
    let path = outcome.write(out)?;
    Ok((outcome, path))
}

/// Learns (and, in the simulator, evaluates) policies, then writes `agent.json` (and the
/// velocity profile of a 2-D state) into `out`.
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
    evaluate: Evaluate,
) -> Result<RlOutcome> {
    let (policies, outcome) = match evaluate {
        Evaluate::InSimulator => {
            let (policies, report) = learn_and_evaluate(name, encoder, data, env, rl, seed)?;
            if encoder.state_dim() == 2 {
                let agent = Agent { encoder, policies: &policies };
                write_velocity_profile(&out.join("velocity-along-lap.png"), &agent, env)?;
            }
            (policies, RlOutcome::Evaluated(report))
        }
        Evaluate::No { n_actions } => {
            let (policies, report) = learn_policies(name, encoder, data, n_actions, rl, seed)?;
            (policies, RlOutcome::Learned(report))
        }
    };
    write_json(&out.join("agent.json"), &SavedAgent { method: name.to_string(), encoder: spec, policies })?;
    Ok(outcome)
}
