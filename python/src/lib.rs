//! `mtlrp._native`: the slot-car simulator, encoder checkpoints and saved agents of mtlrp for
//! Python. The package `mtlrp` (python/mtlrp) wraps them in a `gymnasium.Env`, a Gymnasium
//! wrapper and a recorder; this module only converts arrays and errors.

mod agent;
mod arrays;
mod encoder;
mod slot_car;

use pyo3::prelude::*;

/// mtlrp's errors as Python exceptions: bad input (a file, a key, an array) is a `ValueError`,
/// anything else a `RuntimeError`; the message is the CLI's.
pub(crate) fn to_py(err: mtlrp::Error) -> PyErr {
    match err.exit_code() {
        2 => pyo3::exceptions::PyValueError::new_err(err.to_string()),
        _ => pyo3::exceptions::PyRuntimeError::new_err(err.to_string()),
    }
}

/// The Burn device of the backend named `name` (ndarray, flex, wgpu, cuda where built).
pub(crate) fn open_backend(name: &str) -> PyResult<burn::tensor::Device> {
    let backend: mtlrp_model::Backend = name.parse().map_err(|e: mtlrp_model::BackendError| to_py(e.into()))?;
    backend.open().map_err(|e| to_py(e.into()))
}

/// The derived seed of stream `stream` of item `index` of a run seeded `seed`: episode `index`
/// of `mtlrp collect --seed seed` starts its simulator from `derive_seed(seed, index, 0)`.
#[pyfunction]
fn derive_seed(seed: u64, index: u64, stream: u64) -> u64 {
    mtlrp::stats::derive_seed(seed, index, stream)
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<slot_car::SlotCar>()?;
    m.add_class::<encoder::Encoder>()?;
    m.add_class::<agent::Agent>()?;
    m.add_function(wrap_pyfunction!(derive_seed, m)?)?;
    Ok(())
}
