//! Backends and the devices the model runs on.
//!
//! Burn 0.22 picks its backend at run time through a [`Device`] value; which backends exist
//! in a binary is fixed when it is built (cargo features `flex`, `wgpu`, `cuda`; ndarray is
//! always there). [`Backend`] names them, so a command-line flag can choose one:
//!
//! ```
//! use mtlrp_model::Backend;
//! let backend: Backend = "ndarray".parse().unwrap();
//! let device = backend.device().unwrap();
//! assert!(Backend::built().contains(&Backend::Ndarray));
//! ```
//!
//! Training needs the autodiff decorator ([`Device::autodiff`]); evaluation and checkpoint
//! loading do not. Records are backend-free: a checkpoint saved on one backend loads on any.

use std::fmt;
use std::str::FromStr;

use burn::tensor::{Device, Tensor};

/// A Burn backend, built into this binary or not.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Backend {
    /// burn-ndarray on the CPU: the default.
    Ndarray,
    /// burn-flex, Burn's pure-Rust CPU backend (feature `flex`).
    Flex,
    /// wgpu on the best GPU the system offers (Vulkan, Metal, DX12; feature `wgpu`).
    Wgpu,
    /// CUDA device 0 (feature `cuda`).
    Cuda,
}

/// A backend that cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum BackendError {
    #[error("unknown backend '{name}': expected one of {}", names(&Backend::ALL))]
    Unknown { name: String },
    #[error(
        "backend '{backend}' is not built into this binary (built: {}); rebuild with `cargo build --release --features {backend}`",
        names(&Backend::built())
    )]
    NotBuilt { backend: Backend },
    #[error("backend '{backend}' is built but could not start: {message}")]
    Unavailable { backend: Backend, message: String },
}

impl Backend {
    /// Every backend the project knows, built or not.
    pub const ALL: [Backend; 4] = [Backend::Ndarray, Backend::Flex, Backend::Wgpu, Backend::Cuda];

    /// The name the command line and the files use.
    pub fn name(self) -> &'static str {
        match self {
            Backend::Ndarray => "ndarray",
            Backend::Flex => "flex",
            Backend::Wgpu => "wgpu",
            Backend::Cuda => "cuda",
        }
    }

    /// Whether this binary was built with the backend.
    pub fn is_built(self) -> bool {
        match self {
            Backend::Ndarray => true,
            Backend::Flex => cfg!(feature = "flex"),
            Backend::Wgpu => cfg!(feature = "wgpu"),
            Backend::Cuda => cfg!(feature = "cuda"),
        }
    }

    /// Whether the backend computes on the CPU's cores, which threads running side by side
    /// share out (ndarray, flex), rather than on one GPU that queues what every thread sends.
    pub fn runs_on_cpu(self) -> bool {
        matches!(self, Backend::Ndarray | Backend::Flex)
    }

    /// The backends built into this binary.
    pub fn built() -> Vec<Backend> {
        Backend::ALL.into_iter().filter(|b| b.is_built()).collect()
    }

    /// The backend's device, without autodiff. GPU devices start lazily: use [`Self::open`]
    /// to find out now whether one works.
    // `Device::ndarray()` is deprecated in Burn 0.22 in favour of `flex`; the project keeps
    // ndarray as its default CPU backend, so the deprecation is allowed in this one place.
    #[allow(deprecated)]
    pub fn device(self) -> Result<Device, BackendError> {
        match self {
            Backend::Ndarray => Ok(Device::ndarray()),
            #[cfg(feature = "flex")]
            Backend::Flex => Ok(Device::flex()),
            #[cfg(feature = "wgpu")]
            Backend::Wgpu => Ok(Device::wgpu(burn::tensor::DeviceKind::DefaultDevice)),
            #[cfg(feature = "cuda")]
            Backend::Cuda => Ok(Device::cuda(0)),
            #[allow(unreachable_patterns)]
            backend => Err(BackendError::NotBuilt { backend }),
        }
    }

    /// The backend's device after one small computation on it succeeded: a GPU backend
    /// without a usable GPU (no driver, no adapter) is an error here rather than a panic in
    /// the middle of a run.
    pub fn open(self) -> Result<Device, BackendError> {
        // The panic hook is process-wide: probes take turns, so that each restores the hook it
        // found (a poisoned lock only means an earlier probe panicked, which it catches).
        static PROBE: std::sync::Mutex<()> = std::sync::Mutex::new(());
        let _turn = PROBE.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        let device = self.device()?;
        let probe = device.clone();
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(|_| {}));
        let result = std::panic::catch_unwind(move || {
            let x = Tensor::<1>::from_floats([1.0, 2.0], &probe);
            x.sum().into_scalar::<f32>()
        });
        std::panic::set_hook(previous);
        match result {
            Ok(3.0) => Ok(device),
            Ok(v) => Err(BackendError::Unavailable { backend: self, message: format!("1 + 2 gave {v}") }),
            Err(payload) => Err(BackendError::Unavailable { backend: self, message: panic_message(&payload) }),
        }
    }
}

fn panic_message(payload: &Box<dyn std::any::Any + Send>) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "it panicked".to_string()
    }
}

fn names(backends: &[Backend]) -> String {
    backends.iter().map(|b| b.name()).collect::<Vec<_>>().join(", ")
}

impl fmt::Display for Backend {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Backend {
    type Err = BackendError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Backend::ALL.into_iter().find(|b| b.name() == s).ok_or_else(|| BackendError::Unknown { name: s.to_string() })
    }
}

/// The built backends besides ndarray that the agreement tests compare with it (both crates'
/// suites use this). A GPU backend that cannot start here (no driver) is left out with a note on
/// stderr, unless the environment sets `MTLRP_REQUIRE_GPU_BACKENDS`, as CI does where a device
/// must be there: then its error is returned.
pub fn backends_to_compare() -> Result<Vec<Backend>, BackendError> {
    let required = std::env::var_os("MTLRP_REQUIRE_GPU_BACKENDS").is_some();
    let mut backends = Vec::new();
    for backend in Backend::built().into_iter().filter(|&b| b != Backend::Ndarray) {
        match backend.open() {
            Ok(_) => backends.push(backend),
            Err(e) if !required && matches!(backend, Backend::Wgpu | Backend::Cuda) => {
                eprintln!("note: {backend} left out of the comparison with ndarray: {e}");
            }
            Err(e) => return Err(e),
        }
    }
    Ok(backends)
}

/// The plain ndarray CPU device (no autodiff): for inference and loading checkpoints.
pub fn ndarray_device() -> Device {
    Backend::Ndarray.device().expect("ndarray is always built")
}

/// The ndarray CPU device with autodiff: what training uses by default.
pub fn ndarray_autodiff_device() -> Device {
    ndarray_device().autodiff()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_names_list_the_choices() {
        for b in Backend::ALL {
            assert_eq!(b.name().parse::<Backend>(), Ok(b));
        }
        let err = "tpu".parse::<Backend>().unwrap_err().to_string();
        assert_eq!(err, "unknown backend 'tpu': expected one of ndarray, flex, wgpu, cuda");
    }

    #[test]
    fn a_backend_not_built_is_an_error_naming_the_built_ones() {
        for b in Backend::ALL.into_iter().filter(|b| !b.is_built()) {
            let err = b.device().unwrap_err().to_string();
            assert!(err.contains(&format!("backend '{b}' is not built")), "{err}");
            assert!(err.contains("built: ndarray"), "{err}");
            assert!(err.contains(&format!("--features {b}")), "{err}");
        }
        assert_eq!(Backend::built()[0], Backend::Ndarray);
    }

    #[test]
    fn ndarray_opens() {
        assert!(Backend::Ndarray.open().is_ok());
    }
}
