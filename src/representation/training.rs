//! Training an encoder on a dataset: the bridge from [`Dataset`] rows to the model crate's
//! borrowed [`Transitions`] and training loop, and the checkpoint it leaves.

use std::path::Path;

use burn::tensor::Device;
use mtlrp_model::{
    resume_restarts, train_restarts_together, Encoder, EpochRecord, Restarts, Snapshot, TrainError, TrainObserver,
    Training, Transitions,
};

use super::checkpoint::{self, DatasetMeta, Meta, NormalizationMeta, FORMAT_VERSION};
use super::train_log::{log_csv, loss_curve};
use crate::config::{Config, EncoderKind};
use crate::dataset::{Dataset, TransitionArrays};
use crate::error::{Error, Result};
use crate::io::write_text;
use crate::progress::count;

/// `data`'s transitions as the training loop borrows them (no copy of the observations).
pub fn transitions<'a>(arrays: &'a TransitionArrays, data: &'a Dataset) -> Transitions<'a> {
    Transitions {
        observations: data.observations.as_slice().expect("datasets hold standard-layout observations"),
        n_inputs: data.observation_len(),
        rows: &arrays.rows,
        actions: &arrays.actions,
        rewards: &arrays.rewards,
        episodes: &arrays.episodes,
    }
}

/// Trains the `kind` encoder of `cfg` on `data` with `cfg.train.restarts` restarts, keeping the
/// one with the lowest final loss; `device` is the backend (autodiff is added).
pub fn train_encoder(
    cfg: &Config,
    kind: EncoderKind,
    data: &Dataset,
    seed: u64,
    device: &Device,
    observer: &mut dyn TrainObserver,
) -> Result<Restarts> {
    let mut trained = train_encoders(kind, &[EncoderTraining { cfg, data, seed, warm: None }], device, observer)?;
    trained.pop().expect("one result per dataset")
}

/// [`train_encoder`] continued from `snapshot`, a snapshot of that same training (see
/// [`crate::representation::resumable`]).
pub fn resume_encoder(
    input: EncoderTraining,
    kind: EncoderKind,
    device: &Device,
    observer: &mut dyn TrainObserver,
    snapshot: Snapshot,
) -> Result<Restarts> {
    // The snapshot holds the weights: a warm start has nothing left to give.
    let EncoderTraining { cfg, data, seed, .. } = input;
    let arrays = data.transition_arrays();
    let training = Training { data: transitions(&arrays, data), seed, loss: cfg.loss.to_model(), warm: None };
    let encoder_cfg = cfg.model.encoder(kind, data.observation_len());
    let (train, restarts) = (cfg.train.to_model(seed), cfg.train.restarts);
    resume_restarts(&encoder_cfg, &training, &train, restarts, device, observer, snapshot).map_err(training_error)
}

/// One training of [`train_encoders`]: its config (whose `[loss]` it trains with), data and seed.
#[derive(Debug, Clone, Copy)]
pub struct EncoderTraining<'a> {
    pub cfg: &'a Config,
    pub data: &'a Dataset,
    pub seed: u64,
    /// An encoder for the first restart to start from (a warm start); `None`: from the seed.
    pub warm: Option<&'a Encoder>,
}

/// Trains the `kind` encoder of each input as [`train_encoder`] would, all of them (with their
/// restarts) as populations of one graph where the shapes allow it (see
/// `mtlrp_model::train_restarts_together`): one result per input, in order. The shape, the
/// `[train]` settings and `loss.norm_epsilon` are the first input's (the caller groups inputs
/// that share them); the loss weights are each input's own. The outer error is for data that
/// no training can use.
pub fn train_encoders(
    kind: EncoderKind,
    inputs: &[EncoderTraining],
    device: &Device,
    observer: &mut dyn TrainObserver,
) -> Result<Vec<Result<Restarts>>> {
    let Some(first) = inputs.first() else { return Ok(Vec::new()) };
    let encoder_cfg = first.cfg.model.encoder(kind, first.data.observation_len());
    let arrays: Vec<TransitionArrays> = inputs.iter().map(|input| input.data.transition_arrays()).collect();
    let trainings: Vec<Training> = inputs
        .iter()
        .zip(&arrays)
        .map(|(input, arrays)| Training {
            data: transitions(arrays, input.data),
            seed: input.seed,
            loss: input.cfg.loss.to_model(),
            warm: input.warm.cloned(),
        })
        .collect();
    let train = first.cfg.train.to_model(0);
    let restarts = first.cfg.train.restarts;
    let results = train_restarts_together(&encoder_cfg, &trainings, &train, restarts, device, observer)
        .map_err(training_error)?;
    Ok(results.into_iter().map(|r| r.map_err(training_error)).collect())
}

fn training_error(e: TrainError) -> Error {
    match e {
        TrainError::InvalidData(message) => Error::input("the training data", message),
        TrainError::TooLarge(message) => Error::input("the config's [model] and train.restarts", message),
        TrainError::Stopped { epochs } => Error::Stopped(format!("stopped after {}", count(epochs, "finished epoch"))),
        other => Error::Training(other.to_string()),
    }
}

/// Metadata of an encoder trained on `data` from `seed`.
pub fn meta_for(trained: &Restarts, kind: EncoderKind, data: &Dataset, seed: u64) -> Meta {
    let losses = trained.final_losses.iter().map(|l| l.is_finite().then_some(*l)).collect();
    let kept = Kept { encoder: &trained.best.encoder, history: &trained.best.history, restart: trained.chosen };
    meta_of(kept, trained.best.final_loss.total, losses, kind, data, seed)
}

/// The encoder a checkpoint holds: which restart, and its epochs.
pub struct Kept<'a> {
    pub encoder: &'a Encoder,
    pub history: &'a [EpochRecord],
    pub restart: usize,
}

/// The metadata of `kept`, whose loss is `final_loss`, among restarts that reached `losses`.
pub fn meta_of(
    kept: Kept,
    final_loss: f64,
    losses: Vec<Option<f64>>,
    kind: EncoderKind,
    data: &Dataset,
    seed: u64,
) -> Meta {
    let e = kept.encoder;
    Meta {
        format_version: FORMAT_VERSION,
        method: kind,
        n_inputs: e.n_inputs(),
        n_gates: e.n_gates(),
        state_dim: e.state_dim(),
        phi_pre: match e.config() {
            mtlrp_model::EncoderConfig::Gated(c) => c.phi_pre,
            mtlrp_model::EncoderConfig::Lrp(_) => Vec::new(),
        },
        normalization: NormalizationMeta {
            kind: "per-pixel mean subtracted, then divided by one global standard deviation (of the training split)"
                .into(),
            global_std: e.normalization.stats().std,
        },
        dataset: DatasetMeta::of(data),
        epochs: kept.history.len(),
        steps: kept.history.iter().map(|r| r.steps).sum(),
        final_loss,
        restart: kept.restart,
        restart_final_losses: losses,
        seed,
        mtlrp_version: env!("CARGO_PKG_VERSION").into(),
        unfinished: None,
        record_checksum: None, // set when the checkpoint is written
    }
}

/// Writes the checkpoint, `train_log.csv` (every restart) and `loss.png` into `dir`.
/// All of them appear together, with the checkpoint's atomic rename.
pub fn save_trained(dir: &Path, trained: &Restarts, meta: &Meta, cfg: &Config) -> Result<()> {
    checkpoint::save_with(dir, &trained.best.encoder, meta, cfg, |staged| {
        write_text(&staged.join("train_log.csv"), &log_csv(&trained.histories))?;
        loss_curve(&staged.join("loss.png"), &trained.histories, trained.chosen, meta.method)
    })
}
