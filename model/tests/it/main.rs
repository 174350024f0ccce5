//! The model crate's integration tests, one binary: a module per part of the model. One binary
//! links Burn (and, with `--features wgpu`, the wgpu stack) once instead of once per file.
//!
//! Run one part with a name filter, e.g. the backend-agreement tests:
//! `cargo test --release --workspace --features flex,wgpu --test it -- backends::` (the README's
//! command: `-p mtlrp-model` alone would resolve other features of Burn's dependencies and
//! rebuild it).

mod common;

mod backends;
mod loss;
mod metrics;
mod model;
mod population;
mod reference;
mod train;
