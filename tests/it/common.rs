//! Helpers shared by the integration tests: paths of the shipped configs and fixtures, the
//! `mtlrp` binary, random data and hand-made datasets.

use assert_cmd::Command;
use ndarray::{Array1, Array2};
use std::path::{Path, PathBuf};

use mtlrp::config::{Config, EnvConfig};
use mtlrp::dataset::Dataset;
use mtlrp::sim::collect::collect;
use mtlrp::sim::policy::RandomPolicy;

/// `configs/NAME` of this repository.
pub fn config_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("configs").join(name)
}

/// `configs/NAME`, loaded.
pub fn load_config(name: &str) -> Config {
    Config::load(&config_path(name)).unwrap()
}

/// `tests/fixtures/NAME`.
pub fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures").join(name)
}

/// An experiment of two methods (one trained), two repetitions and two stages, in about 2 s:
/// for tests that kill, starve or fault a whole run.
pub const TINY_EXPERIMENT: &str = r#"
[experiment]
title = "tiny"
methods = ["mtlrp", "pca-20"]
repetitions = 2
episodes_per_task = 2
retrain_every = 1

[train]
min_steps = 40
"#;

/// A sweep of two points over [`TINY_EXPERIMENT`], which must be written beside it as
/// `experiment.toml`.
pub const TINY_SWEEP: &str = r#"
base = "experiment.toml"

[set]
"experiment.methods" = ["lrp-2"]
"experiment.repetitions" = 1

[grid]
"train.lr" = [0.005, 0.002]
"#;

/// The `mtlrp` binary of this build.
pub fn mtlrp() -> Command {
    Command::cargo_bin("mtlrp").unwrap()
}

/// `mtlrp ARGS`, which must succeed.
pub fn mtlrp_ok(args: &[&str]) {
    mtlrp().args(args).assert().success();
}

/// Rounds of `episodes_per_task` episodes per task of a uniformly random driver, ε-greedy
/// with `epsilon` (the same random driver either way, but other draws), recorded with `seed`.
pub fn random_data(env: &EnvConfig, epsilon: f64, episodes_per_task: usize, seed: u64) -> Dataset {
    collect(env, RandomPolicy { n_actions: env.velocities.len() }, epsilon, episodes_per_task, seed, |_| {}).0
}

/// Writes a dataset of the given arrays, without ground truth, to `path`.
pub fn write_dataset(path: &Path, obs: Array2<f32>, actions: Array1<i64>, rewards: Array1<f32>, starts: Array1<bool>) {
    Dataset { observations: obs, actions, rewards, episode_starts: starts, ground_truth: None, scenario: None }
        .write_npz(path)
        .unwrap();
}

/// Every backend built besides ndarray that starts here (see
/// `mtlrp_model::device::backends_to_compare`).
pub fn other_backends() -> Vec<mtlrp_model::Backend> {
    mtlrp_model::device::backends_to_compare().unwrap_or_else(|e| panic!("{e}"))
}

/// Copies the folder `from` (and its subfolders) to `to`.
pub fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let path = entry.unwrap().path();
        let target = to.join(path.file_name().unwrap());
        if path.is_dir() {
            copy_dir(&path, &target);
        } else {
            std::fs::copy(&path, &target).unwrap();
        }
    }
}
