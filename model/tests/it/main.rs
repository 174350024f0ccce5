//! The model crate's integration tests, one binary: a module per part of the model. One binary
//! links Burn (and, with `--features wgpu`, the wgpu stack) once instead of once per file.
//!
//! Run one part with a name filter, e.g. the backend-agreement tests:
//! `cargo test --release -p mtlrp-model --features flex,wgpu --test it -- backends::`.

mod common;

mod backends;
mod loss;
mod metrics;
mod model;
mod population;
mod train;
