//! One method × one repetition of the learning-curve protocol (paper §5.1), resumable.
//!
//! Start with no data; each round collects one episode per task, ε-greedy around the current
//! agent (uniformly random before the first one); every `retrain_every` rounds (and after the
//! last) the representation is relearnt from all data so far, the policies are relearnt, and
//! the agent is evaluated greedily — one row of results per such stage.
//!
//! Every finished stage is on disk before the next begins: `data-rN.npz` (the rows collected
//! since the previous stage), `agent-rN/` (encoder checkpoint and policies) and, written last
//! and atomically, `state.json` naming round N. A run killed at any point resumes from the last `state.json`; since every
//! episode, training and evaluation is seeded from (repetition, round), the resumed run's
//! results equal an uninterrupted run's.

use burn::tensor::Device;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::config::{Config, EncoderKind, Method};
use crate::dataset::{Dataset, DatasetBuilder};
use crate::error::{Error, Result};
use crate::io::{read_json, write_json};
use crate::representation::checkpoint;
use crate::representation::inspect::gate_report;
use crate::representation::learned::LearnedEncoder;
use crate::representation::position_fit::{min_position_r2, task_fits, TaskFit};
use crate::representation::training::{meta_for, train_encoder};
use crate::representation::{EncoderInput, StateEncoder};
use crate::rl::learn::{evaluate_fixed, fitted_representation, fixed_policy, learn_and_evaluate};
use crate::rl::saved::{load_agent, EncoderSpec, SavedAgent};
use crate::rl::{evaluate, Agent, TaskPolicies};
use crate::sim::env::SlotCarEnv;
use crate::sim::policy::{EpsilonGreedy, Policy, RandomPolicy};
use crate::sim::rollout::run_episode;
use crate::stats::derive_seed;

/// One row of results: a method's agent after a stage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageRow {
    pub method: String,
    pub repetition: usize,
    pub round: usize,
    /// d: training samples (rows) so far.
    pub samples: usize,
    /// Mean greedy test reward per task, then over all tasks.
    pub reward_per_task: Vec<f64>,
    pub reward: f64,
    pub crash_rate: f64,
    /// MT-LRP only: gate purity against the true tasks, mean χ entropy (nats), gates used.
    pub purity: Option<f64>,
    pub entropy: Option<f64>,
    pub gates_used: Option<usize>,
    /// MT-LRP and LRP only: per task, the R² of the controlled car's position from the states
    /// and the largest R² of an uncontrolled car's (see `representation::position_fit`), and
    /// the smallest position R² over the tasks.
    #[serde(default)]
    pub position_r2: Vec<f64>,
    #[serde(default)]
    pub distractor_r2: Vec<f64>,
    #[serde(default)]
    pub min_position_r2: Option<f64>,
    /// At the last stage only: the mean greedy reward per task, then overall, over
    /// `rl.final_test_episodes_per_task` further test episodes per task (a low-noise figure
    /// beside the paper's one episode per task).
    #[serde(default)]
    pub final_reward_per_task: Vec<f64>,
    #[serde(default)]
    pub final_reward: Option<f64>,
    pub train_seconds: f64,
    pub rl_seconds: f64,
}

/// `state.json`: what a job has finished.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
struct JobState {
    round: usize,
    finished: bool,
    rows: Vec<StageRow>,
}

/// A method and a repetition.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Job {
    pub method: Method,
    pub repetition: usize,
}

impl Job {
    pub fn dir(&self, out: &Path) -> PathBuf {
        out.join("jobs").join(self.method.to_string()).join(format!("rep{:02}", self.repetition))
    }

    /// Seed of this repetition; shared by all methods, so that they meet the same episodes.
    fn seed(&self, cfg: &Config) -> u64 {
        derive_seed(cfg.experiment.seed, self.repetition as u64, 0x5EED)
    }
}

/// The rounds after which `cfg`'s protocol relearns and evaluates.
pub fn stage_rounds(cfg: &Config) -> Vec<usize> {
    let (last, every) = (cfg.experiment.episodes_per_task, cfg.experiment.retrain_every.max(1));
    (1..=last).filter(|r| r % every == 0 || *r == last).collect()
}

/// The acting agent between stages: a representation with its policies.
struct Current {
    encoder: Box<dyn StateEncoder>,
    policies: TaskPolicies,
}

/// Runs (or resumes) `job`, training encoders on `device`; calls `on_stage` for every stage it
/// finishes now.
pub fn run_job(
    cfg: &Config,
    job: Job,
    out: &Path,
    device: &Device,
    mut on_stage: impl FnMut(&StageRow),
) -> Result<Vec<StageRow>> {
    let dir = job.dir(out);
    let state_path = dir.join("state.json");
    let mut state = read_state(&state_path)?;
    if state.finished {
        return Ok(state.rows);
    }
    let (mut builder, mut current) = restore(&dir, &state, device)?;
    let mut env = SlotCarEnv::new(&cfg.env);
    let tasks = env.n_tasks();
    let seed = job.seed(cfg);
    let stages = stage_rounds(cfg);
    for round in state.round + 1..=cfg.experiment.episodes_per_task {
        collect_round(cfg, &mut env, current.as_ref(), &mut builder, seed, round, tasks);
        if !stages.contains(&round) {
            continue;
        }
        let data = builder.snapshot();
        let (row, next) = stage(cfg, job, &data, round, &dir, device)?;
        let since_last_stage = state.rows.last().map_or(0, |r| r.samples);
        builder.snapshot_from(since_last_stage).write_npz(&dir.join(format!("data-r{round}.npz")))?;
        state.rows.push(row.clone());
        state.round = round;
        state.finished = round == cfg.experiment.episodes_per_task;
        write_json(&state_path, &state)?;
        remove_older_than(&dir, round);
        on_stage(&row);
        current = next;
    }
    if !state.finished {
        state.finished = true;
        write_json(&state_path, &state)?;
    }
    Ok(state.rows)
}

/// All data a job has collected up to its last finished stage.
pub fn collected_data(job_dir: &Path) -> Result<Dataset> {
    let state = read_state(&job_dir.join("state.json"))?;
    Ok(restore_data(job_dir, &state)?.snapshot())
}

fn read_state(path: &Path) -> Result<JobState> {
    if !path.exists() {
        return Ok(JobState::default());
    }
    read_json(path)
}

/// The data of every finished stage and the agent of the last one (none before the first).
fn restore(dir: &Path, state: &JobState, device: &Device) -> Result<(DatasetBuilder, Option<Current>)> {
    let builder = restore_data(dir, state)?;
    let Some(round) = state.rows.last().map(|r| r.round) else { return Ok((builder, None)) };
    let agent_dir = dir.join(format!("agent-r{round}"));
    let current = if agent_dir.exists() {
        let saved = load_agent(&agent_dir.join("agent.json"))?;
        Some(Current { encoder: saved.encoder.build(&agent_dir, device)?, policies: saved.policies })
    } else {
        None
    };
    Ok((builder, current))
}

/// The rows of every finished stage, in order.
fn restore_data(dir: &Path, state: &JobState) -> Result<DatasetBuilder> {
    let mut builder = DatasetBuilder::default();
    for stage_round in state.rows.iter().map(|r| r.round) {
        let data_path = dir.join(format!("data-r{stage_round}.npz"));
        if !builder.append(&Dataset::read_npz(&data_path)?) {
            return Err(Error::dataset(&data_path, "positions", "an experiment's data must keep its ground truth"));
        }
    }
    Ok(builder)
}

fn collect_round(
    cfg: &Config,
    env: &mut SlotCarEnv,
    current: Option<&Current>,
    builder: &mut DatasetBuilder,
    seed: u64,
    round: usize,
    tasks: usize,
) {
    let n_actions = env.n_actions();
    let mut explorer: Box<dyn Policy + '_> = match current {
        Some(c) => Box::new(EpsilonGreedy {
            inner: Agent { encoder: c.encoder.as_ref(), policies: &c.policies },
            epsilon: cfg.collect.epsilon,
            n_actions,
        }),
        None => Box::new(RandomPolicy { n_actions }),
    };
    for task in 0..tasks {
        let index = ((round - 1) * tasks + task) as u64;
        run_episode(env, explorer.as_mut(), task, seed, index, Some(builder));
    }
}

/// Relearns the representation and the policies on `data` and evaluates them.
fn stage(
    cfg: &Config,
    job: Job,
    data: &Dataset,
    round: usize,
    dir: &Path,
    device: &Device,
) -> Result<(StageRow, Option<Current>)> {
    let seed = derive_seed(job.seed(cfg), round as u64, 2);
    let agent_dir = dir.join(format!("agent-r{round}"));
    let started = Instant::now();
    let (spec, diagnostics) = if job.method.trains_encoder() {
        let (spec, diagnostics) = train_stage(cfg, job.method, data, seed, &agent_dir, device)?;
        (Some(spec), diagnostics)
    } else {
        (fitted_representation(job.method, data), Diagnostics::default())
    };
    let train_seconds = started.elapsed().as_secs_f64();
    let started = Instant::now();
    let name = job.method.to_string();
    let eval_seed = derive_seed(seed, 0, 3);
    let final_episodes =
        if round == cfg.experiment.episodes_per_task { cfg.rl.final_test_episodes_per_task } else { 0 };
    let final_evaluation = |policy: &mut dyn Policy| {
        (final_episodes > 0).then(|| evaluate(&cfg.env, policy, final_episodes, derive_seed(seed, 0, 4)))
    };
    let (report, final_eval, current) = match spec {
        Some(spec) => {
            let encoder = spec.build(&agent_dir, device)?;
            let (policies, report) = learn_and_evaluate(&name, encoder.as_ref(), data, &cfg.env, &cfg.rl, eval_seed)?;
            let final_eval = final_evaluation(&mut Agent { encoder: encoder.as_ref(), policies: &policies });
            let saved = SavedAgent { method: name.clone(), encoder: spec, policies: policies.clone() };
            write_json(&agent_dir.join("agent.json"), &saved)?;
            (report, final_eval, Some(Current { encoder, policies }))
        }
        None => {
            let mut policy = fixed_policy(job.method, &cfg.env).expect("a method without a representation acts fixed");
            let report = evaluate_fixed(&name, policy.as_mut(), data, &cfg.env, &cfg.rl, eval_seed);
            (report, final_evaluation(policy.as_mut()), None)
        }
    };
    let e = &report.evaluation;
    let fits = &diagnostics.fits;
    let row = StageRow {
        method: name,
        repetition: job.repetition,
        round,
        samples: data.len(),
        reward_per_task: e.per_task.clone(),
        reward: e.overall.mean_reward,
        crash_rate: e.overall.crash_rate,
        purity: diagnostics.gates.map(|g| g.0),
        entropy: diagnostics.gates.map(|g| g.1),
        gates_used: diagnostics.gates.map(|g| g.2),
        position_r2: fits.iter().map(|f| f.position_r2).collect(),
        distractor_r2: fits.iter().map(|f| f.worst_distractor()).collect(),
        min_position_r2: (!fits.is_empty()).then(|| min_position_r2(fits)),
        final_reward_per_task: final_eval.as_ref().map_or_else(Vec::new, |f| f.per_task.clone()),
        final_reward: final_eval.map(|f| f.overall.mean_reward),
        train_seconds,
        rl_seconds: started.elapsed().as_secs_f64(),
    };
    Ok((row, current))
}

/// (purity, mean χ entropy in nats, gates used) of an MT-LRP gate on the data.
type GateStats = (f64, f64, usize);

/// What is measured of a trained encoder on the data it learned from: its gate (MT-LRP) and
/// how well its states give each task's car.
#[derive(Debug, Default)]
struct Diagnostics {
    gates: Option<GateStats>,
    fits: Vec<TaskFit>,
}

/// Trains MT-LRP or LRP on all data so far into `agent_dir/encoder`, and measures it.
fn train_stage(
    cfg: &Config,
    method: Method,
    data: &Dataset,
    seed: u64,
    agent_dir: &Path,
    device: &Device,
) -> Result<(EncoderSpec, Diagnostics)> {
    let mut cfg = cfg.clone();
    // The protocol relearns from all data so far: no episodes are held out.
    cfg.train.validation_fraction = 0.0;
    let kind = match method {
        Method::Mtlrp(tc) => {
            cfg.loss.task_coherence = tc;
            EncoderKind::Mtlrp
        }
        Method::Lrp(m) => {
            cfg.model.lrp_state_dim = m;
            EncoderKind::Lrp
        }
        _ => unreachable!("only MT-LRP and LRP train an encoder"),
    };
    cfg.model.method = kind;
    let trained = train_encoder(&cfg, kind, data, seed, device, &mut mtlrp_model::Silent)?;
    let ckpt = agent_dir.join("encoder");
    checkpoint::save(&ckpt, &trained.best.encoder, &meta_for(&trained, kind, data, seed), &cfg)?;
    // Judge (and act with) the encoder as reloaded from disk, so a resumed run has the same bits.
    let learned = LearnedEncoder::load(&ckpt, device)?;
    let (states, chi) = learned.states_and_gates(EncoderInput::of_dataset(data))?;
    let truth = data.ground_truth.as_ref().expect("an experiment's data keep their ground truth");
    let gates = (kind == EncoderKind::Mtlrp).then(|| {
        let m = gate_report(&chi, &truth.tasks.to_vec()).metrics;
        (m.purity, m.mean_entropy_nats, m.gates_used)
    });
    Ok((
        EncoderSpec::Checkpoint { path: PathBuf::from("encoder") },
        Diagnostics { gates, fits: task_fits(&states, truth) },
    ))
}

/// Deletes the agents of stages before `round` (they are no longer needed to resume).
fn remove_older_than(dir: &Path, round: usize) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let stage_round = name.strip_prefix("agent-r").and_then(|r| r.parse::<usize>().ok());
        if stage_round.is_some_and(|r| r < round) {
            let path = entry.path();
            // Leftovers cost only disk space; failing to remove them is not an error.
            let _ = if path.is_dir() { std::fs::remove_dir_all(&path) } else { std::fs::remove_file(&path) };
        }
    }
}
