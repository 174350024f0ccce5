//! `mtlrp loss`: every term of an encoder's loss on a dataset.

use std::collections::BTreeMap;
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
    pub unweighted: BTreeMap<String, f64>,
    /// The weight ω of each term in the total (0 for a term that does not train: task
    /// coherence switched off, or for LRP).
    pub weights: BTreeMap<String, f64>,
    /// ω · term, each.
    pub weighted: BTreeMap<String, f64>,
    /// Mean over the batches of the weighted total Σ ω · term (Eq. 3): what training minimises.
    pub weighted_total: f64,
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
    let loss = cfg.loss.to_model();
    let values = final_loss(&encoder.valid(), &transitions, &indices, b, &loss, seed);
    let (terms, weights) = (values.as_array(), loss.weights(encoder.n_gates()));
    let by_name = |v: &dyn Fn(usize) -> f64| (0..TERM_NAMES.len()).map(|i| (TERM_NAMES[i].to_string(), v(i))).collect();
    Ok(LossReport {
        transitions: transitions.len(),
        batches: transitions.len().div_ceil(b),
        batch_size: b,
        seed,
        unweighted: by_name(&|i| terms[i]),
        weights: by_name(&|i| weights[i]),
        weighted: by_name(&|i| weights[i] * terms[i]),
        weighted_total: values.total,
    })
}
