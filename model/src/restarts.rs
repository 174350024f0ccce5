//! Restarts with unsupervised selection: K initialisations trained on the same data, with the
//! same split and the same minibatches, differing only in their initial weights; the one with
//! the lowest final training loss ([`Trained::final_loss`]) is kept. No labels are used:
//! an encoder stuck with a task's state on the wrong car mostly has a higher loss than one
//! that found every task, though not always on the dynamic cue (measured: see the README's
//! failure-rate tables).

use burn::tensor::Device;

use crate::batch::Transitions;
use crate::encoder::{Encoder, EncoderConfig};
use crate::limits::MAX_POPULATION_PARAMETERS;
use crate::loss::LossConfig;
use crate::snapshot::Snapshot;
use crate::train::{
    resume_population, train_population, Group, Member, Split, TrainConfig, TrainError, TrainObserver, Trained,
};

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
    let member = Member::seeded(restart_seed(train_config.seed, r), loss.clone());
    let group = Group { data: *data, seed: train_config.seed, members: vec![member] };
    let mut trained = train_population(config, &[group], train_config, device, observer)?;
    trained.pop().expect("one member")
}

/// Trains `restarts` (≥ 1) restarts of `config` (see [`train_restart`]) and keeps the one with
/// the lowest final loss. Fails only if every restart failed (with the first one's error).
/// The restarts train as one population sharing its batches.
pub fn train_restarts(
    config: &EncoderConfig,
    data: &Transitions,
    loss: &LossConfig,
    train_config: &TrainConfig,
    restarts: usize,
    device: &Device,
    observer: &mut dyn TrainObserver,
) -> Result<Restarts, TrainError> {
    let training = Training { data: *data, seed: train_config.seed, loss: loss.clone(), warm: None };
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
    /// An encoder for restart 0 to start from instead of its seed's weights (a warm start);
    /// the other restarts start fresh, so that a wrong start cannot lock in.
    pub warm: Option<Encoder>,
}

/// The restarts of several trainings of one shape (the repetitions of a stage, the points of
/// a sweep), each kept as [`train_restarts`] keeps them, one result per training in order.
/// They train as populations (see [`crate::population`]): every training a group of
/// `restarts` members, one population per training size (trainings of equal split sizes
/// share minibatch counts), split further where the population would hold more than
/// [`MAX_POPULATION_PARAMETERS`] weights. Member results do not depend on what else is in a population,
/// so the result of a training is the same whichever trainings it came with.
/// `train_config.seed` is unused. `Err` only for bad data, which is bad for every training, and
/// for an encoder too large to train ([`TrainError::TooLarge`]).
pub fn train_restarts_together(
    config: &EncoderConfig,
    trainings: &[Training],
    train_config: &TrainConfig,
    restarts: usize,
    device: &Device,
    observer: &mut dyn TrainObserver,
) -> Result<Vec<Result<Restarts, TrainError>>, TrainError> {
    let restarts = restarts.max(1);
    let per_population = trainings_per_population(config, restarts, MAX_POPULATION_PARAMETERS)?;
    let mut results: Vec<Option<Result<Restarts, TrainError>>> = (0..trainings.len()).map(|_| None).collect();
    let populations = by_split_size(trainings, train_config)
        .into_iter()
        .flat_map(|same_size| same_size.chunks(per_population).map(<[usize]>::to_vec).collect::<Vec<_>>());
    for indices in populations {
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
/// the one of an uninterrupted training, bit for bit.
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
    trainings_per_population(config, group.members.len(), MAX_POPULATION_PARAMETERS)?;
    let members = resume_population(config, &[group], train_config, device, observer, snapshot)?;
    keep_best(members)
}

/// How many trainings of `restarts` restarts of `config` one population may hold, at most
/// `max_parameters` weights in all (at least one training: else an error, as for an encoder
/// beyond [`EncoderConfig::check_shape`]'s bounds).
pub fn trainings_per_population(
    config: &EncoderConfig,
    restarts: usize,
    max_parameters: usize,
) -> Result<usize, TrainError> {
    config.check_shape().map_err(|e| {
        TrainError::TooLarge(format!(
            "the encoder's {e}: narrow model.phi_pre, or use fewer model.gates or a smaller model.state_dim"
        ))
    })?;
    let weights = config.n_parameters().expect("check_shape bounds the weights");
    match restarts.checked_mul(weights).filter(|&w| w <= max_parameters) {
        Some(per_training) => Ok((max_parameters / per_training.max(1)).max(1)),
        None => Err(TrainError::TooLarge(format!(
            "{restarts} restarts of an encoder of {weights} weights train together, more than the \
             {max_parameters} weights a population may hold: use fewer restarts"
        ))),
    }
}

/// The group of `restarts` members that trains `training`'s restarts in a population
/// (restart 0 from `training.warm` where there is one).
fn group_of<'a>(training: &Training<'a>, restarts: usize) -> Group<'a> {
    let members = (0..restarts)
        .map(|r| Member {
            start: training.warm.clone().filter(|_| r == 0),
            ..Member::seeded(restart_seed(training.seed, r), training.loss.clone())
        })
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn populations_hold_as_many_trainings_as_their_weight_bound_allows() {
        let config = EncoderConfig::gated(768, 2, 2, vec![]);
        let weights = config.n_parameters().unwrap();
        // Two restarts each: three trainings fit in 6 encoders' weights (and one more weight).
        assert_eq!(trainings_per_population(&config, 2, 6 * weights + 1).unwrap(), 3);
        assert_eq!(trainings_per_population(&config, 2, 2 * weights).unwrap(), 1);
        let too_many = trainings_per_population(&config, 2, 2 * weights - 1).unwrap_err().to_string();
        assert!(too_many.contains(&format!("2 restarts of an encoder of {weights} weights")), "{too_many}");
        // The default bound: two gates on 16×16 RGB (5 378 weights), 64 restarts: 779 trainings at once.
        assert_eq!(weights, 5378);
        assert_eq!(trainings_per_population(&config, 64, MAX_POPULATION_PARAMETERS).unwrap(), 779);
    }

    #[test]
    fn an_encoder_beyond_the_shape_bounds_is_refused_before_it_is_allocated() {
        // 2²⁰ inputs into 4 096 φ_pre units: each bound holds, the 2³² weights do not.
        let huge = EncoderConfig::gated(1 << 20, 2, 2, vec![4096]);
        let e = trainings_per_population(&huge, 1, MAX_POPULATION_PARAMETERS).unwrap_err();
        assert!(matches!(e, TrainError::TooLarge(_)), "{e:?}");
        assert!(e.to_string().contains("weights"), "{e}");
    }
}
