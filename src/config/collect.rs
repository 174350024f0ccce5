//! `[collect]`: random or ε-greedy data collection.

use serde::{Deserialize, Serialize};

use super::Checker;
use crate::error::Error;

/// Data collection.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CollectConfig {
    /// Probability of a uniformly random action in ε-greedy exploration.
    pub epsilon: f64,
    /// Episodes per task (one per task per round).
    pub episodes_per_task: usize,
}

impl Default for CollectConfig {
    fn default() -> Self {
        CollectConfig { epsilon: 0.3, episodes_per_task: 40 }
    }
}

impl CollectConfig {
    pub(super) fn validate(&self, check: &Checker) -> Result<(), Error> {
        let e = self.epsilon;
        check.require((0.0..=1.0).contains(&e), "collect.epsilon", "a probability in [0, 1]", e)?;
        check.count("collect.episodes_per_task", self.episodes_per_task, 1, 100_000)
    }
}
