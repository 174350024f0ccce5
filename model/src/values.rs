//! Tensors read back to the host, whatever float type the backend stores them in.

use burn::tensor::Tensor;

/// A tensor's values as f32, in row-major order.
pub fn f32_values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().convert::<f32>().try_to_vec::<f32>().expect("float data converts to f32")
}

/// A tensor's values as f64, in row-major order.
pub fn f64_values<const D: usize>(t: Tensor<D>) -> Vec<f64> {
    t.into_data().convert::<f64>().try_to_vec::<f64>().expect("float data converts to f64")
}
