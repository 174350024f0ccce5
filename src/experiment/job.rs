//! The learning-curve protocol (paper §5.1) for jobs (a method's repetition each), resumable.
//!
//! Each repetition starts with no data; each round collects one episode per task, ε-greedy
//! around the current agent (uniformly random before the first one); every `retrain_every`
//! rounds (and after the last) the representation is relearnt from all data so far, the
//! policies are relearnt, and the agent is evaluated greedily — one row of results per such
//! stage. The jobs of a run go from stage to stage together, so that their encoders of a stage
//! train as populations ([`run_jobs`]).
//!
//! Every finished stage of a repetition is on disk before its next begins: `data-rN.npz` (the
//! rows collected since the previous stage), `agent-rN/` (encoder checkpoint and policies) and,
//! written last and atomically, `state.json` naming round N. A run killed at any point resumes
//! from each repetition's last `state.json`; since every episode, training and evaluation is
//! seeded from (repetition, round), and a member of a population trains to the same bits
//! whatever it trains with, the resumed run's results equal an uninterrupted run's.

use burn::tensor::Device;
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::time::Instant;

use rayon::prelude::*;

use crate::config::{Config, EncoderKind, EnvConfig, Method};
use crate::dataset::{Dataset, DatasetBuilder, GroundTruthArrays};
use crate::error::{Error, Result};
use crate::experiment::profile::{PopulationTime, RoundProfile};
use crate::io::{read_json, write_json};
use crate::representation::checkpoint;
use crate::representation::inspect::gate_report;
use crate::representation::learned::LearnedEncoder;
use crate::representation::position_fit::{affine_fits, min_position_r2, AffineFit};
use crate::representation::training::{meta_for, train_encoders, EncoderTraining};
use crate::representation::{EncoderInput, StateEncoder};
use crate::rl::learn::{evaluate_fixed, fitted_representation, fixed_policy, learn_and_evaluate};
use crate::rl::saved::{load_agent, EncoderSpec, SavedAgent};
use crate::rl::{evaluate, Agent, TaskPolicies};
use crate::sim::env::SlotCarEnv;
use crate::sim::policy::{EpsilonGreedy, Policy, RandomPolicy};
use crate::sim::rollout::run_episode;
use crate::stats::derive_seed;
use mtlrp_model::{Backend, Encoder};

/// One row of results: a method's agent after a stage.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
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

/// A method and a repetition of one experiment (its config and output folder): the unit that
/// shards are dealt (see [`super::shard`]). It writes only inside [`Job::dir`].
#[derive(Debug, Clone, Copy)]
pub struct ExperimentJob<'a> {
    pub cfg: &'a Config,
    pub out: &'a Path,
    pub job: Job,
}

impl ExperimentJob<'_> {
    pub fn dir(&self) -> PathBuf {
        self.job.dir(self.out)
    }

    /// The stages this job has still to run, as its folder says.
    pub fn pending_stages(&self) -> Result<usize> {
        let state = job_state(self)?;
        let rounds = stage_rounds(self.cfg);
        Ok(if state.finished { 0 } else { rounds.iter().filter(|&&r| r > state.round).count() })
    }
}

/// Every job of the experiment `cfg` in `out`, methods in the config's order, then repetitions:
/// the order of its results.
pub fn experiment_jobs<'a>(cfg: &'a Config, out: &'a Path) -> Vec<ExperimentJob<'a>> {
    let e = &cfg.experiment;
    e.methods
        .iter()
        .flat_map(|&method| (0..e.repetitions).map(move |repetition| Job { method, repetition }))
        .map(|job| ExperimentJob { cfg, out, job })
        .collect()
}

/// The rows of every job of the experiment `cfg` in `out`, in [`experiment_jobs`] order, and
/// the folders of the jobs that have not finished (whose rows so far are included).
pub fn experiment_rows(cfg: &Config, out: &Path) -> Result<(Vec<StageRow>, Vec<PathBuf>)> {
    let (mut rows, mut unfinished) = (Vec::new(), Vec::new());
    for job in experiment_jobs(cfg, out) {
        let mut state = job_state(&job)?;
        if !state.finished {
            unfinished.push(job.dir());
        }
        rows.append(&mut state.rows);
    }
    Ok((rows, unfinished))
}

/// A repetition of a method while it runs: what it has finished and what it acts with.
struct Repetition<'a> {
    cfg: &'a Config,
    job: Job,
    dir: PathBuf,
    state: JobState,
    builder: DatasetBuilder,
    current: Option<Current>,
    env: SlotCarEnv,
}

impl<'a> Repetition<'a> {
    /// The job as its folder left it (nothing finished in a new folder).
    fn resume(job: ExperimentJob<'a>, device: &Device) -> Result<Self> {
        let state = job_state(&job)?;
        let (cfg, dir, job) = (job.cfg, job.dir(), job.job);
        // A kill during the removal of the stages before the last one leaves part of them:
        // finish it (found by the kill-point test).
        if let Some(last) = state.rows.last() {
            remove_older_than(&dir, last.round);
        }
        let env = SlotCarEnv::new(&cfg.env);
        let (builder, current) = if state.finished {
            Default::default()
        } else {
            let shape = Some((env.observation_len(), cfg.env.n_cars - 1));
            restore(&dir, &state, &cfg.env, shape, job.method.learns(), device)?
        };
        Ok(Self { cfg, job, dir, state, builder, current, env })
    }

    /// Whether the stage at `round` is this repetition's and still to do.
    fn is_due(&self, round: usize) -> bool {
        !self.state.finished && self.state.round < round && stage_rounds(self.cfg).contains(&round)
    }

    /// Collects the episodes of every round after the last finished stage up to `round`.
    fn collect_until(&mut self, round: usize) {
        let (seed, tasks) = (self.job.seed(self.cfg), self.env.n_tasks());
        for r in self.state.round + 1..=round {
            collect_round(self.cfg, &mut self.env, self.current.as_ref(), &mut self.builder, seed, r, tasks);
        }
    }

    /// Learns and evaluates the stage at `round` on `data` (the encoder, if any, trained
    /// into `agent-rN/encoder` already, in `train_seconds`) and writes it down.
    fn finish_stage(&mut self, round: usize, data: &Dataset, train_seconds: f64, device: &Device) -> Result<StageRow> {
        let (row, next) = stage(self.cfg, self.job, data, round, &self.dir, train_seconds, device)?;
        let since_last_stage = self.state.rows.last().map_or(0, |r| r.samples);
        self.builder.snapshot_from(since_last_stage).write_npz(&self.dir.join(format!("data-r{round}.npz")))?;
        self.state.rows.push(row.clone());
        self.state.round = round;
        self.state.finished = round == self.cfg.experiment.episodes_per_task;
        write_json(&self.dir.join("state.json"), &self.state)?;
        remove_older_than(&self.dir, round);
        self.current = next;
        Ok(row)
    }

    /// Whether this repetition's next encoder training starts warm: `experiment.warm_start`
    /// and a stage before it, whose kept encoder is on disk.
    fn warm_starts(&self) -> bool {
        self.cfg.experiment.warm_start && !self.state.rows.is_empty()
    }

    /// The previous stage's kept encoder, as reloaded from its checkpoint (an uninterrupted
    /// run and a resumed one start from the same bits), where the next training starts warm.
    fn warm_start(&self, device: &Device) -> Result<Option<Encoder>> {
        let Some(last) = self.state.rows.last().filter(|_| self.warm_starts()) else { return Ok(None) };
        let path = self.dir.join(format!("agent-r{}", last.round)).join("encoder");
        Ok(Some(LearnedEncoder::load(&path, device)?.encoder().clone()))
    }

    /// What this repetition's encoder training shares with others it can train with as one
    /// population: the encoder's shape and the training settings (not the loss weights).
    fn training_key(&self, n_inputs: usize) -> String {
        let (cfg, kind) = stage_config(self.cfg, self.job.method, self.warm_starts());
        let shape = serde_json::to_string(&cfg.model.encoder(kind, n_inputs)).expect("configs serialise");
        let train = serde_json::to_string(&cfg.train).expect("configs serialise");
        format!("{shape} {train} {}", cfg.loss.to_model().norm_epsilon)
    }
}

/// Runs (or resumes) `jobs` (methods and repetitions of one or several experiments), stage by
/// stage, training encoders on `device` (of `backend`, which decides how far populations are
/// split over the worker threads: [`split_for_threads`]); calls `on_stage` for every stage a
/// job finishes now. The rows are in each job's `state.json` (see [`experiment_rows`]).
///
/// All jobs go through the stage rounds together. At each, the due ones collect their episodes
/// and learn their policies in parallel, and their encoders train as populations
/// (`mtlrp_model::train_restarts_together`): one per encoder shape and training settings, so
/// the repetitions of a method, the MT-LRP variants of Fig. 7 and the points of a loss-weight
/// sweep each share a graph. A member's result does not depend on what it trains with, so a
/// resumed run, whose jobs may stand at different stages, and a shard, which has only some of
/// the jobs, give the same bits as an uninterrupted run of all of them.
pub fn run_jobs(
    jobs: &[ExperimentJob],
    device: &Device,
    backend: Backend,
    on_stage: &(dyn Fn(&StageRow) + Sync),
    on_round: &mut dyn FnMut(&RoundProfile) -> Result<()>,
) -> Result<()> {
    let mut reps = jobs.iter().map(|&job| Repetition::resume(job, device)).collect::<Result<Vec<_>>>()?;
    let rounds: BTreeSet<usize> = jobs.iter().flat_map(|j| stage_rounds(j.cfg)).collect();
    for round in rounds {
        let mut due: Vec<&mut Repetition> = reps.iter_mut().filter(|r| r.is_due(round)).collect();
        if due.is_empty() {
            continue;
        }
        let mut profile = RoundProfile { round, threads: rayon::current_num_threads(), ..RoundProfile::default() };
        let started = Instant::now();
        due.par_iter_mut().for_each(|rep| rep.collect_until(round));
        let data: Vec<Dataset> = due.iter().map(|rep| rep.builder.snapshot()).collect();
        profile.collect = started.elapsed().as_secs_f64();
        let started = Instant::now();
        let (train_seconds, populations) = train_stage_populations(&due, &data, round, device, backend)?;
        (profile.train_wall, profile.populations) = (started.elapsed().as_secs_f64(), populations);
        let started = Instant::now();
        due.par_iter_mut()
            .zip(&data)
            .zip(train_seconds)
            .map(|((rep, data), seconds)| {
                let row = rep.finish_stage(round, data, seconds, device)?;
                on_stage(&row);
                Ok(())
            })
            .collect::<Result<Vec<()>>>()?;
        profile.policies = started.elapsed().as_secs_f64();
        on_round(&profile)?;
    }
    Ok(())
}

/// Trains the encoders of the due repetitions that have one (MT-LRP, LRP) on their `data`,
/// as populations of one [`Repetition::training_key`] each (see [`split_for_threads`]), side
/// by side. Returns each repetition's share of its population's wall time (0 for those
/// without an encoder), and each population's time.
fn train_stage_populations(
    due: &[&mut Repetition],
    data: &[Dataset],
    round: usize,
    device: &Device,
    backend: Backend,
) -> Result<(Vec<f64>, Vec<PopulationTime>)> {
    let mut by_key: Vec<(String, Vec<usize>)> = Vec::new();
    for (i, rep) in due.iter().enumerate().filter(|(_, rep)| rep.job.method.trains_encoder()) {
        let key = rep.training_key(data[i].observation_len());
        match by_key.iter_mut().find(|(k, _)| *k == key) {
            Some((_, members)) => members.push(i),
            None => by_key.push((key, vec![i])),
        }
    }
    let populations = split_for_threads(by_key, rayon::current_num_threads(), backend.runs_on_cpu());
    let jobs: Vec<Vec<StageTraining>> = populations
        .iter()
        .map(|(_, members)| {
            let job = |i: usize| {
                let (cfg, job, dir, data) = (due[i].cfg, due[i].job, &due[i].dir, &data[i]);
                Ok(StageTraining { cfg, job, dir, data, warm: due[i].warm_start(device)? })
            };
            members.iter().map(|&i| job(i)).collect::<Result<Vec<_>>>()
        })
        .collect::<Result<_>>()?;
    let trained = jobs
        .par_iter()
        .zip(&populations)
        .map(|(jobs, (_, members))| Ok((members, train_stage_encoders(jobs, round, device)?)))
        .collect::<Result<Vec<_>>>()?;
    let mut seconds = vec![0.0; due.len()];
    let mut times = Vec::with_capacity(trained.len());
    for (members, time) in trained {
        let share = time.seconds / members.len() as f64;
        members.iter().for_each(|&i| seconds[i] = share);
        times.push(time);
    }
    Ok((seconds, times))
}

/// Splits each key's repetitions into up to one population per worker thread, in balanced
/// shares, interleaved (the first share of every key, then the second, ...) so that rayon's
/// halving gives each thread a share of every key. A share holds at least [`MIN_SHARE`]
/// repetitions, unless `fill_threads` (a CPU backend) and the shares so formed would leave
/// threads without a population: then each key gets about its part of the threads, in
/// proportion to its repetitions, down to one repetition a population. One population per key
/// left a core idle once the cheaper key (LRP) had finished: the machine was 88 % busy in a
/// Fig. 5 run, and a stage of MT-LRP and LRP-4 took 0.90 of the time split (README, "Where the
/// time goes"). A member trains to the same bits in any population, so the split changes no
/// result.
fn split_for_threads(
    by_key: Vec<(String, Vec<usize>)>,
    threads: usize,
    fill_threads: bool,
) -> Vec<(String, Vec<usize>)> {
    let threads = threads.max(1);
    let total: usize = by_key.iter().map(|(_, members)| members.len()).sum();
    let shares: Vec<Vec<(String, Vec<usize>)>> = by_key
        .into_iter()
        .map(|(key, members)| {
            let its_threads = if fill_threads { (threads * members.len()).div_ceil(total) } else { 1 };
            let n = (members.len() / MIN_SHARE).max(its_threads).clamp(1, threads.min(members.len()));
            let bound = |t: usize| members.len() * t / n;
            (0..n).map(|t| (key.clone(), members[bound(t)..bound(t + 1)].to_vec())).collect()
        })
        .collect();
    let most = shares.iter().map(Vec::len).max().unwrap_or(0);
    (0..most).flat_map(|s| shares.iter().filter_map(move |key| key.get(s).cloned())).collect()
}

/// The fewest repetitions a population of a stage is split to, unless threads of a CPU backend
/// would idle (see [`split_for_threads`]). Fewer members pay Burn's cost per operation for
/// fewer of them (it is amortised up to about 8, README, Populations), and on a GPU many small
/// populations would only queue on one device; 4 still splits a figure's 10 repetitions in two
/// for two cores.
const MIN_SHARE: usize = 4;

/// All data a job has collected up to its last finished stage.
pub fn collected_data(job_dir: &Path) -> Result<Dataset> {
    let state = read_state(&job_dir.join("state.json"))?;
    Ok(restore_data(job_dir, &state, DatasetBuilder::default(), None)?.snapshot())
}

/// `state.json` at `path`; nothing finished where there is none.
fn read_state(path: &Path) -> Result<JobState> {
    if !path.exists() {
        return Ok(JobState::default());
    }
    read_json(path)
}

/// The `state.json` of `job`, refused with exit 2 where its config could not have written it.
fn job_state(job: &ExperimentJob) -> Result<JobState> {
    let path = job.dir().join("state.json");
    let state = read_state(&path)?;
    match state.problem(job.cfg, job.job) {
        None => Ok(state),
        Some(problem) => Err(Error::Json {
            path,
            message: format!("{problem}: the job's state is damaged; delete its folder to run it again"),
        }),
    }
}

impl JobState {
    /// What makes this state one that `cfg`'s run of `job` cannot have written, if anything.
    fn problem(&self, cfg: &Config, job: Job) -> Option<String> {
        let stages = stage_rounds(cfg);
        let done: Vec<usize> = stages.iter().copied().take_while(|&r| r <= self.round).collect();
        let rounds: Vec<usize> = self.rows.iter().map(|r| r.round).collect();
        let last = cfg.experiment.episodes_per_task;
        if self.round != 0 && !stages.contains(&self.round) {
            Some(format!("round {} is not one of its config's stage rounds ({stages:?})", self.round))
        } else if rounds != done {
            Some(format!("it holds the rows of rounds {rounds:?}, but round {} means those of {done:?}", self.round))
        } else if self.finished != (self.round == last) {
            Some(format!("`finished` is {} at round {} of {last}", self.finished, self.round))
        } else {
            let (method, repetition) = (job.method.to_string(), job.repetition);
            let other = self.rows.iter().find(|r| r.method != method || r.repetition != repetition)?;
            Some(format!(
                "it holds a row of {} repetition {}, not of {method} repetition {repetition}",
                other.method, other.repetition
            ))
        }
    }
}

/// The data of every finished stage and the agent of the last one (none before the first).
/// `shape` is the env's observation width and distractor count, which the data must have.
fn restore(
    dir: &Path,
    state: &JobState,
    env: &EnvConfig,
    shape: Option<(usize, usize)>,
    learns: bool,
    device: &Device,
) -> Result<(DatasetBuilder, Option<Current>)> {
    let builder = restore_data(dir, state, DatasetBuilder::in_scenario(env), shape)?;
    let Some(round) = state.rows.last().map(|r| r.round) else { return Ok((builder, None)) };
    let agent_dir = dir.join(format!("agent-r{round}"));
    let current = if agent_dir.exists() {
        let saved = load_agent(&agent_dir.join("agent.json"))?;
        Some(Current { encoder: saved.encoder.build(&agent_dir, device)?, policies: saved.policies })
    } else if learns {
        let message = format!(
            "names round {round} finished, but its agent ({}) is missing; delete the job's folder to run it again",
            agent_dir.display()
        );
        return Err(Error::Json { path: dir.join("state.json"), message });
    } else {
        None
    };
    Ok((builder, current))
}

/// The rows of every finished stage, in order, appended to `builder`: as many as `state.json`
/// counts, and where `shape` is given, of the env's observation width and distractor count.
fn restore_data(
    dir: &Path,
    state: &JobState,
    mut builder: DatasetBuilder,
    shape: Option<(usize, usize)>,
) -> Result<DatasetBuilder> {
    for row in &state.rows {
        let data_path = dir.join(format!("data-r{}.npz", row.round));
        let data = Dataset::read_npz(&data_path)?;
        let distractors = data.ground_truth.as_ref().map_or(0, GroundTruthArrays::n_distractors);
        if let Some((width, others)) = shape.filter(|&s| s != (data.observation_len(), distractors)) {
            let message = format!(
                "observations {} wide with {distractors} other cars, but the config's env makes {width} wide with {others}; \
                 delete the job's folder to run it again",
                data.observation_len()
            );
            return Err(Error::dataset(&data_path, "observations", message));
        }
        if !builder.append(&data) {
            return Err(Error::dataset(&data_path, "positions", "an experiment's data must keep its ground truth"));
        }
        if builder.len() != row.samples {
            let message = format!(
                "state.json counts {} rows up to round {}, its data hold {}; delete the job's folder to run it again",
                row.samples,
                row.round,
                builder.len()
            );
            return Err(Error::dataset(&data_path, "observations", message));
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

/// The seed of a repetition's stage at `round`: its encoder's training, its policies and
/// its evaluation derive from it.
fn stage_seed(cfg: &Config, job: Job, round: usize) -> u64 {
    derive_seed(job.seed(cfg), round as u64, 2)
}

/// Learns the policies on `data` — with the encoder trained into `agent-rN/encoder` (MT-LRP,
/// LRP) or the representation fitted here — and evaluates them.
fn stage(
    cfg: &Config,
    job: Job,
    data: &Dataset,
    round: usize,
    dir: &Path,
    train_seconds: f64,
    device: &Device,
) -> Result<(StageRow, Option<Current>)> {
    let seed = stage_seed(cfg, job, round);
    let agent_dir = dir.join(format!("agent-r{round}"));
    let started = Instant::now();
    let (spec, diagnostics) = if job.method.trains_encoder() {
        let (spec, diagnostics) = judge_encoder(job.method, data, &agent_dir, device)?;
        (Some(spec), diagnostics)
    } else {
        (fitted_representation(job.method, data)?, Diagnostics::default())
    };
    let train_seconds = train_seconds + started.elapsed().as_secs_f64();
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
    fits: Vec<AffineFit>,
}

/// The config `method` trains its encoder with in the protocol, and the encoder's kind.
fn stage_config(cfg: &Config, method: Method, warm: bool) -> (Config, EncoderKind) {
    let mut cfg = cfg.clone();
    // The protocol relearns from all data so far: no episodes are held out.
    cfg.train.validation_fraction = 0.0;
    if warm {
        // The previous stage's encoder and one fresh restart, on the shorter budget.
        let share = |n: usize| (n as f64 * cfg.experiment.warm_start_budget).ceil() as usize;
        (cfg.train.epochs, cfg.train.min_steps) = (share(cfg.train.epochs).max(1), share(cfg.train.min_steps));
        cfg.train.restarts = 2;
    }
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
    (cfg, kind)
}

/// One repetition's encoder training at a stage.
struct StageTraining<'a> {
    cfg: &'a Config,
    job: Job,
    dir: &'a Path,
    data: &'a Dataset,
    /// The encoder its first restart starts from (`experiment.warm_start`).
    warm: Option<Encoder>,
}

/// Trains the MT-LRP or LRP encoders of one stage of `jobs` (of one training key: see
/// [`Repetition::training_key`]) as one population, into `agent-rN/encoder` of each job's
/// folder. Returns each job's share of the wall time.
fn train_stage_encoders(jobs: &[StageTraining], round: usize, device: &Device) -> Result<PopulationTime> {
    let started = Instant::now();
    let configs: Vec<(Config, EncoderKind)> =
        jobs.iter().map(|j| stage_config(j.cfg, j.job.method, j.warm.is_some())).collect();
    let inputs: Vec<EncoderTraining> = jobs
        .iter()
        .zip(&configs)
        .map(|(j, (cfg, _))| {
            let seed = stage_seed(j.cfg, j.job, round);
            EncoderTraining { cfg, data: j.data, seed, warm: j.warm.as_ref() }
        })
        .collect();
    let kind = configs[0].1;
    let trained = train_encoders(kind, &inputs, device, &mut mtlrp_model::Silent)?;
    let (mut members, mut steps) = (0, 0);
    for ((j, input), trained) in jobs.iter().zip(&inputs).zip(trained) {
        let trained = trained?;
        members += trained.final_losses.len();
        steps = trained.best.history.iter().map(|e| e.steps).sum();
        let ckpt = j.dir.join(format!("agent-r{round}")).join("encoder");
        let meta = meta_for(&trained, kind, j.data, input.seed);
        checkpoint::save(&ckpt, &trained.best.encoder, &meta, input.cfg)?;
    }
    let method = jobs[0].job.method.to_string();
    Ok(PopulationTime { method, repetitions: jobs.len(), members, steps, seconds: started.elapsed().as_secs_f64() })
}

/// The encoder trained into `agent_dir/encoder`, as the agent names it, and what is measured
/// of it on the data it learned from. It is judged (and acts) as reloaded from disk, so that a
/// resumed run has the same bits.
fn judge_encoder(
    method: Method,
    data: &Dataset,
    agent_dir: &Path,
    device: &Device,
) -> Result<(EncoderSpec, Diagnostics)> {
    let learned = LearnedEncoder::load(&agent_dir.join("encoder"), device)?;
    let (states, chi) = learned.states_and_gates(EncoderInput::of_dataset(data))?;
    let truth = data.ground_truth.as_ref().expect("an experiment's data keep their ground truth");
    let gates = matches!(method, Method::Mtlrp(_)).then(|| {
        let m = gate_report(&chi, &truth.tasks.as_ref().expect("collected data have tasks").to_vec()).metrics;
        (m.purity, m.mean_entropy_nats, m.gates_used)
    });
    Ok((
        EncoderSpec::Checkpoint { path: PathBuf::from("encoder") },
        Diagnostics { gates, fits: affine_fits(&states, truth) },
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

#[cfg(test)]
mod tests {
    use super::split_for_threads;

    #[test]
    fn each_key_is_split_into_a_share_per_thread_and_the_shares_interleave() {
        let key = |k: &str, members: std::ops::Range<usize>| (k.to_string(), members.collect::<Vec<_>>());
        let by_key = vec![key("mtlrp", 0..10), key("lrp", 10..20), key("few", 20..25)];
        let expected =
            vec![key("mtlrp", 0..5), key("lrp", 10..15), key("few", 20..25), key("mtlrp", 5..10), key("lrp", 15..20)];
        for cpu in [false, true] {
            assert_eq!(split_for_threads(by_key.clone(), 2, cpu), expected, "5 repetitions stay one population");
            let many = split_for_threads(vec![key("fig7", 0..40)], 3, cpu);
            assert_eq!(many, vec![key("fig7", 0..13), key("fig7", 13..26), key("fig7", 26..40)], "balanced shares");
            assert_eq!(split_for_threads(by_key.clone(), 1, cpu), by_key, "one thread: one population per key");
            assert_eq!(split_for_threads(by_key.clone(), 0, cpu), by_key, "no thread count: as one thread");
            assert!(split_for_threads(Vec::new(), 4, cpu).is_empty());
        }
        let sizes = |split: Vec<(String, Vec<usize>)>| split.iter().map(|(_, m)| m.len()).collect::<Vec<_>>();
        // On a GPU every share keeps at least 4 repetitions, however many threads there are.
        assert_eq!(sizes(split_for_threads(vec![key("mtlrp", 0..10)], 16, false)), [5, 5]);
        assert_eq!(sizes(split_for_threads(vec![key("mtlrp", 0..4)], 2, false)), [4]);
        // On a CPU idle threads take smaller shares: 4 repetitions on 2 cores, 10 on 16.
        assert_eq!(sizes(split_for_threads(vec![key("mtlrp", 0..4)], 2, true)), [2, 2]);
        assert_eq!(sizes(split_for_threads(vec![key("mtlrp", 0..10)], 16, true)), [1; 10]);
        // Two keys of 10 on 16 cores: 8 threads each, in proportion to their repetitions.
        let two = split_for_threads(vec![key("mtlrp", 0..10), key("lrp", 10..20)], 16, true);
        assert_eq!(two.len(), 16);
        assert_eq!(two.iter().filter(|(k, _)| k == "mtlrp").map(|(_, m)| m.len()).sum::<usize>(), 10);
        assert_eq!(two[0], key("mtlrp", 0..1), "interleaved, the first share of each key first");
        assert_eq!(two[1], key("lrp", 10..11));
    }
}
