//! mtlrp: multi-task learning with robotic priors (Raffin et al., "Unsupervised learning of
//! state representations for multiple tasks"), on a multi-task slot-car racing simulator.
//!
//! The library is built in layers; a module imports only from the layers below its own
//! (`tests/it/layers.rs` checks it), so it can be read bottom-up:
//!
//! 1. **leaf** — [`error`], [`stats`], [`io`] (atomic writes, JSON, PNG), [`plot`], [`progress`]
//!    and [`config`] (one file per section);
//! 2. **data** — [`dataset`]: experiences and their `.npz` files;
//! 3. **simulation** — [`sim`]: the simulator, policies, rollouts, collection, calibration,
//!    rendered frames;
//! 4. **representation** — [`representation`]: the encoder trait (MT-LRP, LRP, PCA, raw
//!    pixels, true position), checkpoints, the bridge to the training loop of `mtlrp-model`,
//!    loss reports, inspection (Fig. 4, Fig. 6);
//! 5. **RL** — [`rl`]: kNN-TD policies per gate, their evaluation and saved agents;
//! 6. **experiment** — [`experiment`]: the protocol's jobs, results, sweeps and `reproduce`.
//!
//! The command line (`src/cli/`, in the binary) sits on top and only parses, calls and prints.

pub mod error;
pub mod stats;

pub mod io;
pub mod plot;
pub mod progress;

pub mod config;

pub mod dataset;

pub mod sim;

pub mod representation;

pub mod rl;

pub mod experiment;

pub use error::{Error, Result};
