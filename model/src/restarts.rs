//! Restarts with unsupervised selection: K initialisations trained on the same data, with the
//! same split and the same minibatches, differing only in their initial weights; the one with
//! the lowest final training loss ([`crate::train::final_loss`]) is kept. No labels are used:
//! an encoder stuck with a task's state on the wrong car has a higher loss than one that
//! found every task (measured: see the README's failure-rate table).

use burn::tensor::Device;

use crate::batch::Transitions;
use crate::encoder::EncoderConfig;
use crate::loss::LossConfig;
use crate::population::Population;
use crate::population_train::{resume_population, train_population, Group, Member};
use crate::snapshot::Snapshot;
use crate::train::{check_data, train, Split, TrainConfig, TrainError, TrainObserver, Trained};

/// The kept training and what every restart reached.
#[derive(Debug)]
pub struct Restarts {
    /// The restart with the lowest final loss.
    pub best: Trained,
    /// Its index (0 is the restart initialised from `train.seed` itself).
    pub chosen: usize,
    /// The final loss of every restart, in order (NaN for one whose loss became non-finite).
    pub final_losses: Vec<f64>,
    /// Every restart's per-epoch records, in order (the kept one's are also in `best`; a failed
    /// restart's up to its failure).
    pub histories: Vec<Vec<crate::train::EpochRecord>>,
}

/// The seed of restart `r`'s initial weights: `seed` itself for the first, so one restart is
/// exactly a plain training.
pub fn restart_seed(seed: u64, r: usize) -> u64 {
    if r == 0 {
        return seed;
    }
    // SplitMix64 of (seed, r): unrelated seeds for neighbouring restarts.
    let mut z = seed.wrapping_add((r as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Fit the input normalisation on the training split, initialise `config` with Glorot
/// weights from `train.seed`, and train it: restart 0 of [`train_restart`].
pub fn train_new(
    config: &EncoderConfig,
    data: &Transitions,
    loss: &LossConfig,
    train_config: &TrainConfig,
    device: &Device,
    observer: &mut dyn TrainObserver,
) -> Result<Trained, TrainError> {
    train_restart(config, data, loss, train_config, 0, device, observer)
}

/// Restart `r` of a training: the normalisation fitted on the training split, weights
/// initialised from [`restart_seed`]`(train.seed, r)`, then the split and minibatches of
/// `train.seed` (the same for every restart).
pub fn train_restart(
    config: &EncoderConfig,
    data: &Transitions,
    loss: &LossConfig,
    train_config: &TrainConfig,
    r: usize,
    device: &Device,
    observer: &mut dyn TrainObserver,
) -> Result<Trained, TrainError> {
    check_data(data, config.n_inputs())?;
    let split = Split::new(data, train_config);
    let stats = data.fit_normalization(&split.train);
    let encoder = config.init(&stats, restart_seed(train_config.seed, r), &device.clone().autodiff());
    train(encoder, data, loss, train_config, observer)
}

/// Trains `restarts` (≥ 1) restarts of `config` (see [`train_restart`]) and keeps the one with
/// the lowest final loss. Fails only if every restart failed (with the first one's error).
/// The restarts train as one population sharing its batches where the shape allows it
/// ([`Population::supports`]), else one after the other.
pub fn train_restarts(
    config: &EncoderConfig,
    data: &Transitions,
    loss: &LossConfig,
    train_config: &TrainConfig,
    restarts: usize,
    device: &Device,
    observer: &mut dyn TrainObserver,
) -> Result<Restarts, TrainError> {
    let training = Training { data: *data, seed: train_config.seed, loss: loss.clone() };
    let mut all = train_restarts_together(config, &[training], train_config, restarts, device, observer)?;
    all.pop().expect("one result per training")
}

/// One training whose restarts [`train_restarts_together`] runs: its data, the seed of its
/// split, shuffles and initial weights (what [`TrainConfig::seed`] is for one training), and
/// its loss.
#[derive(Debug, Clone)]
pub struct Training<'a> {
    /// The transitions.
    pub data: Transitions<'a>,
    /// Seeds the split, the shuffles, the final loss's batches and (through [`restart_seed`])
    /// the restarts' initial weights.
    pub seed: u64,
    /// The loss.
    pub loss: LossConfig,
}

/// The restarts of several trainings of one shape (the repetitions of a stage, the points of
/// a sweep), each kept as [`train_restarts`] keeps them, one result per training in order.
/// They train as populations (see [`crate::population`]): every training a group of
/// `restarts` members, one population per training size (trainings of equal split sizes
/// share minibatch counts). Member results do not depend on what else is in a population,
/// so the result of a training is the same whichever trainings it came with.
/// `train_config.seed` is unused. `Err` only for bad data, which is bad for every training.
pub fn train_restarts_together(
    config: &EncoderConfig,
    trainings: &[Training],
    train_config: &TrainConfig,
    restarts: usize,
    device: &Device,
    observer: &mut dyn TrainObserver,
) -> Result<Vec<Result<Restarts, TrainError>>, TrainError> {
    let restarts = restarts.max(1);
    if !Population::supports(config) {
        let mut all = Vec::with_capacity(trainings.len());
        for t in trainings {
            let one = train_config.clone().with_seed(t.seed);
            let results = (0..restarts).map(|r| train_restart(config, &t.data, &t.loss, &one, r, device, observer));
            all.push(bad_data_for_all(keep_best(results.collect()))?);
        }
        return Ok(all);
    }
    let mut results: Vec<Option<Result<Restarts, TrainError>>> = (0..trainings.len()).map(|_| None).collect();
    for indices in by_split_size(trainings, train_config) {
        let groups: Vec<Group> = indices.iter().map(|&i| group_of(&trainings[i], restarts)).collect();
        let mut members = train_population(config, &groups, train_config, device, observer)?.into_iter();
        for i in indices {
            results[i] = Some(bad_data_for_all(keep_best(members.by_ref().take(restarts).collect()))?);
        }
    }
    Ok(results.into_iter().map(|r| r.expect("every training is in a population")).collect())
}

/// [`train_restarts`] continued from `snapshot`, a [`Snapshot`] of that same training (same
/// data, seed, loss, settings and restarts) taken after a finished epoch: the kept encoder is
/// the one of an uninterrupted training, bit for bit. Only shapes that train as a population
/// ([`Population::supports`]) have snapshots.
pub fn resume_restarts(
    config: &EncoderConfig,
    training: &Training,
    train_config: &TrainConfig,
    restarts: usize,
    device: &Device,
    observer: &mut dyn TrainObserver,
    snapshot: Snapshot,
) -> Result<Restarts, TrainError> {
    let group = group_of(training, restarts.max(1));
    let members = resume_population(config, &[group], train_config, device, observer, snapshot)?;
    keep_best(members)
}

/// The group of `restarts` members that trains `training`'s restarts in a population.
fn group_of<'a>(training: &Training<'a>, restarts: usize) -> Group<'a> {
    let members = (0..restarts)
        .map(|r| Member { init_seed: restart_seed(training.seed, r), loss: training.loss.clone() })
        .collect();
    Group { data: training.data, seed: training.seed, members }
}

/// The trainings' indices, grouped by their split's sizes, in order of first appearance.
fn by_split_size(trainings: &[Training], train_config: &TrainConfig) -> Vec<Vec<usize>> {
    let mut sizes: Vec<((usize, usize), Vec<usize>)> = Vec::new();
    for (i, t) in trainings.iter().enumerate() {
        let split = Split::new(&t.data, &train_config.clone().with_seed(t.seed));
        let size = (split.train.len(), split.validation.len());
        match sizes.iter_mut().find(|(s, _)| *s == size) {
            Some((_, indices)) => indices.push(i),
            None => sizes.push((size, vec![i])),
        }
    }
    sizes.into_iter().map(|(_, indices)| indices).collect()
}

/// Bad data (bad for every training) and a stop (of every training) as the error of the whole
/// call; any other result as the training's own.
fn bad_data_for_all(result: Result<Restarts, TrainError>) -> Result<Result<Restarts, TrainError>, TrainError> {
    match result {
        Err(e @ (TrainError::InvalidData(_) | TrainError::Stopped { .. })) => Err(e),
        other => Ok(other),
    }
}

/// The restart with the lowest final loss among `results` (ties keep the earlier one); the
/// first error if every restart failed. Bad data and a stop are returned as they are: they
/// concern all.
fn keep_best(results: Vec<Result<Trained, TrainError>>) -> Result<Restarts, TrainError> {
    let mut kept: Option<(usize, Trained)> = None;
    let (mut final_losses, mut histories, mut first_error) = (Vec::new(), Vec::new(), None);
    for (r, result) in results.into_iter().enumerate() {
        match result {
            Ok(trained) => {
                let total = trained.final_loss.total;
                final_losses.push(total);
                histories.push(trained.history.clone());
                if kept.as_ref().is_none_or(|(_, k)| total < k.final_loss.total) {
                    kept = Some((r, trained));
                }
            }
            Err(e @ (TrainError::InvalidData(_) | TrainError::Stopped { .. })) => return Err(e),
            Err(e) => {
                final_losses.push(f64::NAN);
                if let TrainError::NonFinite { history, .. } = &e {
                    histories.push(history.clone());
                }
                first_error.get_or_insert(e);
            }
        }
    }
    match kept {
        Some((chosen, best)) => Ok(Restarts { best, chosen, final_losses, histories }),
        None => Err(first_error.expect("a restart ran")),
    }
}
