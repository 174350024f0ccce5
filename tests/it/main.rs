//! The `mtlrp` crate's integration tests, one binary: a module per part of the product. One
//! binary links Burn once, where a binary per file linked it ten times over. The fuzzer
//! (`tests/fuzz.rs`) has a binary of its own: it installs a global allocator.
//!
//! Run one part with a name filter:
//! `cargo test --release --workspace --features flex,wgpu --test it -- bad_input::`
//! (the README's feature set, so that the build is the suite's).

mod common;

mod bad_input;
mod cli;
mod dataset;
mod disk_faults;
mod encoder;
mod experiment;
mod export;
mod kill_points;
mod layers;
mod own_data;
mod rl;
mod simulator;
mod srl_zoo;
