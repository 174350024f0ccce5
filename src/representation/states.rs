//! The `.npz` of `mtlrp encode`: what an encoder makes of a dataset, for an RL stage outside
//! mtlrp to read.

use std::path::Path;

use super::learned::argmax_rows;
use crate::error::Result;
use crate::io::write_atomic;

/// Writes `states` [n, M], `gates` χ [n, T] and `gate` (argmax) [n] to an `.npz`, atomically.
pub fn write_states(path: &Path, states: &ndarray::Array2<f32>, gates: &ndarray::Array2<f32>) -> Result<()> {
    let gate: ndarray::Array1<i64> = argmax_rows(gates).into_iter().map(|g| g as i64).collect();
    write_atomic(path, |w| {
        let mut npz = ndarray_npy::NpzWriter::new(w);
        let e = |e: ndarray_npy::WriteNpzError| e.to_string();
        npz.add_array("states", states).map_err(e)?;
        npz.add_array("gates", gates).map_err(e)?;
        npz.add_array("gate", &gate).map_err(e)?;
        npz.finish().map_err(e)?;
        Ok(())
    })
}
