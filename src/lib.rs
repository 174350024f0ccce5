//! mtlrp: multi-task learning with robotic priors (Raffin et al., "Unsupervised learning of
//! state representations for multiple tasks"), on a multi-task slot-car racing simulator.
//!
//! Data flows one way: [`env`] → [`collect`] → [`dataset`] → training (crate `mtlrp-model`)
//! → checkpoint → RL → results → [`report`].

pub mod atomic;
pub mod calibrate;
pub mod checkpoint;
pub mod collect;
pub mod config;
pub mod dataset;
pub mod encoders;
pub mod env;
pub mod error;
pub mod experiment;
pub mod policy;
pub mod report;
pub mod rl;
pub mod rollout;
pub mod training;

pub use error::{Error, Result};
