//! `mtlrp loss`: every term of an encoder's loss on a dataset.

use std::path::Path;

use burn::module::Module;
use mtlrp_model::train::final_loss;
use mtlrp_model::TERM_NAMES;

use super::training::transitions;
use crate::config::Config;
use crate::dataset::Dataset;
use crate::error::{Error, Result};

/// `mtlrp loss`: every term of an encoder's loss on a dataset.
#[derive(Debug, Clone, serde::Serialize)]
pub struct LossReport {
    pub transitions: usize,
    pub batches: usize,
    pub batch_size: usize,
    /// The seed of the batches' shuffle (the training's, from the checkpoint).
    pub seed: u64,
    /// Mean over the batches of each term, unweighted (`l1` is Σ |φ's weights|).
    pub terms: std::collections::BTreeMap<String, f64>,
    /// Mean over the batches of the weighted total: Σ ω·term + the L1 weight × `l1`.
    pub total: f64,
}

/// Evaluates the loss of `encoder` on every transition of `data`, in minibatches of
/// `cfg.train.batch_size` cut from one fixed shuffle seeded by `seed`, with the pairs and
/// weights of training: the batches of the final loss that training reports
/// (`mtlrp_model::train::final_loss`). Batches in file order would each hold about one
/// episode, where task separation has no pairs. On the data an encoder was trained on, with
/// nothing held out and its training seed, this is `meta.json`'s `final_loss`. `data_path`
/// names the dataset in errors.
pub fn evaluate_loss(
    encoder: &mtlrp_model::Encoder,
    data: &Dataset,
    data_path: &Path,
    cfg: &Config,
    seed: u64,
) -> Result<LossReport> {
    let arrays = data.transition_arrays();
    let transitions = transitions(&arrays, data);
    if transitions.n_inputs != encoder.n_inputs() {
        let message = format!("width {}, but the encoder takes {}", transitions.n_inputs, encoder.n_inputs());
        return Err(Error::dataset(data_path, "observations", message));
    }
    let b = cfg.train.batch_size;
    let indices: Vec<usize> = (0..transitions.len()).collect();
    let values = final_loss(&encoder.valid(), &transitions, &indices, b, &cfg.loss.to_model(), seed);
    let terms = TERM_NAMES.iter().zip(values.as_array()).map(|(n, v)| (n.to_string(), v)).collect();
    Ok(LossReport {
        transitions: transitions.len(),
        batches: transitions.len().div_ceil(b),
        batch_size: b,
        seed,
        terms,
        total: values.total,
    })
}
