//! Figures and result files.

pub mod frames;
pub mod plot;
