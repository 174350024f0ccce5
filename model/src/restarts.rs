//! Restarts with unsupervised selection: K initialisations trained on the same data, with the
//! same split and the same minibatches, differing only in their initial weights; the one with
//! the lowest final training loss ([`crate::train::final_loss`]) is kept. No labels are used:
//! an encoder stuck with a task's state on the wrong car has a higher loss than one that
//! found every task (measured: see the README's failure-rate table).

use burn::tensor::Device;

use crate::batch::Transitions;
use crate::encoder::EncoderConfig;
use crate::loss::LossConfig;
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
pub fn train_restarts(
    config: &EncoderConfig,
    data: &Transitions,
    loss: &LossConfig,
    train_config: &TrainConfig,
    restarts: usize,
    device: &Device,
    observer: &mut dyn TrainObserver,
) -> Result<Restarts, TrainError> {
    let mut kept: Option<(usize, Trained)> = None;
    let (mut final_losses, mut histories, mut first_error) = (Vec::new(), Vec::new(), None);
    for r in 0..restarts.max(1) {
        match train_restart(config, data, loss, train_config, r, device, observer) {
            Ok(trained) => {
                let total = trained.final_loss.total;
                final_losses.push(total);
                histories.push(trained.history.clone());
                // Ties keep the earlier restart.
                if kept.as_ref().is_none_or(|(_, k)| total < k.final_loss.total) {
                    kept = Some((r, trained));
                }
            }
            // Bad data is bad for every restart.
            Err(e @ TrainError::InvalidData(_)) => return Err(e),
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
