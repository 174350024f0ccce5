//! The training loop: seeded minibatches, Adam, per-epoch loss records, and a typed stop when
//! the loss stops being finite.
//!
//! It trains a population (see [`crate::population`]): G groups of K members. Each group is
//! one training, with its own data, its own seed for the validation split, the shuffles and
//! the final loss's batches, and its input normalisation fitted on its training split. Its K
//! members differ in their initial weights (and may differ in their loss weights). Every
//! member's numbers come from ops that compute each member's slice on its own, so a member
//! trains to the same bits whatever else is in its population (`model/tests/it/population.rs`).
//! One encoder is a population of one group of one member ([`crate::restarts::train_new`]).
//! All groups must have the same plan (training and validation transitions, hence steps and
//! epochs), all members the same shape and ε of ‖Δs‖; a member whose loss stops being finite
//! fails on its own ([`TrainError::NonFinite`]) while the others train on.
//!
//! Validation split: by whole episodes, chosen at random from the seed. Transitions of one
//! episode are strongly correlated (consecutive frames), and task coherence is defined by
//! episodes, so a split by transitions would validate on near-copies of training pairs.
//! `floor(validation_fraction · episodes)` episodes are held out, at least one episode always
//! trains, and with fewer than 1 / validation_fraction episodes nothing is held out (the
//! records then have no validation values).
//!
//! Minibatches: each epoch shuffles the training transitions (seeded) and cuts
//! `floor(n / B)` full batches; the < B left over sit out that epoch (a different few each
//! epoch). With fewer than B transitions an epoch is one batch of all of them. Validation
//! uses fixed batches of B cut from one seeded shuffle, so its values are comparable across
//! epochs and with the training loss.

use std::collections::BTreeSet;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use burn::config::Config;
use burn::module::Module;
use burn::optim::{AdamConfig, ModuleOptimizer};
use burn::tensor::Device;
use rand::rngs::StdRng;
use rand::seq::SliceRandom;
use rand::SeedableRng;

use crate::batch::{Batch, GroupRows, Transitions};
use crate::encoder::{Encoder, EncoderConfig};
use crate::first_layer::loss_and_grads;
pub use crate::loss::EpochRecord;
use crate::loss::{evaluate, LossConfig, LossSum, LossValues, LossWeights};
use crate::normalization::NormStats;
use crate::population::Population;
use crate::snapshot::{Progress, Snapshot};

/// Mixed into the seed of the shuffles, so that they do not replay the split's draws.
pub(crate) const SHUFFLE_SEED: u64 = 0x5eed_0fba_7c4e_5a11;
/// Mixed into the seed of the validation batches' fixed order.
pub(crate) const VALIDATION_SEED: u64 = 0x7a11_da7e_5eed_0b17;
/// Mixed into the seed of the final loss's batches.
pub(crate) const FINAL_LOSS_SEED: u64 = 0xf1a1_1055_0b5e_55ed;

/// Optimiser and minibatch settings.
#[derive(Config, Debug, PartialEq)]
pub struct TrainConfig {
    /// Adam's learning rate (paper: 0.005), at the first epoch.
    #[config(default = 0.005)]
    pub learning_rate: f64,
    /// Adam's learning rate at the last epoch: it falls geometrically, epoch by epoch, from
    /// `learning_rate` to this (None: constant, as in the paper). See
    /// [`TrainConfig::learning_rate_at`].
    #[config(default = "None")]
    pub final_learning_rate: Option<f64>,
    /// B, transitions per minibatch (paper: 100).
    #[config(default = 100)]
    pub batch_size: usize,
    /// Passes over the training transitions, at least.
    #[config(default = 10)]
    pub epochs: usize,
    /// Adam steps, at least: training runs `max(epochs, ⌈min_steps / steps per epoch⌉)` epochs,
    /// so that small datasets get as many steps as large ones (0: `epochs` alone).
    #[config(default = 0)]
    pub min_steps: usize,
    /// Seeds the validation split, the shuffles and (in [`crate::restarts::train_new`]) the initial weights.
    #[config(default = 0)]
    pub seed: u64,
    /// Fraction of episodes held out for validation (0 = none).
    #[config(default = 0.1)]
    pub validation_fraction: f64,
    /// Adam's ε. Burn's default is 1e-5; 1e-8 is PyTorch's and Lasagne's (the paper's).
    #[config(default = 1e-8)]
    pub adam_epsilon: f32,
}

impl TrainConfig {
    /// The learning rate of epoch `epoch` (1-based) of `epochs`: `learning_rate` at the
    /// first, `final_learning_rate` at the last, geometric in between. A rate that falls at
    /// the end lets Adam settle instead of leaving the weights as noisy as the first steps
    /// need them to be; being a function of the epoch alone, a resumed training gets the
    /// same rates.
    pub fn learning_rate_at(&self, epoch: usize, epochs: usize) -> f64 {
        match self.final_learning_rate {
            Some(last) if epochs > 1 => {
                let t = (epoch.clamp(1, epochs) - 1) as f64 / (epochs - 1) as f64;
                self.learning_rate * (last / self.learning_rate).powf(t)
            }
            _ => self.learning_rate,
        }
    }
}

/// What a training run will do, told to the observer before the first epoch.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TrainPlan {
    /// Number of epochs.
    pub epochs: usize,
    /// Adam steps per epoch.
    pub steps_per_epoch: usize,
    /// Training transitions.
    pub n_train: usize,
    /// Validation transitions.
    pub n_validation: usize,
}

impl TrainPlan {
    /// The plan of training on `split` with `config`: B = `batch_size` (at most the training
    /// transitions), ⌊n / B⌋ steps per epoch, and enough epochs for `min_steps`.
    pub fn new(split: &Split, config: &TrainConfig) -> Self {
        let n_train = split.train.len();
        let b = config.batch_size.max(1).min(n_train).max(1);
        let steps_per_epoch = n_train / b;
        let epochs = config.epochs.max(config.min_steps.div_ceil(steps_per_epoch.max(1)));
        Self { epochs, steps_per_epoch, n_train, n_validation: split.validation.len() }
    }

    /// The minibatch size B of this plan under `config`.
    pub fn batch_size(&self, config: &TrainConfig) -> usize {
        config.batch_size.max(1).min(self.n_train).max(1)
    }
}

/// Progress reports (the CLI draws a progress bar from them), a way to stop, and the state to
/// resume from. Every method defaults to doing nothing.
pub trait TrainObserver {
    /// Called once, before the first epoch.
    fn on_start(&mut self, _plan: &TrainPlan) {}
    /// Called after every epoch.
    fn on_epoch(&mut self, _record: &EpochRecord) {}
    /// A flag read after every Adam step: once it is set, the training ends there with
    /// [`TrainError::Stopped`] (the unfinished epoch is dropped). A signal handler sets it.
    fn stop_signal(&self) -> Option<&AtomicBool> {
        None
    }
    /// Whether [`Self::on_snapshot`] is wanted: a snapshot copies Adam's state to the host.
    fn wants_snapshots(&self) -> bool {
        false
    }
    /// After every finished epoch of a population's training (when [`Self::wants_snapshots`]):
    /// the state that [`crate::restarts::resume_restarts`] continues from.
    fn on_snapshot(&mut self, _snapshot: crate::snapshot::Snapshot) {}
}

/// An observer that ignores everything.
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;

impl TrainObserver for Silent {}

/// A trained encoder and its learning curve.
#[derive(Debug)]
pub struct Trained {
    /// The encoder after the last epoch (on the autodiff device; `.valid()` drops autodiff).
    pub encoder: Encoder,
    /// One record per epoch.
    pub history: Vec<EpochRecord>,
    /// The loss of the final encoder over the whole training split, in fixed minibatches (see
    /// [`final_loss`]): what restarts are compared by.
    pub final_loss: LossValues,
}

/// Why training stopped without a result.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// The transitions are inconsistent or too few.
    #[error("invalid training data: {0}")]
    InvalidData(String),
    /// The training loss became NaN or infinite.
    #[error("training loss became non-finite in epoch {epoch} ({values:?})")]
    NonFinite {
        /// The epoch in which it happened (1-based).
        epoch: usize,
        /// Mean terms of that epoch.
        values: LossValues,
        /// The encoder at the start of that epoch, the last one with a finite loss.
        last_good: Box<Encoder>,
        /// Records of the epochs that completed.
        history: Vec<EpochRecord>,
    },
    /// The encoder, or one training's restarts together, would exceed the weight bounds of
    /// [`crate::limits`].
    #[error("{0}")]
    TooLarge(String),
    /// [`TrainObserver::stop_signal`] was set.
    #[error("stopped on request after {epochs} finished epochs")]
    Stopped {
        /// Epochs finished before the stop.
        epochs: usize,
    },
}

/// The mean loss terms of `model` over the transitions `indices` of `data`, in minibatches of
/// `b` cut from one fixed shuffle (seeded by `seed`, so every restart of a training is judged
/// on the same batches), with the model's own normalisation: what [`Trained::final_loss`] is
/// for a training of `seed` (the same numbers, bit for bit). Shuffled, because batches in data
/// order would each hold about one episode, where task separation has no pairs to act on.
pub fn final_loss(
    model: &Encoder,
    data: &Transitions,
    indices: &[usize],
    b: usize,
    loss: &LossConfig,
    seed: u64,
) -> LossValues {
    let mut order = indices.to_vec();
    order.shuffle(&mut StdRng::seed_from_u64(seed ^ FINAL_LOSS_SEED));
    let population = Population::stack(std::slice::from_ref(model));
    let device = model.normalization.mean.val().device();
    let weights = LossWeights::new(std::slice::from_ref(loss), model.n_gates(), &device).expect("one member");
    let stats = model.normalization.stats();
    let groups = [(data, &stats)];
    evaluate_all(&population, &groups, &[&order], b, &weights).remove(0)
}

pub(crate) fn check_data(data: &Transitions, n_inputs: usize) -> Result<(), TrainError> {
    data.validate().map_err(TrainError::InvalidData)?;
    if data.n_inputs != n_inputs {
        return Err(TrainError::InvalidData(format!(
            "observations have {} values, the encoder expects {n_inputs}",
            data.n_inputs
        )));
    }
    if data.len() < 2 {
        return Err(TrainError::InvalidData(format!("{} transitions: the pair priors need at least 2", data.len())));
    }
    Ok(())
}

/// One member of a group: its initial weights and its loss.
#[derive(Debug, Clone)]
pub struct Member {
    /// Seeds the Glorot initial weights, as [`EncoderConfig::init`].
    pub init_seed: u64,
    /// Weights to start from instead of the seed's (a warm start, e.g. from the encoder of an
    /// earlier stage): an encoder of the population's shape. Its normalisation is not used;
    /// the member trains on inputs normalised with its group's statistics.
    pub start: Option<Encoder>,
    /// The loss it trains with (members may differ in the weights, not in ε).
    pub loss: LossConfig,
}

impl Member {
    /// A member with the Glorot weights of `init_seed`.
    pub fn seeded(init_seed: u64, loss: LossConfig) -> Self {
        Self { init_seed, start: None, loss }
    }

    /// Its initial weights: the start's, or the seed's (with the identity normalisation).
    fn initial(&self, config: &EncoderConfig, device: &Device) -> Encoder {
        match &self.start {
            Some(start) => start.clone(),
            None => config.init(&NormStats::identity(config.n_inputs()), self.init_seed, device),
        }
    }
}

/// Members that train on the same data with the same minibatches.
#[derive(Debug, Clone)]
pub struct Group<'a> {
    /// The group's transitions.
    pub data: Transitions<'a>,
    /// Seeds the validation split, the shuffles and the final loss's batches (what
    /// [`TrainConfig::seed`] is for one training).
    pub seed: u64,
    /// K members, the same K in every group.
    pub members: Vec<Member>,
}

/// A group's split and normalisation.
struct Prepared {
    split: Split,
    stats: NormStats,
}

/// Trains every member of `groups` as one population on `device` (autodiff is added), with
/// the optimiser and minibatch settings of `train_config` (its seed is unused: each group has
/// its own). Returns one result per member, member r = g·K + k. `Err` when the population
/// cannot be formed: bad data, unequal groups or members' ε; or when
/// the observer stopped it ([`TrainError::Stopped`]).
pub fn train_population(
    config: &EncoderConfig,
    groups: &[Group],
    train_config: &TrainConfig,
    device: &Device,
    observer: &mut dyn TrainObserver,
) -> Result<Vec<Result<Trained, TrainError>>, TrainError> {
    run(config, groups, train_config, device, observer, None)
}

/// [`train_population`] continued from `snapshot`, a snapshot of that same training (same
/// groups, members and settings) after some finished epochs: the result is the one an
/// uninterrupted training gives, bit for bit.
pub fn resume_population(
    config: &EncoderConfig,
    groups: &[Group],
    train_config: &TrainConfig,
    device: &Device,
    observer: &mut dyn TrainObserver,
    snapshot: Snapshot,
) -> Result<Vec<Result<Trained, TrainError>>, TrainError> {
    run(config, groups, train_config, device, observer, Some(snapshot))
}

/// The training loop of [`train_population`], from scratch or from a snapshot.
fn run(
    config: &EncoderConfig,
    groups: &[Group],
    train_config: &TrainConfig,
    device: &Device,
    observer: &mut dyn TrainObserver,
    resume: Option<Snapshot>,
) -> Result<Vec<Result<Trained, TrainError>>, TrainError> {
    let prepared = prepare(config, groups, train_config)?;
    let sources = sources(groups, &prepared);
    let plan = TrainPlan::new(&prepared[0].split, train_config);
    let b = plan.batch_size(train_config);
    let inner = device.clone().inner();
    let device = inner.clone().autodiff();
    let members: Vec<&Member> = groups.iter().flat_map(|g| &g.members).collect();
    let k = groups[0].members.len();
    let stats_of = |r: usize| &prepared[r / k].stats;
    let losses: Vec<LossConfig> = members.iter().map(|m| m.loss.clone()).collect();
    let weights = LossWeights::new(&losses, config.n_gates(), &device)
        .ok_or_else(|| TrainError::InvalidData("the members' loss.norm_epsilon differ".into()))?;
    let eval_weights = LossWeights::new(&losses, config.n_gates(), &inner).expect("checked above");
    let adam = AdamConfig::new().with_epsilon(train_config.adam_epsilon).init();
    let mut state = match resume {
        None => State::new(config, &members, adam, plan.epochs, &device),
        Some(snapshot) => State::resumed(snapshot, &prepared, members.len(), adam, plan.epochs, &device)?,
    };
    observer.on_start(&plan);

    let mut rngs: Vec<StdRng> = groups.iter().map(|g| StdRng::seed_from_u64(g.seed ^ SHUFFLE_SEED)).collect();
    let mut orders: Vec<Vec<usize>> = prepared.iter().map(|p| p.split.train.clone()).collect();
    let shuffle = |orders: &mut [Vec<usize>], rngs: &mut [StdRng]| {
        orders.iter_mut().zip(rngs).for_each(|(order, rng)| order.shuffle(rng))
    };
    // The minibatch orders of the finished epochs, replayed: they follow from the seeds.
    (0..state.epoch).for_each(|_| shuffle(&mut orders, &mut rngs));
    for epoch in state.epoch + 1..=plan.epochs {
        let start = Instant::now();
        let last_good = state.model.clone();
        shuffle(&mut orders, &mut rngs);
        let mut sum = LossSum::default();
        let gather = |j: usize| {
            let rows = group_rows(&sources, |g| &orders[g][j * b..(j + 1) * b]);
            Batch::gather(&rows, &device)
        };
        let (optim, model) = (&mut state.optim, state.model);
        let signal = observer.stop_signal();
        let stop = || signal.is_some_and(|s| s.load(Ordering::Relaxed));
        // On a rayon worker thread burn-ndarray's matmuls run inline (see `crate::train`).
        let lr = train_config.learning_rate_at(epoch, plan.epochs);
        let finished;
        (state.model, finished) = rayon::scope(|_| {
            fold_prefetched(plan.steps_per_epoch, gather, model, stop, |model, batch| {
                let (loss, grads) = loss_and_grads(&model, &batch, &weights);
                sum.add(loss.terms, loss.totals);
                optim.step(lr, model, grads)
            })
        });
        if !finished {
            return Err(TrainError::Stopped { epochs: epoch - 1 });
        }
        let train_values = sum.means(members.len());
        let validation = (plan.n_validation > 0).then(|| {
            let indices: Vec<&[usize]> = prepared.iter().map(|p| p.split.validation.as_slice()).collect();
            evaluate_all(&state.model, &sources, &indices, b, &eval_weights)
        });
        let seconds = start.elapsed().as_secs_f64();
        let epoch_of = |r: usize, train: LossValues| EpochRecord {
            epoch,
            steps: plan.steps_per_epoch,
            train,
            validation: validation.as_ref().map(|v| v[r]),
            seconds,
        };
        for (r, values) in train_values.into_iter().enumerate() {
            if state.failed[r].is_some() {
                continue; // a failed member's numbers are not read again
            }
            if values.is_finite() {
                state.histories[r].push(epoch_of(r, values));
            } else {
                let last_good = Box::new(last_good.member(r, stats_of(r)));
                let history = state.histories[r].clone();
                state.failed[r] = Some(TrainError::NonFinite { epoch, values, last_good, history });
            }
        }
        state.epoch = epoch;
        // The progress shown is the best member's.
        let this_epoch = state.histories.iter().filter_map(|h| h.last().filter(|l| l.epoch == epoch));
        if let Some(best) = this_epoch.min_by(|a, b| a.train.total.total_cmp(&b.train.total)) {
            observer.on_epoch(best);
        }
        if observer.wants_snapshots() {
            observer.on_snapshot(state.snapshot(&prepared));
        }
    }
    let final_losses = final_losses(&state.model, groups, &prepared, b, &eval_weights);
    Ok(state
        .failed
        .into_iter()
        .zip(state.histories)
        .enumerate()
        .map(|(r, (failure, history))| match failure {
            Some(e) => Err(e),
            None => Ok(Trained { encoder: state.model.member(r, stats_of(r)), history, final_loss: final_losses[r] }),
        })
        .collect())
}

/// What the loop carries from epoch to epoch.
struct State {
    /// Epochs finished.
    epoch: usize,
    model: Population,
    optim: ModuleOptimizer,
    histories: Vec<Vec<EpochRecord>>,
    failed: Vec<Option<TrainError>>,
}

impl State {
    fn new(
        config: &EncoderConfig,
        members: &[&Member],
        optim: ModuleOptimizer,
        epochs: usize,
        device: &Device,
    ) -> Self {
        let initial: Vec<Encoder> = members.iter().map(|m| m.initial(config, device)).collect();
        Self {
            epoch: 0,
            // A start loaded elsewhere is moved onto the autodiff device as new leaves.
            model: Population::stack(&initial).to_device(device).into_new_leaves(),
            optim,
            histories: vec![Vec::with_capacity(epochs); members.len()],
            failed: (0..members.len()).map(|_| None).collect(),
        }
    }

    /// The state of `snapshot`, checked against the training it is to continue.
    fn resumed(
        snapshot: Snapshot,
        prepared: &[Prepared],
        n_members: usize,
        optim: ModuleOptimizer,
        epochs: usize,
        device: &Device,
    ) -> Result<Self, TrainError> {
        let mismatch = |what: &str| Err(TrainError::InvalidData(format!("the snapshot to resume from {what}")));
        let (r, groups) = (snapshot.len(), snapshot.progress.stds.len());
        if groups != prepared.len() || r != n_members || snapshot.population.len() != r {
            return mismatch(&format!("has {groups} groups and {r} members, this training other numbers"));
        }
        if snapshot.epoch() > epochs {
            return mismatch(&format!("has {} epochs finished, this training has {epochs}", snapshot.epoch()));
        }
        if (0..groups).any(|g| snapshot.stats(g) != prepared[g].stats) {
            return mismatch("was trained on other data (its input normalisation differs)");
        }
        let Snapshot { population, optimizer, progress } = snapshot;
        let failed = progress
            .failed
            .iter()
            .enumerate()
            .map(|(m, failure)| {
                failure.map(|(epoch, values)| TrainError::NonFinite {
                    epoch,
                    values,
                    // The weights before the failure are not kept: these are the snapshot's.
                    last_good: Box::new(population.member(m, &prepared[m / (r / groups)].stats)),
                    history: progress.histories[m].clone(),
                })
            })
            .collect();
        Ok(Self {
            epoch: progress.epoch,
            model: population.to_device(device).into_new_leaves(),
            optim: optim.load_record(optimizer),
            histories: progress.histories,
            failed,
        })
    }

    fn snapshot(&self, prepared: &[Prepared]) -> Snapshot {
        let failed = self
            .failed
            .iter()
            .map(|f| match f {
                Some(TrainError::NonFinite { epoch, values, .. }) => Some((*epoch, *values)),
                _ => None,
            })
            .collect();
        Snapshot {
            population: self.model.clone(),
            optimizer: self.optim.to_record(),
            progress: Progress {
                epoch: self.epoch,
                histories: self.histories.clone(),
                failed,
                means: prepared.iter().map(|p| p.stats.mean.clone()).collect(),
                stds: prepared.iter().map(|p| p.stats.std).collect(),
            },
        }
    }
}

/// Every member's loss over its group's training split in minibatches of `b` cut from one
/// fixed shuffle of the group's seed, as [`crate::train::final_loss`] judges one encoder.
fn final_losses(
    model: &Population,
    groups: &[Group],
    prepared: &[Prepared],
    b: usize,
    weights: &LossWeights,
) -> Vec<LossValues> {
    let orders: Vec<Vec<usize>> = groups
        .iter()
        .zip(prepared)
        .map(|(g, p)| {
            let mut order = p.split.train.clone();
            order.shuffle(&mut StdRng::seed_from_u64(g.seed ^ FINAL_LOSS_SEED));
            order
        })
        .collect();
    let indices: Vec<&[usize]> = orders.iter().map(Vec::as_slice).collect();
    let sources = sources(groups, prepared);
    evaluate_all(model, &sources, &indices, b, weights)
}

/// Checks that `groups` form a population of `config` and prepares each group's split and
/// normalisation.
fn prepare(config: &EncoderConfig, groups: &[Group], train_config: &TrainConfig) -> Result<Vec<Prepared>, TrainError> {
    let invalid = |message: String| Err(TrainError::InvalidData(message));
    let k = groups.first().map_or(0, |g| g.members.len());
    if k == 0 || groups.iter().any(|g| g.members.len() != k) {
        return invalid("a population needs groups with the same, non-zero number of members".into());
    }
    let starts = groups.iter().flat_map(|g| &g.members).filter_map(|m| m.start.as_ref());
    if let Some(other) = starts.map(Encoder::config).find(|c| c != config) {
        return invalid(format!("a member starts from an encoder of shape {other:?}, the population's is {config:?}"));
    }
    let mut prepared = Vec::with_capacity(groups.len());
    for group in groups {
        check_data(&group.data, config.n_inputs())?;
        let split = Split::new(&group.data, &train_config.clone().with_seed(group.seed));
        let stats = group.data.fit_normalization(&split.train);
        prepared.push(Prepared { split, stats });
    }
    let sizes = |p: &Prepared| (p.split.train.len(), p.split.validation.len());
    if let Some((g, p)) = prepared.iter().enumerate().find(|(_, p)| sizes(p) != sizes(&prepared[0])) {
        let ((t0, v0), (t, v)) = (sizes(&prepared[0]), sizes(p));
        return invalid(format!(
            "the groups of a population differ in size: group 0 has {t0} training and {v0} validation \
             transitions, group {g} has {t} and {v}"
        ));
    }
    Ok(prepared)
}

/// Each group's transitions and input statistics.
type Sources<'a> = Vec<(&'a Transitions<'a>, &'a NormStats)>;

/// The transitions and statistics of every group.
fn sources<'a>(groups: &'a [Group<'a>], prepared: &'a [Prepared]) -> Sources<'a> {
    groups.iter().zip(prepared).map(|(g, p)| (&g.data, &p.stats)).collect()
}

/// Every group's rows `pick(g)` with its data and statistics.
fn group_rows<'a>(
    sources: &[(&'a Transitions<'a>, &'a NormStats)],
    pick: impl Fn(usize) -> &'a [usize],
) -> Vec<GroupRows<'a>> {
    sources.iter().enumerate().map(|(g, &(data, stats))| GroupRows { data, indices: pick(g), stats }).collect()
}

/// Every member's mean loss terms over its group's transitions `indices[g]` (of equal
/// length), in chunks of `b`, without autodiff.
fn evaluate_all(
    model: &Population,
    sources: &[(&Transitions, &NormStats)],
    indices: &[&[usize]],
    b: usize,
    weights: &LossWeights,
) -> Vec<LossValues> {
    let model = model.valid();
    let device = model.input_weights.val().device();
    let mut sum = LossSum::default();
    for start in (0..indices[0].len()).step_by(b.max(1)) {
        let end = (start + b).min(indices[0].len());
        let rows = group_rows(sources, |g| &indices[g][start..end]);
        let loss = evaluate(&model, &Batch::gather(&rows, &device), weights);
        sum.add(loss.terms, loss.totals);
    }
    sum.means(model.len())
}

/// Folds `step` over the batches `gather(0..n)`, in order, and says whether it got through
/// all of them: `stop` is asked after every step. The batches are gathered (copied,
/// normalised, masks built) on a second thread, one batch ahead of the step that uses them,
/// so that the step does not wait for them (model/PERFORMANCE.md, "The gather thread").
pub(crate) fn fold_prefetched<B: Send, M>(
    n: usize,
    gather: impl Fn(usize) -> B + Send,
    mut model: M,
    stop: impl Fn() -> bool,
    mut step: impl FnMut(M, B) -> M,
) -> (M, bool) {
    std::thread::scope(|scope| {
        let (sender, batches) = std::sync::mpsc::sync_channel(1);
        scope.spawn(move || {
            for j in 0..n {
                if sender.send(gather(j)).is_err() {
                    return; // the fold stopped
                }
            }
        });
        for batch in batches {
            model = step(model, batch);
            if stop() {
                return (model, false);
            }
        }
        (model, true)
    })
}

/// Transition indices for training and for validation.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Split {
    /// Indices of training transitions, in data order.
    pub train: Vec<usize>,
    /// Indices of validation transitions, in one fixed shuffle of the seed: validation batches
    /// in data order would each hold about one episode, where task separation has no pairs,
    /// and its loss would not be comparable with the training loss.
    pub validation: Vec<usize>,
}

impl Split {
    /// How many of `episodes` are held out for validation at `fraction`.
    pub fn held_out_episodes(episodes: usize, fraction: f64) -> usize {
        let wanted = (fraction.clamp(0.0, 1.0) * episodes as f64).floor() as usize;
        wanted.min(episodes.saturating_sub(1))
    }

    /// The split by whole episodes described in the module docs.
    pub fn new(data: &Transitions, config: &TrainConfig) -> Self {
        let mut episodes: Vec<i64> = data.episodes.iter().copied().collect::<BTreeSet<_>>().into_iter().collect();
        let n_val = Self::held_out_episodes(episodes.len(), config.validation_fraction);
        episodes.shuffle(&mut StdRng::seed_from_u64(config.seed));
        let held_out: BTreeSet<i64> = episodes[..n_val].iter().copied().collect();
        let (mut validation, train): (Vec<usize>, Vec<usize>) =
            (0..data.len()).partition(|&i| held_out.contains(&data.episodes[i]));
        validation.shuffle(&mut StdRng::seed_from_u64(config.seed ^ VALIDATION_SEED));
        Self { train, validation }
    }
}
