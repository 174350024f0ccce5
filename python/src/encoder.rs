//! An encoder checkpoint folder (MT-LRP or LRP) loaded as `mtlrp encode` loads it.

use numpy::PyReadonlyArrayDyn;
use pyo3::prelude::*;
use std::path::PathBuf;

use mtlrp::representation::learned::LearnedEncoder;
use mtlrp::representation::EncoderInput;

use crate::arrays::{rows, to_numpy};
use crate::{open_backend, to_py};

#[pyclass(module = "mtlrp._native")]
pub struct Encoder {
    inner: LearnedEncoder,
}

#[pymethods]
impl Encoder {
    /// Loads the checkpoint folder `path` on `backend` (ndarray, flex, wgpu, cuda where built).
    #[new]
    #[pyo3(signature = (path, backend="ndarray"))]
    fn new(path: PathBuf, backend: &str) -> PyResult<Self> {
        let device = open_backend(backend)?;
        Ok(Encoder { inner: LearnedEncoder::load(&path, &device).map_err(to_py)? })
    }

    /// States [n, M] and gate probabilities χ [n, T] of observations [n, ...] (float32 in
    /// [0, 1], as the simulator gives them), computed without the GIL.
    fn encode<'py>(
        &self,
        py: Python<'py>,
        observations: PyReadonlyArrayDyn<'py, f32>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let pixels = rows(&observations, "observations")?;
        let input = EncoderInput { pixels, positions: None };
        let (states, gates) = py.detach(|| self.inner.states_and_gates(input)).map_err(to_py)?;
        Ok((to_numpy(py, states)?, to_numpy(py, gates)?))
    }

    #[getter]
    fn state_dim(&self) -> usize {
        self.inner.encoder().state_dim()
    }

    #[getter]
    fn n_gates(&self) -> usize {
        self.inner.encoder().n_gates()
    }

    #[getter]
    fn n_inputs(&self) -> usize {
        self.inner.encoder().n_inputs()
    }
}
