//! `[experiment]`: the learning-curve protocol (paper §5.1) — methods, repetitions, rounds.

use serde::{Deserialize, Serialize};

use super::{Checker, Method};
use crate::error::Error;

/// `[experiment]` of a config.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExperimentConfig {
    /// Title of the figure.
    pub title: String,
    /// Methods to compare: mtlrp, mtlrp-none, mtlrp-consistency, mtlrp-separation, lrp-M,
    /// pca-M, raw, true-position, random, oracle.
    pub methods: Vec<Method>,
    /// Independent repetitions (each its own seed).
    pub repetitions: usize,
    /// Rounds of one episode per task (40 in the paper: 8 000 samples with two tasks).
    pub episodes_per_task: usize,
    /// Rounds between relearning the representation and the policies (and evaluating).
    pub retrain_every: usize,
    /// Base seed of the repetitions.
    pub seed: u64,
    /// Worker threads (0: all cores). Results do not depend on it.
    pub threads: usize,
    /// `"curve"`: learning curves over d (Fig. 3, 5); `"bars"`: final rewards (Fig. 7).
    pub figure: Figure,
    /// From the second stage on, train each encoder from the previous stage's kept one, plus
    /// one fresh restart, on the shorter budget below (off: the paper's relearning from
    /// scratch; see `docs/experiments.md`, "The warm start").
    pub warm_start: bool,
    /// The share of `train.epochs` and `train.min_steps` a warm-started training gets.
    pub warm_start_budget: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Figure {
    Curve,
    Bars,
}

impl Default for ExperimentConfig {
    fn default() -> Self {
        let methods = ["mtlrp", "lrp-4", "pca-20", "raw", "true-position", "random"];
        ExperimentConfig {
            title: "reinforcement learning curves".into(),
            methods: methods.iter().map(|m| m.parse().expect("valid method names")).collect(),
            repetitions: 10,
            episodes_per_task: 40,
            retrain_every: 1,
            seed: 1,
            threads: 0,
            figure: Figure::Curve,
            warm_start: false,
            warm_start_budget: 0.25,
        }
    }
}

impl ExperimentConfig {
    pub(super) fn validate(&self, check: &Checker) -> Result<(), Error> {
        let e = self;
        let (n, expected) = (e.methods.len(), "from 1 to 64 methods, none twice");
        check.require((1..=64).contains(&n), "experiment.methods", expected, n)?;
        check.unique("experiment.methods", expected, &e.methods)?;
        check.count("experiment.repetitions", e.repetitions, 1, 1000)?;
        check.count("experiment.episodes_per_task", e.episodes_per_task, 1, 100_000)?;
        check.count("experiment.retrain_every", e.retrain_every, 1, 100_000)?;
        let b = e.warm_start_budget;
        check.require(b > 0.0 && b <= 1.0, "experiment.warm_start_budget", "a share in (0, 1]", b)?;
        let expected = "0 (all cores) or a thread count up to 1 024";
        check.require(e.threads <= 1024, "experiment.threads", expected, e.threads)
    }
}
