//! `[train]`: Adam and the minibatches that train an encoder.

use serde::{Deserialize, Serialize};

use super::Checker;
use crate::error::Error;
use mtlrp_model::TrainConfig;

/// Training of the encoder (`[train]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainSection {
    /// Passes over the training transitions.
    pub epochs: usize,
    /// Adam's learning rate.
    pub lr: f64,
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
        TrainSection {
            epochs: d.epochs,
            lr: d.learning_rate,
            batch_size: d.batch_size,
            validation_fraction: d.validation_fraction,
            adam_epsilon: d.adam_epsilon as f64,
        }
    }
}

impl TrainSection {
    pub fn to_model(&self, seed: u64) -> TrainConfig {
        TrainConfig::new()
            .with_epochs(self.epochs)
            .with_learning_rate(self.lr)
            .with_batch_size(self.batch_size)
            .with_validation_fraction(self.validation_fraction)
            .with_adam_epsilon(self.adam_epsilon as f32)
            .with_seed(seed)
    }

    pub(super) fn validate(&self, check: &Checker) -> Result<(), Error> {
        check.require(self.epochs >= 1, "train.epochs", "at least 1", self.epochs)?;
        check.require(self.lr.is_finite() && self.lr > 0.0, "train.lr", "a positive learning rate", self.lr)?;
        let expected = "at least 2 (the priors compare pairs)";
        check.require(self.batch_size >= 2, "train.batch_size", expected, self.batch_size)?;
        let v = self.validation_fraction;
        check.require((0.0..1.0).contains(&v), "train.validation_fraction", "a fraction in [0, 1)", v)?;
        let e = self.adam_epsilon;
        check.require(e.is_finite() && e > 0.0, "train.adam_epsilon", "a positive number", e)
    }
}
