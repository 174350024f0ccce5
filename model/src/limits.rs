//! The encoder shapes mtlrp trains.
//!
//! The configuration checks ([`crate::EncoderConfig::check_shape`], and the command line's
//! config validation) and the checkpoint loader share these bounds, so that a hand-edited
//! config or checkpoint file cannot make the program allocate a huge blank encoder before
//! its record is read. A leaf of the crate: it imports nothing.

/// Most inputs per observation, N (the slot-car task has 16 × 16 × 3 = 768).
pub const MAX_INPUTS: usize = 1 << 20;

/// Most gate units, T.
pub const MAX_GATES: usize = 64;

/// Largest state dimension, M.
pub const MAX_STATE_DIM: usize = 64;

/// Most layers of φ_pre (0 is the identity).
pub const MAX_PHI_PRE_LAYERS: usize = 4;

/// Widest layer of φ_pre.
pub const MAX_PHI_PRE_WIDTH: usize = 4096;

/// Most weights of one encoder, normalisation included: 2²⁶ f32, 256 MiB. Each bound above
/// holds alone, but together (2²⁰ inputs into 4 096 φ_pre units) they would make 16 GiB.
pub const MAX_PARAMETERS: usize = 1 << 26;

/// Most weights of one population (members × weights per member): 2²⁸ f32, 1 GiB, which
/// Adam's two moments and the gradients make about 4 GiB. Trainings of one shape train in as
/// many populations as it takes to stay below it; one training's restarts cannot be split.
pub const MAX_POPULATION_PARAMETERS: usize = 1 << 28;
