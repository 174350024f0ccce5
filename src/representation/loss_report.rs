//! `mtlrp loss`: every term of an encoder's loss on a dataset.

use std::path::Path;

use burn::module::Module;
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
    /// Mean over the batches of each unweighted term, and of the weighted total.
    pub terms: std::collections::BTreeMap<String, f64>,
    pub total: f64,
}

/// Evaluates the loss of `encoder` over consecutive batches of `cfg.train.batch_size`
/// transitions in file order (a last batch of fewer than two transitions is left out), with
/// the pairs and weights of training. `data_path` names the dataset in errors.
pub fn evaluate_loss(
    encoder: &mtlrp_model::Encoder,
    data: &Dataset,
    data_path: &Path,
    cfg: &Config,
) -> Result<LossReport> {
    let arrays = data.transition_arrays();
    let transitions = transitions(&arrays, data);
    if transitions.n_inputs != encoder.n_inputs() {
        let message = format!("width {}, but the encoder takes {}", transitions.n_inputs, encoder.n_inputs());
        return Err(Error::dataset(data_path, "observations", message));
    }
    let model = encoder.valid();
    let stats = model.normalization.stats();
    let device = model.normalization.mean.val().device();
    let loss = cfg.loss.to_model();
    let b = cfg.train.batch_size;
    let indices: Vec<usize> = (0..transitions.len()).collect();
    let mut sums = vec![0.0; TERM_NAMES.len() + 1];
    let mut batches = 0;
    for chunk in indices.chunks(b).filter(|c| c.len() >= 2) {
        let batch = mtlrp_model::Batch::gather(&transitions, chunk, &stats, &device);
        let values = mtlrp_model::loss_terms(&model, &batch, &loss).values().as_array();
        sums.iter_mut().zip(values).for_each(|(s, v)| *s += v);
        batches += 1;
    }
    let mean = |s: f64| if batches > 0 { s / batches as f64 } else { 0.0 };
    let terms = TERM_NAMES.iter().zip(&sums).map(|(n, &s)| (n.to_string(), mean(s))).collect();
    Ok(LossReport {
        transitions: transitions.len(),
        batches,
        batch_size: b,
        terms,
        total: mean(sums[TERM_NAMES.len()]),
    })
}
