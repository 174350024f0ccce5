//! Figures and result files.

pub mod frames;
pub mod inspect;
pub mod plot;
pub mod reproduce;
