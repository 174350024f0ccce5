//! `agent.json`: a representation (a PCA fit, or the path of an encoder checkpoint) and its
//! policies, so that an agent can be loaded and evaluated again.

use burn::tensor::Device;
use serde::{Deserialize, Serialize};
use std::path::{Component, Path, PathBuf};

use super::TaskPolicies;
use crate::error::{Error, Result};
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

/// `target` relative to the folder `base` (both taken as absolute paths from the working
/// directory): what `agent.json` in `base` records of its checkpoint, so that the agent's folder
/// and its checkpoint can move together. Where no relative path exists (another drive on
/// Windows), the absolute path.
pub fn relative_path(base: &Path, target: &Path) -> Result<PathBuf> {
    // Lexically: `a/../b` is `b` (as the shell's `cd` takes it, not through symbolic links).
    let absolute = |p: &Path| -> Result<PathBuf> {
        let mut clean = PathBuf::new();
        for part in std::path::absolute(p).map_err(|e| Error::io(p, e))?.components() {
            match part {
                Component::ParentDir => _ = clean.pop(),
                Component::CurDir => {}
                other => clean.push(other),
            }
        }
        Ok(clean)
    };
    let (base, target) = (absolute(base)?, absolute(target)?);
    let (b, t): (Vec<Component>, Vec<Component>) = (base.components().collect(), target.components().collect());
    if b.first() != t.first() {
        return Ok(target);
    }
    let common = b.iter().zip(&t).take_while(|(x, y)| x == y).count();
    let mut relative: PathBuf = b[common..].iter().map(|_| Component::ParentDir).collect();
    relative.extend(&t[common..]);
    Ok(relative)
}

/// Loads `agent.json`.
pub fn load_agent(path: &Path) -> Result<SavedAgent> {
    read_json(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_paths_climb_out_of_the_base_and_into_the_target() {
        let rel = |base: &str, target: &str| relative_path(Path::new(base), Path::new(target)).unwrap();
        assert_eq!(rel("/runs/rl", "/runs/ckpt"), PathBuf::from("../ckpt"));
        assert_eq!(rel("/runs/rl", "/runs/rl/encoder"), PathBuf::from("encoder"));
        assert_eq!(rel("/a/b/c", "/x/y"), PathBuf::from("../../../x/y"));
        assert_eq!(rel("/runs/rl", "/runs/rl"), PathBuf::from(""));
        assert_eq!(rel("/runs/./rl/../agents", "/runs/ckpt"), PathBuf::from("../ckpt"));
        let cwd = std::env::current_dir().unwrap();
        assert_eq!(rel("out", "ckpt"), PathBuf::from("../ckpt"), "relative paths from {}", cwd.display());
    }
}
