//! `[train]`: Adam and the minibatches that train an encoder.

use serde::{Deserialize, Serialize};

use super::Checker;
use crate::error::Error;
use mtlrp_model::TrainConfig;

/// The default of `train.final_lr`.
const FINAL_LR: f64 = 0.0005;

/// Training of the encoder (`[train]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainSection {
    /// Passes over the training transitions, at least.
    pub epochs: usize,
    /// Adam steps, at least: small datasets get more epochs (0: `epochs` alone).
    pub min_steps: usize,
    /// Initialisations trained on the same minibatches; the lowest final training loss is kept.
    pub restarts: usize,
    /// Adam's learning rate at the first epoch.
    pub lr: f64,
    /// Adam's learning rate at the last epoch; it falls geometrically from `lr` (`lr`:
    /// constant).
    pub final_lr: f64,
    /// Transitions per minibatch (B; the pair terms are over B × B pairs).
    pub batch_size: usize,
    /// Fraction of episodes held out for the validation losses (0: none).
    pub validation_fraction: f64,
    /// Adam's ε (PyTorch's and Lasagne's 1e-8; Burn's default would be 1e-5).
    pub adam_epsilon: f64,
}

impl Default for TrainSection {
    fn default() -> Self {
        let d = TrainConfig::new();
        // Chosen by the failure-rate tables (README, "The learning rate and the budget"): with
        // the paper's 0.005 falling to 0.0005 and 60 epochs, the final datasets of Fig. 3 and
        // Fig. 5 left no encoder kept by the lower loss of two restarts with a task below 0.8;
        // the paper's constant 0.005 leaves the weights too noisy for the state to be an affine
        // image of the position, and 30 epochs leave three-car encoders on a mix of two cars.
        TrainSection {
            epochs: 60,
            min_steps: 2400,
            restarts: 2,
            lr: d.learning_rate,
            final_lr: FINAL_LR,
            batch_size: d.batch_size,
            validation_fraction: d.validation_fraction,
            // 1e-8 as written, not the f32 widened (9.99999993922529e-9): the same f32 for Adam.
            adam_epsilon: d.adam_epsilon.to_string().parse().expect("a float's own text parses"),
        }
    }
}

impl TrainSection {
    pub fn to_model(&self, seed: u64) -> TrainConfig {
        TrainConfig::new()
            .with_epochs(self.epochs)
            .with_min_steps(self.min_steps)
            .with_learning_rate(self.lr)
            .with_final_learning_rate(Some(self.final_lr))
            .with_batch_size(self.batch_size)
            .with_validation_fraction(self.validation_fraction)
            .with_adam_epsilon(self.adam_epsilon as f32)
            .with_seed(seed)
    }

    pub(super) fn validate(&self, check: &Checker) -> Result<(), Error> {
        check.count("train.epochs", self.epochs, 1, 100_000)?;
        check.count("train.min_steps", self.min_steps, 0, 10_000_000)?;
        check.count("train.restarts", self.restarts, 1, 64)?;
        check.positive_f32("train.lr", self.lr, 1000.0)?;
        check.positive_f32("train.final_lr", self.final_lr, 1000.0)?;
        // B × B pairs per minibatch: 8 192 makes 67 million.
        check.count("train.batch_size", self.batch_size, 2, 8192)?;
        let v = self.validation_fraction;
        check.require((0.0..1.0).contains(&v), "train.validation_fraction", "a fraction in [0, 1)", v)?;
        check.positive_f32("train.adam_epsilon", self.adam_epsilon, 1.0)
    }
}
