//! The representation layer: one trait for "observation → state", behind which the RL stage
//! sees every representation — learned encoders from checkpoints (MT-LRP, LRP), PCA, raw
//! pixels and the true position — and everything about learned encoders: training them
//! ([`training`], through the model crate; [`resumable`]: `mtlrp train`, which can be stopped
//! and resumed), their checkpoints ([`checkpoint`]), their loss on a
//! dataset ([`loss_report`]), what they learned ([`inspect`]: Fig. 4, Fig. 6, gate metrics),
//! the states they write ([`states`]) and how fast they train ([`bench`]).

pub mod bench;
pub mod checkpoint;
pub mod geometry;
pub mod inspect;
pub mod learned;
pub mod loss_report;
pub mod pca;
pub mod position_fit;
pub mod resumable;
pub mod spread;
pub mod states;
pub mod train_log;
pub mod training;

use ndarray::{Array2, ArrayView2};

use crate::dataset::Dataset;
use crate::error::{Error, Result};
use pca::Pca;

/// What an encoder may read of a step: the pixels, and — for the true-position baseline only —
/// the ground-truth position.
#[derive(Debug, Clone, Copy)]
pub struct EncoderInput<'a> {
    /// [n, N] observations.
    pub pixels: ArrayView2<'a, f32>,
    /// [n, 2] true positions, where known.
    pub positions: Option<ArrayView2<'a, f32>>,
}

impl<'a> EncoderInput<'a> {
    pub fn of_dataset(d: &'a Dataset) -> Self {
        EncoderInput { pixels: d.observations.view(), positions: d.positions().map(|p| p.view()) }
    }
}

/// States and the detected task (gate) of each row.
#[derive(Debug, Clone, PartialEq)]
pub struct Encoded {
    /// [n, M].
    pub states: Array2<f32>,
    /// The most active gate of each row; all 0 for encoders without a gate.
    pub gates: Vec<usize>,
}

/// `Send`, so that the repetitions of an experiment can act on worker threads.
pub trait StateEncoder: Send {
    fn name(&self) -> String;
    fn state_dim(&self) -> usize;
    /// Gate units (1 for encoders without a task detector).
    fn n_gates(&self) -> usize {
        1
    }
    /// The observation width it reads, where it reads pixels (not the true position).
    fn n_inputs(&self) -> Option<usize>;
    fn encode(&self, input: EncoderInput) -> Result<Encoded>;
}

fn ungated(states: Array2<f32>) -> Encoded {
    let gates = vec![0; states.nrows()];
    Encoded { states, gates }
}

/// Raw observations as the state (M = N).
pub struct RawPixels {
    pub n_inputs: usize,
}

impl StateEncoder for RawPixels {
    fn name(&self) -> String {
        "raw".into()
    }

    fn state_dim(&self) -> usize {
        self.n_inputs
    }

    fn n_inputs(&self) -> Option<usize> {
        Some(self.n_inputs)
    }

    fn encode(&self, input: EncoderInput) -> Result<Encoded> {
        Ok(ungated(input.pixels.to_owned()))
    }
}

/// The upper baseline: the controlled car's true position on the image plane (M = 2).
pub struct TruePosition;

impl StateEncoder for TruePosition {
    fn name(&self) -> String {
        "true-position".into()
    }

    fn state_dim(&self) -> usize {
        2
    }

    fn n_inputs(&self) -> Option<usize> {
        None
    }

    fn encode(&self, input: EncoderInput) -> Result<Encoded> {
        let positions = input.positions.ok_or_else(|| {
            Error::input(
                "the true-position baseline",
                "needs the ground-truth array `positions`, which this dataset lacks",
            )
        })?;
        Ok(ungated(positions.to_owned()))
    }
}

/// PCA on the observations.
pub struct PcaEncoder {
    pub pca: Pca,
}

impl StateEncoder for PcaEncoder {
    fn name(&self) -> String {
        format!("pca-{}", self.pca.components.nrows())
    }

    fn state_dim(&self) -> usize {
        self.pca.components.nrows()
    }

    fn n_inputs(&self) -> Option<usize> {
        Some(self.pca.components.ncols())
    }

    fn encode(&self, input: EncoderInput) -> Result<Encoded> {
        Ok(ungated(self.pca.transform(input.pixels)))
    }
}
