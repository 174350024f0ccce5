//! The simulator of `mtlrp collect` behind a small class; `mtlrp.SlotCarEnv` (python/mtlrp/env.py)
//! turns it into a `gymnasium.Env`.

use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::Path;

use mtlrp::config::{Config, Overrides};
use mtlrp::sim::env::SlotCarEnv;

use crate::to_py;

#[pyclass(module = "mtlrp._native")]
pub struct SlotCar {
    env: SlotCarEnv,
    pixels: Vec<f32>,
}

/// The config of `path` (defaults without one), with `env_json`'s keys (a JSON object of
/// `[env]` keys) laid over its `[env]` section, validated as `mtlrp` validates a config file.
fn env_config(path: Option<&str>, env_json: &str) -> Result<Config, mtlrp::Error> {
    let (text, source) = match path {
        Some(p) => (std::fs::read_to_string(p).map_err(|e| mtlrp::Error::read(Path::new(p), e))?, p.to_string()),
        None => (String::new(), "<gymnasium.make>".to_string()),
    };
    let keys: serde_json::Map<String, serde_json::Value> = serde_json::from_str(env_json)
        .map_err(|e| mtlrp::Error::input("the environment's keyword arguments", e.to_string()))?;
    let mut overrides = Overrides::default();
    for (key, value) in keys {
        let value = toml::Value::try_from(&value).map_err(|e| {
            mtlrp::Error::input(format!("the keyword argument {key}"), format!("not a TOML value ({e}): {value}"))
        })?;
        overrides.insert(format!("env.{key}"), value);
    }
    overrides.apply(&text, Path::new(&source))
}

#[pymethods]
impl SlotCar {
    /// `config`: a config file whose `[env]` is used (None: the defaults); `env_json`: a JSON
    /// object of `[env]` keys laid over it (`{"n_cars": 3, "cue": "dynamic"}`).
    #[new]
    #[pyo3(signature = (config=None, env_json="{}"))]
    fn new(config: Option<&str>, env_json: &str) -> PyResult<Self> {
        let cfg = env_config(config, env_json).map_err(to_py)?;
        let env = SlotCarEnv::new(&cfg.env);
        let pixels = vec![0.0; env.observation_len()];
        Ok(SlotCar { env, pixels })
    }

    /// Starts an episode of `task` whose randomness is all fixed by `seed`; returns the first
    /// observation [S, S, 3].
    fn reset<'py>(&mut self, py: Python<'py>, task: usize, seed: u64) -> PyResult<Bound<'py, PyAny>> {
        if task >= self.env.n_tasks() {
            return Err(PyValueError::new_err(format!("task {task}: the scenario has {} tasks", self.env.n_tasks())));
        }
        self.env.reset(task, seed);
        self.observation(py)
    }

    /// Drives the controlled car at velocity `action`: (observation, reward, crashed, done).
    fn step<'py>(&mut self, py: Python<'py>, action: usize) -> PyResult<(Bound<'py, PyAny>, f64, bool, bool)> {
        if action >= self.env.n_actions() {
            return Err(PyValueError::new_err(format!("action {action}: there are {} actions", self.env.n_actions())));
        }
        let step = self.env.step(action);
        Ok((self.observation(py)?, step.reward, step.crashed, step.done))
    }

    /// What the simulator knows and a learner must not: the task, the controlled car's (x, y)
    /// and lap progress, and the uncontrolled cars' (x, y).
    fn truth<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let t = self.env.ground_truth();
        let info = PyDict::new(py);
        info.set_item("task", t.task)?;
        info.set_item("position", (t.position[0], t.position[1]))?;
        info.set_item("progress", t.progress)?;
        let others: Vec<(f64, f64)> = t.distractors().iter().map(|d| (d[0], d[1])).collect();
        info.set_item("distractors", others)?;
        Ok(info)
    }

    /// The scene at the render resolution, [H, W, 3] uint8.
    fn render_high<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let side = self.env.high_size();
        let bytes: Vec<u8> = self.env.render_high().iter().map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8).collect();
        Ok(PyArray1::from_vec(py, bytes).reshape([side, side, 3])?.into_any())
    }

    #[getter]
    fn n_tasks(&self) -> usize {
        self.env.n_tasks()
    }

    #[getter]
    fn n_actions(&self) -> usize {
        self.env.n_actions()
    }

    #[getter]
    fn image_size(&self) -> usize {
        self.env.config().image_size
    }

    #[getter]
    fn episode_steps(&self) -> usize {
        self.env.config().episode_steps
    }

    #[getter]
    fn velocities(&self) -> Vec<f64> {
        self.env.config().velocities.clone()
    }

    /// The `[env]` as JSON, as `mtlrp collect` stores it in a dataset's `scenario` array.
    #[getter]
    fn scenario(&self) -> String {
        self.env.config().to_json()
    }
}

impl SlotCar {
    fn observation<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.env.observe(&mut self.pixels);
        let side = self.env.config().image_size;
        Ok(PyArray1::from_slice(py, &self.pixels).reshape([side, side, 3])?.into_any())
    }
}
