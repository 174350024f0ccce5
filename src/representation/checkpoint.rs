//! Encoder checkpoints: a folder with the Burn record (`encoder.bpk`), the resolved config the
//! encoder was trained with (`config.json`) and metadata (`meta.json`: method, shapes, input
//! normalisation, format version, dataset fingerprint). A checkpoint is written into a
//! temporary folder beside its destination and renamed into place, so a reader (or a run that
//! was killed) never sees half of one.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

use burn::tensor::Device;
use mtlrp_model::{Encoder, EncoderConfig, RECORD_FILE};

use crate::config::{Config, EncoderKind};
use crate::dataset::Dataset;
use crate::error::{Error, Result};
use crate::io::write_json;

/// Bumped whenever the layout of a checkpoint changes incompatibly.
pub const FORMAT_VERSION: u32 = 1;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Meta {
    pub format_version: u32,
    pub method: EncoderKind,
    /// N.
    pub n_inputs: usize,
    /// T (1 for LRP).
    pub n_gates: usize,
    /// M.
    pub state_dim: usize,
    /// MT-LRP's φ_pre layer widths (empty: the identity; absent in checkpoints from before
    /// φ_pre existed, which all have the identity).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub phi_pre: Vec<usize>,
    pub normalization: NormalizationMeta,
    pub dataset: DatasetMeta,
    /// Epochs and Adam steps of the kept training.
    pub epochs: usize,
    #[serde(default)]
    pub steps: usize,
    /// The kept encoder's loss over its training data in fixed minibatches.
    #[serde(default)]
    pub final_loss: f64,
    /// Which restart was kept, and every restart's final loss (see `train.restarts`); `null`
    /// for a restart whose loss stopped being finite.
    #[serde(default)]
    pub restart: usize,
    #[serde(default)]
    pub restart_final_losses: Vec<Option<f64>>,
    pub seed: u64,
    pub mtlrp_version: String,
    /// Present while the training is not finished: the checkpoint of its last finished epoch,
    /// which `mtlrp train --resume` continues (see [`crate::representation::resumable`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unfinished: Option<Unfinished>,
    /// FNV-1a 64 of `encoder.bpk`'s bytes, checked on load: a damaged or swapped record is
    /// refused instead of encoding with other weights (a check against accidents, not an
    /// adversary). Absent in checkpoints from before it existed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub record_checksum: Option<String>,
}

/// The state of a training that was stopped (or is running).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Unfinished {
    /// The epochs the whole training runs (`epochs` above counts those finished).
    pub planned_epochs: usize,
    /// What `final_loss` and `restart_final_losses` hold meanwhile.
    pub note: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NormalizationMeta {
    /// How inputs are normalised; the values themselves are in the record.
    pub kind: String,
    /// The global standard deviation inputs are divided by.
    pub global_std: f32,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DatasetMeta {
    pub rows: usize,
    pub transitions: usize,
    /// FNV-1a 64 of the observations, actions, rewards and episode starts.
    pub fingerprint: String,
    /// Where the rows came from; absent in checkpoints from before it was recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub origin: Option<DataOrigin>,
    /// The simulator's `[env]` the rows were collected in (origin "simulator" only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scenario: Option<serde_json::Value>,
}

/// Whether an encoder's data came from mtlrp's simulator (the dataset's `scenario` array),
/// and so whether its policies can be evaluated there.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum DataOrigin {
    #[serde(rename = "simulator")]
    Simulator,
    #[serde(rename = "own data")]
    OwnData,
}

impl DatasetMeta {
    pub fn of(data: &Dataset) -> Self {
        let scenario = data.scenario.as_deref().and_then(|json| serde_json::from_str(json).ok());
        DatasetMeta {
            rows: data.len(),
            transitions: data.transition_rows().len(),
            fingerprint: fingerprint(data),
            origin: Some(if scenario.is_some() { DataOrigin::Simulator } else { DataOrigin::OwnData }),
            scenario,
        }
    }
}

/// FNV-1a 64: cheap, stable across platforms and Rust versions.
struct Fnv1a(u64);

impl Default for Fnv1a {
    fn default() -> Self {
        Fnv1a(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv1a {
    fn eat(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
}

/// FNV-1a 64 over the arrays a learner sees.
pub fn fingerprint(data: &Dataset) -> String {
    let mut h = Fnv1a::default();
    data.observations.iter().for_each(|v| h.eat(&v.to_le_bytes()));
    data.actions.iter().for_each(|v| h.eat(&v.to_le_bytes()));
    data.rewards.iter().for_each(|v| h.eat(&v.to_le_bytes()));
    data.episode_starts.iter().for_each(|&v| h.eat(&[v as u8]));
    format!("{:016x}", h.0)
}

/// A loaded checkpoint.
#[derive(Debug)]
pub struct Checkpoint {
    pub encoder: Encoder,
    pub meta: Meta,
    pub config: Config,
}

impl Meta {
    pub fn encoder_config(&self) -> EncoderConfig {
        match self.method {
            EncoderKind::Mtlrp => {
                EncoderConfig::gated(self.n_inputs, self.n_gates, self.state_dim, self.phi_pre.clone())
            }
            EncoderKind::Lrp => EncoderConfig::lrp(self.n_inputs, self.state_dim),
        }
    }

    /// What a hand-edited meta.json must still be: shapes within what mtlrp trains (so that the
    /// loader cannot allocate a huge blank encoder), an LRP without gates, a usable std.
    fn check(&self) -> std::result::Result<(), String> {
        self.encoder_config().check_shape()?;
        if self.method == EncoderKind::Lrp && (self.n_gates != 1 || !self.phi_pre.is_empty()) {
            return Err(format!(
                "keys `n_gates` and `phi_pre`: an LRP encoder has 1 gate and no phi_pre, not {} and {:?}",
                self.n_gates, self.phi_pre
            ));
        }
        let std = self.normalization.global_std;
        if !(std.is_finite() && std > 0.0) {
            return Err(format!("key `normalization.global_std`: expected a positive number, found {std}"));
        }
        Ok(())
    }
}

fn bad(dir: &Path, message: impl Into<String>) -> Error {
    Error::Checkpoint { path: dir.to_path_buf(), message: message.into() }
}

/// Writes `encoder` with its metadata and config to the folder `dir`, atomically.
pub fn save(dir: &Path, encoder: &Encoder, meta: &Meta, config: &Config) -> Result<()> {
    save_with(dir, encoder, meta, config, |_| Ok(()))
}

/// [`save`], with `extras` writing further files (a training log, a figure) into the staged
/// folder before it replaces `dir`: a kill leaves the old checkpoint or the whole new one.
pub fn save_with(
    dir: &Path,
    encoder: &Encoder,
    meta: &Meta,
    config: &Config,
    extras: impl FnOnce(&Path) -> Result<()>,
) -> Result<()> {
    let parent = dir.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
    let prefix = crate::io::temporary_prefix(dir);
    crate::io::remove_stale_temporaries(parent, &prefix);
    let tmp =
        tempfile::Builder::new().prefix(&prefix).tempdir_in(parent).map_err(|e| crate::io::temporary_error(dir, e))?;
    let staging = tmp.path().to_path_buf();
    let named = |e: Error| at_destination(e, &staging, dir);
    let record =
        encoder.save(tmp.path()).map_err(|e| Error::Write { path: dir.join(RECORD_FILE), message: e.to_string() })?;
    let meta = Meta { record_checksum: Some(checksum_of(&record)?), ..meta.clone() };
    write_json(&tmp.path().join("meta.json"), &meta).map_err(named)?;
    write_json(&tmp.path().join("config.json"), config).map_err(named)?;
    extras(tmp.path()).map_err(named)?;
    let staged = tmp.keep();
    replace_dir(&staged, dir)
}

/// `e`, naming the path in `dir` that it was staged for instead of the one in `staging` (a
/// user knows the checkpoint's folder, not the hidden one it is written in first).
fn at_destination(e: Error, staging: &Path, dir: &Path) -> Error {
    let moved = |path: PathBuf| path.strip_prefix(staging).map_or(path.clone(), |rest| dir.join(rest));
    match e {
        Error::Write { path, message } => Error::Write { path: moved(path), message },
        Error::Io { path, source } => Error::Io { path: moved(path), source },
        other => other,
    }
}

/// The files a checkpoint folder holds (the record, its metadata, the training's log and curve,
/// an export): nothing else is ever replaced or deleted with it.
const CHECKPOINT_FILES: [&str; 7] =
    [RECORD_FILE, "meta.json", "config.json", "train_log.csv", "loss.png", "encoder.safetensors", RESUME_DIR];

/// The folder inside a checkpoint of an unfinished training that holds what `--resume` needs.
pub const RESUME_DIR: &str = "resume";

/// `Ok` when a checkpoint may be written to `dir`: it does not exist, or it is a checkpoint
/// folder (only [`CHECKPOINT_FILES`]) and `replace` allows replacing it. Anything else — a file,
/// a folder with other files, a checkpoint without `replace` — is an error that says so, before
/// any work is done.
pub fn check_output(dir: &Path, replace: bool) -> Result<()> {
    let what = || format!("--out {}", dir.display());
    if dir.is_file() {
        return Err(Error::input(what(), "is a file; a checkpoint is a folder: choose a folder path"));
    }
    let Ok(entries) = std::fs::read_dir(dir) else { return Ok(()) };
    let names: Vec<String> = entries.flatten().map(|e| e.file_name().to_string_lossy().into_owned()).collect();
    if let Some(other) = names.iter().find(|n| !CHECKPOINT_FILES.contains(&n.as_str())) {
        return Err(Error::input(
            what(),
            format!("holds {other:?}, which is not a checkpoint's file; choose an empty or new folder"),
        ));
    }
    if names.iter().any(|n| n == RESUME_DIR) && !replace {
        return Err(Error::input(
            what(),
            "holds a stopped training: `--resume` continues it (with the same config, data and seed), \
             --force starts over",
        ));
    }
    if !names.is_empty() && !replace {
        return Err(Error::input(what(), "holds a checkpoint already; --force replaces it"));
    }
    Ok(())
}

/// Moves `staged` to `dir`, replacing an earlier checkpoint there (kept until the new one is in
/// place).
fn replace_dir(staged: &Path, dir: &Path) -> Result<()> {
    check_output(dir, true)?;
    let old = if dir.exists() {
        // Named after the staged folder, so that a killed run's leftover is removed as stale.
        let mut old = staged.as_os_str().to_owned();
        old.push("-old");
        let old = std::path::PathBuf::from(old);
        std::fs::rename(dir, &old).map_err(|e| Error::io(dir, e))?;
        Some(old)
    } else {
        None
    };
    std::fs::rename(staged, dir).map_err(|e| Error::io(dir, e))?;
    if let Some(old) = old {
        std::fs::remove_dir_all(&old).map_err(|e| Error::io(&old, e))?;
    }
    Ok(())
}

/// Writes the encoder of a loaded checkpoint to `path` as safetensors (see
/// [`Encoder::export_safetensors`]), with the metadata a reader needs to use it.
pub fn export_safetensors(checkpoint: &Checkpoint, path: &Path) -> Result<()> {
    let m = &checkpoint.meta;
    let method = serde_json::to_value(m.method).expect("serialises").as_str().unwrap_or_default().to_string();
    let forward = match m.method {
        EncoderKind::Mtlrp => {
            "x = (o - normalization.mean) / normalization.std; \
             chi = softmax(x @ net.gate.weight.T + net.gate.bias); \
             f = x, then for each layer K of net.phi_pre: f = f @ W.T + b, with a ReLU between layers; \
             s_i = sum_k chi_k <net.g[k, i, :], f>"
        }
        EncoderKind::Lrp => "x = (o - normalization.mean) / normalization.std; s = net.w @ x",
    };
    let metadata = [
        ("mtlrp_method", method),
        ("mtlrp_n_inputs", m.n_inputs.to_string()),
        ("mtlrp_n_gates", m.n_gates.to_string()),
        ("mtlrp_state_dim", m.state_dim.to_string()),
        ("mtlrp_phi_pre", format!("{:?}", m.phi_pre)),
        ("mtlrp_forward", forward.to_string()),
    ];
    checkpoint
        .encoder
        .export_safetensors(path, &metadata)
        .map_err(|message| Error::Write { path: path.to_path_buf(), message })
}

/// Loads a checkpoint folder onto `device`, checking its format version and shapes.
pub fn load(dir: &Path, device: &Device) -> Result<Checkpoint> {
    if !dir.is_dir() {
        return Err(bad(dir, "not a checkpoint folder (expected encoder.bpk, meta.json and config.json in it)"));
    }
    let meta_path = dir.join("meta.json");
    let text = std::fs::read_to_string(&meta_path).map_err(|e| bad(dir, format!("cannot read meta.json: {e}")))?;
    let version: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| bad(dir, format!("meta.json is not valid JSON: {e}")))?;
    match version.get("format_version").and_then(|v| v.as_u64()) {
        Some(v) if v == FORMAT_VERSION as u64 => {}
        Some(v) => return Err(bad(dir, format!("format version {v}, but this mtlrp reads version {FORMAT_VERSION}"))),
        None => return Err(bad(dir, "meta.json has no `format_version`")),
    }
    let meta: Meta = serde_json::from_value(version).map_err(|e| bad(dir, format!("meta.json: {e}")))?;
    meta.check().map_err(|message| bad(dir, format!("meta.json: {message}")))?;
    if let Some(expected) = &meta.record_checksum {
        if &checksum_of(&dir.join(RECORD_FILE))? != expected {
            let message = format!("{RECORD_FILE} does not match the checksum in meta.json: it was damaged or replaced");
            return Err(bad(dir, message));
        }
    }
    let config_text = std::fs::read_to_string(dir.join("config.json"))
        .map_err(|e| bad(dir, format!("cannot read config.json: {e}")))?;
    let config = serde_json::from_str(&config_text)
        .and_then(Config::from_stored)
        .map_err(|e| bad(dir, format!("config.json: {e}")))?;
    // The ranges a config file must keep hold for the one a checkpoint carries.
    config.validate(&dir.join("config.json"))?;
    let encoder = meta
        .encoder_config()
        .load(dir, device)
        .map_err(|e| bad(dir, format!("{RECORD_FILE} does not hold the encoder meta.json describes: {e}")))?;
    Ok(Checkpoint { encoder, meta, config })
}

/// The FNV-1a 64 of the file at `path`, in hex.
fn checksum_of(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| Error::read(path, e))?;
    let mut h = Fnv1a::default();
    h.eat(&bytes);
    Ok(format!("{:016x}", h.0))
}

/// The path of a checkpoint's record.
pub fn record_path(dir: &Path) -> PathBuf {
    dir.join(RECORD_FILE)
}
