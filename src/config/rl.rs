//! `[rl]`: kNN-TD policy learning and the greedy evaluation (paper §5.1, "Policy learning").

use serde::{Deserialize, Serialize};

use super::Checker;
use crate::error::Error;

/// Every hyperparameter of the RL stage (`[rl]` in a config file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RlConfig {
    /// Neighbours per state.
    pub k: usize,
    /// Discount factor.
    pub gamma: f64,
    /// `"sample"` (the default: `n_prototypes` stored states, for every representation),
    /// `"grid"` (`grid_size` points per dimension) or `"auto"` (a grid up to 3-D states).
    pub prototypes: PrototypeKind,
    /// Grid points per state dimension.
    pub grid_size: usize,
    /// Prototypes drawn from the stored states when sampling.
    pub n_prototypes: usize,
    /// Most batch TD sweeps.
    pub max_sweeps: usize,
    /// Stop when no Q-value changes by more than this in a sweep.
    pub tolerance: f64,
    /// Prior weight c towards Q = 0 for (prototype, action) pairs with little data.
    pub prior_weight: f64,
    /// Greedy test episodes per task in an evaluation (the paper: 1).
    pub test_episodes_per_task: usize,
    /// Greedy test episodes per task of a further, low-noise evaluation at an experiment's
    /// last stage, reported in its own column (0: none).
    pub final_test_episodes_per_task: usize,
    /// Dimensions of the PCA baseline.
    pub pca_components: usize,
}

impl Default for RlConfig {
    fn default() -> Self {
        RlConfig {
            k: 10,
            gamma: 0.8,
            // One scheme for every representation (the RL must not favour a state dimension):
            // 128 sampled states gave the true-position policy 93 % of the oracle, the 16 × 16
            // grid 92 % (README, "The RL stage").
            prototypes: PrototypeKind::Sample,
            grid_size: 16,
            n_prototypes: 128,
            max_sweeps: 500,
            tolerance: 1e-4,
            prior_weight: 1.0,
            test_episodes_per_task: 1,
            final_test_episodes_per_task: 20,
            pca_components: 20,
        }
    }
}

/// How to place prototypes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PrototypeKind {
    /// A grid for states of at most `max_grid_dim` dimensions, a sample otherwise.
    Auto,
    /// `grid_size` points per dimension over the range of the states.
    Grid,
    /// `n_prototypes` stored states, chosen at random.
    Sample,
}

impl RlConfig {
    pub(super) fn validate(&self, check: &Checker) -> Result<(), Error> {
        let rl = self;
        check.count("rl.k", rl.k, 1, 1000)?;
        check.require((0.0..1.0).contains(&rl.gamma), "rl.gamma", "a discount factor in [0, 1)", rl.gamma)?;
        check.require(
            (1..=64).contains(&rl.grid_size),
            "rl.grid_size",
            "from 1 to 64 points per dimension",
            rl.grid_size,
        )?;
        check.count("rl.n_prototypes", rl.n_prototypes, 1, 100_000)?;
        check.count("rl.max_sweeps", rl.max_sweeps, 1, 1_000_000)?;
        check.require(
            rl.tolerance > 0.0 && rl.tolerance.is_finite(),
            "rl.tolerance",
            "a positive number",
            rl.tolerance,
        )?;
        let c = rl.prior_weight;
        check.require(
            c.is_finite() && (0.0..=1e6).contains(&c),
            "rl.prior_weight",
            "a weight from 0 to 1 000 000",
            c,
        )?;
        let n = rl.test_episodes_per_task;
        check.require((1..=10_000).contains(&n), "rl.test_episodes_per_task", "from 1 to 10 000", n)?;
        let n = rl.final_test_episodes_per_task;
        check.require(n <= 10_000, "rl.final_test_episodes_per_task", "from 0 (none) to 10 000", n)?;
        check.count("rl.pca_components", rl.pca_components, 1, 1024)
    }
}
