//! The training loop: seeded minibatches, Adam, per-epoch loss records, and a typed stop when
//! the loss stops being finite.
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
use burn::optim::AdamConfig;
use burn::tensor::Device;
use rand::rngs::StdRng;
use rand::seq::SliceRandom;
use rand::SeedableRng;

use crate::batch::{Batch, Transitions};
use crate::encoder::Encoder;
use crate::first_layer;
pub use crate::loss::EpochRecord;
use crate::loss::{loss_terms, LossConfig, LossSum, LossValues};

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

/// Train `encoder` on `data`, on the encoder's own device (with autodiff added); its
/// normalisation is kept as it is.
pub fn train(
    encoder: Encoder,
    data: &Transitions,
    loss: &LossConfig,
    train_config: &TrainConfig,
    observer: &mut dyn TrainObserver,
) -> Result<Trained, TrainError> {
    check_data(data, encoder.n_inputs())?;
    let mut model = with_gradients(encoder);
    let device = model.normalization.mean.val().device();
    let split = Split::new(data, train_config);
    let plan = TrainPlan::new(&split, train_config);
    let (b, epochs) = (plan.batch_size(train_config), plan.epochs);
    observer.on_start(&plan);

    let mut optim = AdamConfig::new().with_epsilon(train_config.adam_epsilon).init();
    let stats = model.normalization.stats();
    let mut rng = StdRng::seed_from_u64(train_config.seed ^ SHUFFLE_SEED);
    let mut order = split.train.clone();
    let mut history = Vec::with_capacity(epochs);

    for epoch in 1..=epochs {
        let start = Instant::now();
        let last_good = model.clone();
        order.shuffle(&mut rng);
        let mut sum = LossSum::default();
        // On a rayon worker thread, burn-ndarray's many small `rayon::scope`s (one per matmul)
        // run inline instead of each handing a job to the pool and waiting for it (see
        // model/PERFORMANCE.md, "The gather thread").
        let signal = observer.stop_signal();
        let stop = || signal.is_some_and(|s| s.load(Ordering::Relaxed));
        let lr = train_config.learning_rate_at(epoch, epochs);
        let finished;
        (model, finished) = rayon::scope(|_| {
            fold_batches(data, &order, b, &stats, &device, model, stop, |model, batch| {
                let (terms, grads) = first_layer::loss_and_grads(&model, &batch, loss);
                sum.add(terms.vector.unsqueeze(), terms.total);
                optim.step(lr, model, grads)
            })
        });
        if !finished {
            return Err(TrainError::Stopped { epochs: epoch - 1 });
        }
        let train_values = sum.means(1).remove(0);
        if !train_values.is_finite() {
            return Err(TrainError::NonFinite { epoch, values: train_values, last_good: Box::new(last_good), history });
        }
        let record = EpochRecord {
            epoch,
            steps: plan.steps_per_epoch,
            train: train_values,
            validation: validate(&model, data, &split.validation, b, &stats, loss),
            seconds: start.elapsed().as_secs_f64(),
        };
        observer.on_epoch(&record);
        history.push(record);
    }
    let final_loss = final_loss(&model, data, &split.train, b, loss, train_config.seed);
    Ok(Trained { encoder: model, history, final_loss })
}

/// The mean loss terms of `model` over the transitions `indices`, in minibatches of `b` cut
/// from one fixed shuffle (seeded by `seed`, so every restart of a training is judged on the
/// same batches). Shuffled, because batches in data order would each hold about one episode,
/// where task separation has no pairs to act on.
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
    validate(model, data, &order, b, &model.normalization.stats(), loss).unwrap_or_default()
}

/// The encoder on an autodiff device with gradients on its trainable parameters. One that
/// lives on a device without autodiff (e.g. loaded for inference) goes through
/// `Module::train`, which re-activates the gradients of the parameters that had them (the
/// normalisation stays frozen).
fn with_gradients(encoder: Encoder) -> Encoder {
    if encoder.normalization.mean.val().is_autodiff() {
        encoder
    } else {
        encoder.train()
    }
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

/// Folds `step` over the minibatches `order.chunks_exact(b)`, in order, gathered by
/// [`fold_prefetched`].
#[allow(clippy::too_many_arguments)]
fn fold_batches(
    data: &Transitions,
    order: &[usize],
    b: usize,
    stats: &crate::normalization::NormStats,
    device: &Device,
    model: Encoder,
    stop: impl Fn() -> bool,
    step: impl FnMut(Encoder, Batch) -> Encoder,
) -> (Encoder, bool) {
    let gather = |j: usize| Batch::gather(data, &order[j * b..(j + 1) * b], stats, device);
    fold_prefetched(order.len() / b, gather, model, stop, step)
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

/// Mean terms over fixed validation batches, evaluated without autodiff.
fn validate(
    model: &Encoder,
    data: &Transitions,
    indices: &[usize],
    b: usize,
    stats: &crate::normalization::NormStats,
    loss: &LossConfig,
) -> Option<LossValues> {
    if indices.is_empty() {
        return None;
    }
    let model = model.valid();
    let device = model.normalization.mean.val().device();
    let mut sum = LossSum::default();
    for chunk in indices.chunks(b) {
        let batch = Batch::gather(data, chunk, stats, &device);
        let terms = loss_terms(&model, &batch, loss);
        sum.add(terms.vector.unsqueeze(), terms.total);
    }
    Some(sum.means(1).remove(0))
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
