//! MT-LRP and LRP encoders loaded from checkpoints, behind [`StateEncoder`].

use ndarray::Array2;
use std::path::{Path, PathBuf};

use burn::tensor::Device;
use mtlrp_model::Encoder;

use super::checkpoint::{self, Checkpoint};
use super::{Encoded, EncoderInput, StateEncoder};
use crate::config::EncoderKind;
use crate::error::{Error, Result};
use crate::stats::argmax;

pub struct LearnedEncoder {
    pub checkpoint: Checkpoint,
    pub path: PathBuf,
}

impl LearnedEncoder {
    pub fn load(path: &Path, device: &Device) -> Result<Self> {
        Ok(LearnedEncoder { checkpoint: checkpoint::load(path, device)?, path: path.to_path_buf() })
    }

    pub fn encoder(&self) -> &Encoder {
        &self.checkpoint.encoder
    }

    /// States [n, M] and gate probabilities χ [n, T] of raw observations.
    pub fn states_and_gates(&self, input: EncoderInput) -> Result<(Array2<f32>, Array2<f32>)> {
        let (n, width) = input.pixels.dim();
        let e = self.encoder();
        if width != e.n_inputs() {
            return Err(Error::Checkpoint {
                path: self.path.clone(),
                message: format!(
                    "the encoder takes observations of width {}, the data have width {width}",
                    e.n_inputs()
                ),
            });
        }
        let pixels = input.pixels.as_standard_layout();
        let (states, gates) = e.encode(pixels.as_slice().expect("standard layout"), 1024);
        let states = Array2::from_shape_vec((n, e.state_dim()), states).expect("M values per row");
        let gates = Array2::from_shape_vec((n, e.n_gates()), gates).expect("T values per row");
        Ok((states, gates))
    }
}

/// The most active gate of each row of χ.
pub fn argmax_rows(gates: &Array2<f32>) -> Vec<usize> {
    gates.rows().into_iter().map(|r| argmax(r.as_slice().expect("contiguous rows"))).collect()
}

impl StateEncoder for LearnedEncoder {
    fn name(&self) -> String {
        let m = &self.checkpoint.meta;
        match m.method {
            EncoderKind::Mtlrp => format!("mtlrp (T = {}, M = {})", m.n_gates, m.state_dim),
            EncoderKind::Lrp => format!("lrp-{}", m.state_dim),
        }
    }

    fn state_dim(&self) -> usize {
        self.checkpoint.meta.state_dim
    }

    fn n_gates(&self) -> usize {
        self.checkpoint.meta.n_gates
    }

    fn n_inputs(&self) -> Option<usize> {
        Some(self.encoder().n_inputs())
    }

    fn encode(&self, input: EncoderInput) -> Result<Encoded> {
        let (states, gates) = self.states_and_gates(input)?;
        Ok(Encoded { gates: argmax_rows(&gates), states })
    }
}
