//! `agent.json`: a representation (a PCA fit, or the path of an encoder checkpoint) and its
//! policies, so that an agent can be loaded and evaluated again.

use burn::tensor::Device;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

use super::TaskPolicies;
use crate::error::Result;
use crate::io::read_json;
use crate::representation::learned::LearnedEncoder;
use crate::representation::pca::Pca;
use crate::representation::{PcaEncoder, RawPixels, StateEncoder, TruePosition};

/// A representation that can be rebuilt from `agent.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EncoderSpec {
    Raw {
        n_inputs: usize,
    },
    TruePosition,
    Pca(Pca),
    /// An encoder checkpoint folder (MT-LRP or LRP).
    Checkpoint {
        path: PathBuf,
    },
}

impl EncoderSpec {
    /// The encoder; a relative checkpoint path is taken relative to `base` (the folder of the
    /// `agent.json` that names it); a checkpoint loads on `device`.
    pub fn build(&self, base: &Path, device: &Device) -> Result<Box<dyn StateEncoder>> {
        Ok(match self {
            EncoderSpec::Raw { n_inputs } => Box::new(RawPixels { n_inputs: *n_inputs }),
            EncoderSpec::TruePosition => Box::new(TruePosition),
            EncoderSpec::Pca(pca) => Box::new(PcaEncoder { pca: pca.clone() }),
            EncoderSpec::Checkpoint { path } => Box::new(LearnedEncoder::load(&base.join(path), device)?),
        })
    }
}

/// What `agent.json` holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SavedAgent {
    pub method: String,
    pub encoder: EncoderSpec,
    pub policies: TaskPolicies,
}

/// Loads `agent.json`.
pub fn load_agent(path: &Path) -> Result<SavedAgent> {
    read_json(path)
}
