//! The RL stage as a whole: from a dataset and a representation (a saved encoder or a
//! baseline) to per-gate policies, their greedy evaluation, and the files that keep them.
//!
//! An agent is saved as `agent.json`: the representation (a PCA fit, or the path of an encoder
//! checkpoint) and its policies, so that it can be loaded and evaluated again.

use burn::tensor::Device;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

use super::knn_td::RlConfig;
use super::{evaluate, Agent, Evaluation, TaskPolicies};
use crate::config::EnvConfig;
use crate::dataset::Dataset;
use crate::encoders::learned::LearnedEncoder;
use crate::encoders::pca::Pca;
use crate::encoders::{EncoderInput, PcaEncoder, RawPixels, StateEncoder, TruePosition};
use crate::error::{Error, Result};
use crate::policy::{OraclePolicy, Policy, RandomPolicy};

/// Baselines that need no encoder checkpoint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Baseline {
    /// PCA on the observations (`rl.pca_components` dimensions).
    Pca,
    /// The raw observations (M = 768).
    Raw,
    /// The controlled car's true position (upper baseline).
    TruePosition,
    /// Uniformly random actions (lower baseline).
    Random,
    /// The fastest safe velocity at the true position (the ceiling).
    Oracle,
}

/// A representation that can be rebuilt from `agent.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EncoderSpec {
    Raw {
        n_inputs: usize,
    },
    TruePosition,
    Pca(Pca),
    /// An encoder checkpoint folder (MT-LRP or LRP).
    Checkpoint {
        path: PathBuf,
    },
}

impl EncoderSpec {
    /// The encoder; a relative checkpoint path is taken relative to `base` (the folder of the
    /// `agent.json` that names it); a checkpoint loads on `device`.
    pub fn build(&self, base: &Path, device: &Device) -> Result<Box<dyn StateEncoder>> {
        Ok(match self {
            EncoderSpec::Raw { n_inputs } => Box::new(RawPixels { n_inputs: *n_inputs }),
            EncoderSpec::TruePosition => Box::new(TruePosition),
            EncoderSpec::Pca(pca) => Box::new(PcaEncoder { pca: pca.clone() }),
            EncoderSpec::Checkpoint { path } => Box::new(LearnedEncoder::load(&base.join(path), device)?),
        })
    }
}

/// What `agent.json` holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SavedAgent {
    pub method: String,
    pub encoder: EncoderSpec,
    pub policies: TaskPolicies,
}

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
    crate::rollout::derive_seed(seed, u64::MAX, 0xE7A1)
}

/// Fits the baseline's representation (if any) on `data`.
pub fn baseline_encoder(baseline: Baseline, data: &Dataset, rl: &RlConfig) -> Option<EncoderSpec> {
    match baseline {
        Baseline::Pca => Some(EncoderSpec::Pca(Pca::fit(data.observations.view(), rl.pca_components))),
        Baseline::Raw => Some(EncoderSpec::Raw { n_inputs: data.observation_len() }),
        Baseline::TruePosition => Some(EncoderSpec::TruePosition),
        Baseline::Random | Baseline::Oracle => None,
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

/// Runs a baseline end to end and writes `eval.json` (and `agent.json` for learned policies)
/// into `out`.
pub fn run_baseline(
    baseline: Baseline,
    data: &Dataset,
    env: &EnvConfig,
    rl: &RlConfig,
    seed: u64,
    out: &Path,
) -> Result<RlReport> {
    let name = serde_json::to_value(baseline).expect("serialises").as_str().unwrap_or("baseline").to_string();
    let report = match baseline_encoder(baseline, data, rl) {
        Some(spec) => {
            // A baseline is never a checkpoint: no Burn device is involved.
            let encoder = spec.build(out, &mtlrp_model::ndarray_device())?;
            let mut report = learn_and_save(&name, encoder.as_ref(), spec.clone(), data, env, rl, seed, out)?;
            if let EncoderSpec::Pca(pca) = &spec {
                report.explained_variance = Some(pca.explained_variance_ratio.sum());
            }
            report
        }
        None if baseline == Baseline::Random => {
            evaluate_fixed(&name, &mut RandomPolicy { n_actions: env.velocities.len() }, data, env, rl, seed)
        }
        None => evaluate_fixed(&name, &mut OraclePolicy::new(env), data, env, rl, seed),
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
        super::write_velocity_profile(&out.join("velocity-along-lap.png"), &agent, env)?;
    }
    write_json(&out.join("agent.json"), &SavedAgent { method: name.to_string(), encoder: spec, policies })?;
    Ok(report)
}

/// Loads `agent.json`.
pub fn load_agent(path: &Path) -> Result<SavedAgent> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    serde_json::from_str(&text).map_err(|e| Error::ConfigParse { path: PathBuf::from(path), message: e.to_string() })
}

pub fn write_json(path: &Path, value: &impl Serialize) -> Result<()> {
    let text = serde_json::to_string_pretty(value).expect("results serialise");
    crate::atomic::write_text(path, &(text + "\n"))
}
