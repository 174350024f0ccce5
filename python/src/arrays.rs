//! numpy arrays in and out: observations arrive as `[n, N]` or `[n, H, W, C]` float32 arrays
//! (the Python side makes them contiguous float32) and leave as fresh arrays.

use ndarray::{Array2, ArrayView2};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// `observations` as an `[n, N]` view: every axis after the first is flattened row-major, as
/// mtlrp's datasets store images (index (y·W + x)·C + c).
pub fn rows<'a>(observations: &'a PyReadonlyArrayDyn<'_, f32>, what: &str) -> PyResult<ArrayView2<'a, f32>> {
    let shape = observations.shape();
    if shape.is_empty() {
        return Err(PyValueError::new_err(format!("{what}: expected an array [n, ...] of observations, got a scalar")));
    }
    let n = shape[0];
    let width: usize = shape[1..].iter().product();
    let values = observations.as_slice().map_err(|_| PyValueError::new_err(format!("{what}: not contiguous")))?;
    ArrayView2::from_shape((n, width), values).map_err(|e| PyValueError::new_err(format!("{what}: {e}")))
}

/// A 2-D array as a numpy array.
pub fn to_numpy<'py, T: numpy::Element + Clone>(py: Python<'py>, a: Array2<T>) -> PyResult<Bound<'py, PyAny>> {
    let (n, m) = a.dim();
    let values = a.as_standard_layout().iter().cloned().collect::<Vec<T>>();
    Ok(PyArray1::from_vec(py, values).reshape([n, m])?.into_any())
}
