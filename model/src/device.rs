//! Devices the model runs on.
//!
//! Burn 0.22 picks its backend at run time through a [`Device`] value. Training needs the
//! autodiff decorator; evaluation and checkpoint loading do not.

use burn::tensor::Device;

/// The plain ndarray CPU device (no autodiff): for inference and loading checkpoints.
///
/// `Device::ndarray()` is deprecated in Burn 0.22 in favour of `flex`; the project keeps
/// ndarray as its default CPU backend, so the deprecation is allowed in this one place.
#[allow(deprecated)]
pub fn ndarray_device() -> Device {
    Device::ndarray()
}

/// The ndarray CPU device with autodiff: what training uses by default.
pub fn ndarray_autodiff_device() -> Device {
    ndarray_device().autodiff()
}

/// `device` with autodiff enabled (a no-op when it already has it).
pub fn with_autodiff(device: &Device) -> Device {
    if device.is_autodiff() {
        device.clone()
    } else {
        device.clone().autodiff()
    }
}
