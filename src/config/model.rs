//! `[model]`: which encoder to learn and its shape (paper §4).

use serde::{Deserialize, Serialize};

use super::Checker;
use crate::error::Error;
use mtlrp_model::limits::{MAX_GATES, MAX_PHI_PRE_LAYERS, MAX_PHI_PRE_WIDTH, MAX_STATE_DIM};
use mtlrp_model::EncoderConfig;

/// Which encoder to learn (`[model]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModelConfig {
    /// `"mtlrp"` (gated network, Eq. 2) or `"lrp"` (one linear map).
    pub method: EncoderKind,
    /// T: gate units of MT-LRP (more than the number of tasks).
    pub gates: usize,
    /// M: state dimension of MT-LRP (per task).
    pub state_dim: usize,
    /// M of the LRP baseline (the paper reports LRP-4; LRP-2 too).
    pub lrp_state_dim: usize,
    /// MT-LRP's φ_pre, features shared by every task before the gating tensor: `[]` is the
    /// identity (the paper's experiments), `[F]` one linear layer of F features, `[H, F]` a
    /// ReLU layer of H units and then F features (and so on).
    pub phi_pre: Vec<usize>,
}

impl Default for ModelConfig {
    fn default() -> Self {
        ModelConfig { method: EncoderKind::Mtlrp, gates: 5, state_dim: 2, lrp_state_dim: 4, phi_pre: Vec::new() }
    }
}

/// Which network an encoder is: what `mtlrp train` learns and what a checkpoint holds. (The
/// methods an experiment compares, baselines included, are [`super::Method`].)
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum EncoderKind {
    Mtlrp,
    Lrp,
}

impl ModelConfig {
    /// The network to train for `kind` on observations of width `n_inputs`.
    pub fn encoder(&self, kind: EncoderKind, n_inputs: usize) -> EncoderConfig {
        match kind {
            EncoderKind::Mtlrp => EncoderConfig::gated(n_inputs, self.gates, self.state_dim, self.phi_pre.clone()),
            EncoderKind::Lrp => EncoderConfig::lrp(n_inputs, self.lrp_state_dim),
        }
    }

    pub(super) fn validate(&self, check: &Checker) -> Result<(), Error> {
        let (gates, dims) = (1..=MAX_GATES, 1..=MAX_STATE_DIM);
        let expected = format!("from 1 to {MAX_GATES} gate units");
        check.require(gates.contains(&self.gates), "model.gates", &expected, self.gates)?;
        let expected = format!("from 1 to {MAX_STATE_DIM}");
        check.require(dims.contains(&self.state_dim), "model.state_dim", &expected, self.state_dim)?;
        check.require(dims.contains(&self.lrp_state_dim), "model.lrp_state_dim", &expected, self.lrp_state_dim)?;
        let widths_ok = self.phi_pre.len() <= MAX_PHI_PRE_LAYERS
            && self.phi_pre.iter().all(|w| (1..=MAX_PHI_PRE_WIDTH).contains(w));
        let expected = format!(
            "at most {MAX_PHI_PRE_LAYERS} layer widths, each from 1 to {MAX_PHI_PRE_WIDTH} ([] for the identity)"
        );
        check.require(widths_ok, "model.phi_pre", &expected, &self.phi_pre)
    }
}
