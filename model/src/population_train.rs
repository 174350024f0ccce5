//! Training a population (see [`crate::population`]): the loop of [`crate::train`](mod@crate::train)
//! for G groups of K members at once.
//!
//! Each group is one training as [`crate::train::train`] would run it: its own data, its own
//! seed for the validation split, the shuffles and the final loss's batches, its input
//! normalisation fitted on its training split. Its K members differ in their initial weights
//! (and may differ in their loss weights). Every member's numbers come from ops that compute
//! each member's slice on its own, so a member trains to the same bits whatever else is in
//! its population; against [`crate::train::train`] of the same seed it differs by float
//! rounding only (dense masks instead of listed pairs, sums in another order: the test
//! `a_member_trains_like_a_lone_encoder` in `model/tests/it/population.rs` bounds it).
//!
//! All groups must have the same plan (training and validation transitions, hence steps and
//! epochs), all members the same shape and ε of ‖Δs‖; a member whose loss stops being finite
//! fails on its own ([`TrainError::NonFinite`]) while the others train on.

use std::sync::atomic::Ordering;
use std::time::Instant;

use burn::module::Module;
use burn::optim::{AdamConfig, ModuleOptimizer};
use burn::tensor::Device;
use rand::rngs::StdRng;
use rand::seq::SliceRandom;
use rand::SeedableRng;

use crate::batch::Transitions;
use crate::encoder::EncoderConfig;
use crate::loss::{LossConfig, LossSum, LossValues};
use crate::normalization::NormStats;
use crate::population::Population;
use crate::population_batch::{GroupRows, PopulationBatch};
use crate::population_loss::{evaluate, loss_and_grads, LossWeights};
use crate::snapshot::{Progress, Snapshot};
use crate::train::{
    check_data, fold_prefetched, EpochRecord, Split, TrainConfig, TrainError, TrainObserver, TrainPlan, Trained,
    FINAL_LOSS_SEED, SHUFFLE_SEED,
};

/// One member of a group: its initial weights and its loss.
#[derive(Debug, Clone)]
pub struct Member {
    /// Seeds the Glorot initial weights, as [`EncoderConfig::init`].
    pub init_seed: u64,
    /// The loss it trains with (members may differ in the weights, not in ε).
    pub loss: LossConfig,
}

/// Members that train on the same data with the same minibatches.
#[derive(Debug, Clone)]
pub struct Group<'a> {
    /// The group's transitions.
    pub data: Transitions<'a>,
    /// Seeds the validation split, the shuffles and the final loss's batches (what
    /// [`TrainConfig::seed`] seeds in [`crate::train::train`]).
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
/// cannot be formed: an unsupported shape, bad data, unequal groups or members' ε; or when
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
            let rows = group_rows(groups, &prepared, |g| &orders[g][j * b..(j + 1) * b]);
            PopulationBatch::gather(&rows, &device)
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
            evaluate_all(&state.model, groups, &prepared, &indices, b, &eval_weights)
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
        let seeds: Vec<u64> = members.iter().map(|m| m.init_seed).collect();
        Self {
            epoch: 0,
            model: Population::init(config, &seeds, device).expect("a supported shape"),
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
    evaluate_all(model, groups, prepared, &indices, b, weights)
}

/// Checks that `groups` form a population of `config` and prepares each group's split and
/// normalisation.
fn prepare(config: &EncoderConfig, groups: &[Group], train_config: &TrainConfig) -> Result<Vec<Prepared>, TrainError> {
    let invalid = |message: String| Err(TrainError::InvalidData(message));
    if !Population::supports(config) {
        return invalid("a population stacks LRP and MT-LRP with the identity φ_pre only".into());
    }
    let k = groups.first().map_or(0, |g| g.members.len());
    if k == 0 || groups.iter().any(|g| g.members.len() != k) {
        return invalid("a population needs groups with the same, non-zero number of members".into());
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

/// Every group's rows `pick(g)` with its data and statistics.
fn group_rows<'a>(
    groups: &'a [Group<'a>],
    prepared: &'a [Prepared],
    pick: impl Fn(usize) -> &'a [usize],
) -> Vec<GroupRows<'a>> {
    groups
        .iter()
        .zip(prepared)
        .enumerate()
        .map(|(g, (group, p))| GroupRows { data: &group.data, indices: pick(g), stats: &p.stats })
        .collect()
}

/// Every member's mean loss terms over its group's transitions `indices[g]` (of equal
/// length), in chunks of `b`, without autodiff.
fn evaluate_all(
    model: &Population,
    groups: &[Group],
    prepared: &[Prepared],
    indices: &[&[usize]],
    b: usize,
    weights: &LossWeights,
) -> Vec<LossValues> {
    let model = model.valid();
    let device = model.first.val().device();
    let mut sum = LossSum::default();
    for start in (0..indices[0].len()).step_by(b.max(1)) {
        let end = (start + b).min(indices[0].len());
        let rows = group_rows(groups, prepared, |g| &indices[g][start..end]);
        let loss = evaluate(&model, &PopulationBatch::gather(&rows, &device), weights);
        sum.add(loss.terms, loss.totals);
    }
    sum.means(model.len())
}
