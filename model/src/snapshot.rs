//! Stopping and resuming a population's training ([`crate::train`](mod@crate::train)): the state after
//! a finished epoch — every member's weights, Adam's moments and step counts, the records so
//! far — as a value the observer receives ([`crate::TrainObserver::on_snapshot`]) and as three
//! files in a folder:
//!
//! - `population.bpk`: the stacked weights (a Burn record, which keeps the parameters' ids);
//! - `optimizer.bpk`: Adam's state, keyed by those ids;
//! - `progress.json`: the epochs finished, every member's records and failure, the groups'
//!   input normalisations.
//!
//! Everything else a training needs — the split, the minibatch order of the epochs still to
//! come — follows from the seeds, so a resumed training takes the same steps as one that was
//! never stopped and ends with the same bits (`model/tests/it/population.rs`).

use std::path::Path;

use burn::module::Module;
use burn::optim::OptimizerRecord;
use burn::store::RecordError;
use burn::tensor::Device;
use serde::{Deserialize, Serialize};

use crate::encoder::{Encoder, EncoderConfig};
use crate::loss::{EpochRecord, LossValues};
use crate::normalization::NormStats;
use crate::population::Population;

const POPULATION_FILE: &str = "population.bpk";
const OPTIMIZER_FILE: &str = "optimizer.bpk";
const PROGRESS_FILE: &str = "progress.json";

/// A population's training after `epoch` finished epochs.
pub struct Snapshot {
    pub(crate) population: Population,
    pub(crate) optimizer: OptimizerRecord,
    pub(crate) progress: Progress,
}

/// The plain-data part of a [`Snapshot`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct Progress {
    pub epoch: usize,
    /// Every member's epoch records, member r = g·K + k.
    pub histories: Vec<Vec<EpochRecord>>,
    /// The epoch and mean terms where a member's loss stopped being finite.
    pub failed: Vec<Option<(usize, LossValues)>>,
    /// Each group's input normalisation (fitted on its training split).
    pub means: Vec<Vec<f32>>,
    pub stds: Vec<f32>,
}

impl Snapshot {
    /// Epochs finished.
    pub fn epoch(&self) -> usize {
        self.progress.epoch
    }

    /// Number of members R.
    pub fn len(&self) -> usize {
        self.progress.histories.len()
    }

    /// Whether there are no members (never, for a snapshot of a training).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Member `r`'s epoch records so far.
    pub fn history(&self, r: usize) -> &[EpochRecord] {
        &self.progress.histories[r]
    }

    /// Whether member `r`'s loss stopped being finite.
    pub fn has_failed(&self, r: usize) -> bool {
        self.progress.failed[r].is_some()
    }

    /// Member `r` as an ordinary encoder, with its group's normalisation.
    pub fn member(&self, r: usize) -> Encoder {
        let groups = self.progress.stds.len();
        let g = r / (self.len() / groups.max(1)).max(1);
        self.population.member(r, &self.stats(g))
    }

    pub(crate) fn stats(&self, g: usize) -> NormStats {
        NormStats { mean: self.progress.means[g].clone(), std: self.progress.stds[g] }
    }

    /// Writes the three files into `dir` (which must exist).
    pub fn save(self, dir: &Path) -> Result<(), RecordError> {
        let json = serde_json::to_string(&self.progress).map_err(|e| RecordError::Io(e.to_string()))?;
        self.population.save_file(dir.join(POPULATION_FILE))?;
        self.optimizer.save(dir.join(OPTIMIZER_FILE))?;
        std::fs::write(dir.join(PROGRESS_FILE), json).map_err(|e| RecordError::Io(e.to_string()))
    }

    /// Reads a snapshot of a population of `config`'s shape from `dir`, onto `device` (with
    /// autodiff added: it is for training on).
    pub fn load(dir: &Path, config: &EncoderConfig, device: &Device) -> Result<Self, RecordError> {
        let device = &device.clone().inner().autodiff();
        let io = |file: &str, e: &dyn std::fmt::Display| RecordError::Io(format!("{}: {e}", dir.join(file).display()));
        let text = std::fs::read_to_string(dir.join(PROGRESS_FILE)).map_err(|e| io(PROGRESS_FILE, &e))?;
        let progress: Progress = serde_json::from_str(&text).map_err(|e| io(PROGRESS_FILE, &e))?;
        let r = progress.histories.len();
        let groups = progress.stds.len();
        if r == 0
            || groups == 0
            || !r.is_multiple_of(groups)
            || progress.failed.len() != r
            || progress.means.len() != groups
        {
            let message =
                format!("{r} members' records, {} failures and {groups} groups do not fit", progress.failed.len());
            return Err(io(PROGRESS_FILE, &message));
        }
        if progress.means.iter().any(|m| m.len() != config.n_inputs()) {
            return Err(io(PROGRESS_FILE, &format!("normalisations of another width than {}", config.n_inputs())));
        }
        let blank = Population::init(config, &vec![0; r], device).expect("r > 0 members");
        let record = burn::store::ModuleRecord::load(dir.join(POPULATION_FILE)).map_err(|e| io(POPULATION_FILE, &e))?;
        let population = blank.try_load_record(record).map_err(|e| {
            let hint = "a snapshot of an earlier mtlrp, whose stacked weights were named `first`, cannot be \
                        resumed: train again without --resume";
            io(POPULATION_FILE, &format!("{e} ({hint})"))
        })?;
        if population.len() != r {
            return Err(io(POPULATION_FILE, &format!("{} members, progress.json has {r}", population.len())));
        }
        let optimizer = OptimizerRecord::load(dir.join(OPTIMIZER_FILE)).map_err(|e| io(OPTIMIZER_FILE, &e))?;
        Ok(Self { population, optimizer, progress })
    }
}
