//! Glorot (Xavier) uniform initialisation from a seeded generator of our own.
//!
//! Burn's backends draw random numbers from one generator per backend, shared by every thread:
//! two encoders initialised at the same time (parallel repetitions of an experiment) would
//! interleave their draws, and the same seed would not give the same weights. Drawing the
//! weights here, on the CPU, from a generator owned by the caller makes initialisation depend
//! on the seed alone.

use burn::module::Param;
use burn::tensor::{Device, Tensor, TensorData};
use rand::rngs::ChaCha8Rng;
use rand::RngExt;

/// A parameter of `shape` drawn from U(−a, a), a = √(6 / (fan_in + fan_out)) (Glorot & Bengio
/// 2010, gain 1).
pub fn xavier_uniform<const D: usize>(
    rng: &mut ChaCha8Rng,
    shape: [usize; D],
    fan_in: usize,
    fan_out: usize,
    device: &Device,
) -> Param<Tensor<D>> {
    let bound = (6.0 / (fan_in + fan_out) as f64).sqrt() as f32;
    let n: usize = shape.iter().product();
    let values: Vec<f32> = (0..n).map(|_| rng.random_range(-bound..bound)).collect();
    Param::from_tensor(Tensor::from_data(TensorData::new(values, shape), device))
}

/// A parameter of zeros.
pub fn zeros<const D: usize>(shape: [usize; D], device: &Device) -> Param<Tensor<D>> {
    Param::from_tensor(Tensor::zeros(shape, device))
}
