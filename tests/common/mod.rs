//! Helpers shared by the integration tests: paths of the shipped configs and fixtures, the
//! `mtlrp` binary, random data and hand-made datasets.

// Each test binary uses only some of these.
#![allow(dead_code)]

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
    Dataset { observations: obs, actions, rewards, episode_starts: starts, ground_truth: None }
        .write_npz(path)
        .unwrap();
}

/// Every backend built besides ndarray. A GPU backend that cannot start (no Vulkan driver) is
/// left out with a note, unless `MTLRP_REQUIRE_GPU_BACKENDS` is set, as CI sets it.
pub fn other_backends() -> Vec<mtlrp_model::Backend> {
    use mtlrp_model::Backend;
    let required = std::env::var_os("MTLRP_REQUIRE_GPU_BACKENDS").is_some();
    Backend::built()
        .into_iter()
        .filter(|&b| b != Backend::Ndarray)
        .filter(|&b| match b.open() {
            Ok(_) => true,
            Err(e) if !required && matches!(b, Backend::Wgpu | Backend::Cuda) => {
                eprintln!("note: {b} left out: {e}");
                false
            }
            Err(e) => panic!("{e}"),
        })
        .collect()
}
