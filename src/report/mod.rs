//! Figures and result files.

pub mod frames;
