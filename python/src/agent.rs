//! A saved agent (`agent.json`, written by `mtlrp rl` or an experiment) as `mtlrp act` loads it.

use numpy::{PyArray1, PyReadonlyArrayDyn};
use pyo3::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use mtlrp::representation::{EncoderInput, StateEncoder};
use mtlrp::rl::act::decide;
use mtlrp::rl::saved::{load_agent, SavedAgent};

use crate::arrays::{rows, to_numpy};
use crate::{open_backend, to_py};

#[pyclass(module = "mtlrp._native")]
pub struct Agent {
    agent: SavedAgent,
    // A pyclass is shared between Python threads; the encoders are only `Send`.
    encoder: Mutex<Box<dyn StateEncoder>>,
}

#[pymethods]
impl Agent {
    /// Loads `agent.json`; the checkpoint it names is found relative to its folder.
    #[new]
    #[pyo3(signature = (path, backend="ndarray"))]
    fn new(path: PathBuf, backend: &str) -> PyResult<Self> {
        let device = open_backend(backend)?;
        let agent = load_agent(&path).map_err(to_py)?;
        let base = path.parent().unwrap_or(Path::new("."));
        let encoder = agent.encoder.build(base, &device).map_err(to_py)?;
        Ok(Agent { agent, encoder: Mutex::new(encoder) })
    }

    /// `mtlrp act` on observations [n, ...]: (actions [n] (−1 where the detected task has no
    /// policy), q_values [n, actions], gates [n], states [n, M]). `positions` [n, 2] only for a
    /// true-position agent.
    #[pyo3(signature = (observations, positions=None))]
    fn decide<'py>(
        &self,
        py: Python<'py>,
        observations: PyReadonlyArrayDyn<'py, f32>,
        positions: Option<PyReadonlyArrayDyn<'py, f32>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let pixels = rows(&observations, "observations")?;
        let positions = positions.as_ref().map(|p| rows(p, "positions")).transpose()?;
        let input = EncoderInput { pixels, positions };
        let d = py
            .detach(|| {
                let encoder = self.encoder.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
                decide(&self.agent, encoder.as_ref(), input)
            })
            .map_err(to_py)?;
        let actions = PyArray1::from_vec(py, d.actions.to_vec()).into_any();
        let gates = PyArray1::from_vec(py, d.gates.to_vec()).into_any();
        let out = (actions, to_numpy(py, d.q_values)?, gates, to_numpy(py, d.states)?);
        Ok(out.into_pyobject(py)?.into_any())
    }

    /// The method the agent was learnt for (`mtlrp`, `lrp-4`, `pca-20`, …).
    #[getter]
    fn method(&self) -> String {
        self.agent.method.clone()
    }
}
