//! Training an encoder on a dataset: the bridge from [`Dataset`] rows to the model crate's
//! borrowed [`Transitions`], the progress bar, and the per-epoch log (CSV and PNG).

use indicatif::{ProgressBar, ProgressStyle};
use std::fmt::Write as _;
use std::path::Path;

use burn::module::Module;
use burn::tensor::Device;
use mtlrp_model::{
    train_new, Backend, EpochRecord, TrainError, TrainObserver, TrainPlan, Trained, Transitions, TERM_NAMES,
};

use crate::checkpoint::{self, DatasetMeta, Meta, NormalizationMeta, FORMAT_VERSION};
use crate::config::{Config, Method};
use crate::dataset::Dataset;
use crate::error::{Error, Result};
use crate::report::plot::{line_chart, Labels, Series};

/// The per-transition arrays of a dataset, owned, for [`Transitions`] to borrow.
pub struct TransitionArrays {
    pub rows: Vec<usize>,
    pub actions: Vec<i64>,
    pub rewards: Vec<f32>,
    pub episodes: Vec<i64>,
}

impl TransitionArrays {
    pub fn of(data: &Dataset) -> Self {
        let rows = data.transition_rows();
        let ids = data.episode_ids();
        TransitionArrays {
            actions: rows.iter().map(|&r| data.actions[r]).collect(),
            rewards: rows.iter().map(|&r| data.rewards[r + 1]).collect(),
            episodes: rows.iter().map(|&r| ids[r] as i64).collect(),
            rows,
        }
    }

    /// The transitions over `data`'s observations (no copy).
    pub fn view<'a>(&'a self, data: &'a Dataset) -> Transitions<'a> {
        Transitions {
            observations: data.observations.as_slice().expect("datasets hold standard-layout observations"),
            n_inputs: data.observation_len(),
            rows: &self.rows,
            actions: &self.actions,
            rewards: &self.rewards,
            episodes: &self.episodes,
        }
    }
}

/// Trains the `method` encoder of `cfg` on `data`; `device` is the backend (autodiff is added).
pub fn train_encoder(
    cfg: &Config,
    method: Method,
    data: &Dataset,
    seed: u64,
    device: &Device,
    observer: &mut dyn TrainObserver,
) -> Result<Trained> {
    let arrays = TransitionArrays::of(data);
    let encoder_cfg = cfg.model.encoder(method, data.observation_len());
    let loss = cfg.loss.to_model();
    let train = cfg.train.to_model(seed);
    train_new(&encoder_cfg, &arrays.view(data), &loss, &train, device, observer).map_err(|e| match e {
        TrainError::InvalidData(message) => {
            Error::Dataset { path: "training data".into(), array: "transitions".into(), message }
        }
        other => Error::Training(other.to_string()),
    })
}

/// Metadata of an encoder trained on `data` with `cfg`.
pub fn meta_for(trained: &Trained, method: Method, data: &Dataset, cfg: &Config, seed: u64) -> Meta {
    let e = &trained.encoder;
    Meta {
        format_version: FORMAT_VERSION,
        method,
        n_inputs: e.n_inputs(),
        n_gates: e.n_gates(),
        state_dim: e.state_dim(),
        phi_pre: match e.config() {
            mtlrp_model::EncoderConfig::Gated(c) => c.phi_pre,
            mtlrp_model::EncoderConfig::Lrp(_) => Vec::new(),
        },
        normalization: NormalizationMeta {
            kind: "per-pixel mean subtracted, then divided by one global standard deviation (of the training split)"
                .into(),
            global_std: e.normalization.stats().std,
        },
        dataset: DatasetMeta::of(data),
        epochs: cfg.train.epochs,
        seed,
        mtlrp_version: env!("CARGO_PKG_VERSION").into(),
    }
}

/// Writes the checkpoint, `train_log.csv` and `loss.png` into `dir`.
pub fn save_trained(dir: &Path, trained: &Trained, meta: &Meta, cfg: &Config) -> Result<()> {
    checkpoint::save(dir, &trained.encoder, meta, cfg)?;
    crate::atomic::write_text(&dir.join("train_log.csv"), &log_csv(&trained.history))?;
    loss_curve(&dir.join("loss.png"), &trained.history)
}

/// One row per epoch: every training term, then every validation term.
pub fn log_csv(history: &[EpochRecord]) -> String {
    let mut names: Vec<String> = TERM_NAMES.iter().map(|n| n.to_string()).collect();
    names.push("total".into());
    let mut out = String::from("epoch,steps,seconds");
    for prefix in ["train", "validation"] {
        for n in &names {
            write!(out, ",{prefix}_{n}").expect("writing to a String");
        }
    }
    out.push('\n');
    for r in history {
        write!(out, "{},{},{:.6}", r.epoch, r.steps, r.seconds).expect("writing to a String");
        let validation = r.validation.as_ref().map(|v| v.as_array());
        for values in [Some(r.train.as_array()), validation] {
            for i in 0..names.len() {
                match values {
                    Some(v) => write!(out, ",{:.8}", v[i]),
                    None => write!(out, ","),
                }
                .expect("writing to a String");
            }
        }
        out.push('\n');
    }
    out
}

fn loss_curve(path: &Path, history: &[EpochRecord]) -> Result<()> {
    let mut series = vec![Series {
        name: "training loss".into(),
        points: history.iter().map(|r| (r.epoch as f64, r.train.total)).collect(),
        band: None,
    }];
    if history.iter().all(|r| r.validation.is_some()) && !history.is_empty() {
        series.push(Series {
            name: "validation loss".into(),
            points: history.iter().map(|r| (r.epoch as f64, r.validation.as_ref().map_or(0.0, |v| v.total))).collect(),
            band: None,
        });
    }
    line_chart(path, &Labels { title: "MT-LRP training", x: "epoch", y: "weighted loss" }, &series)
}

/// A progress bar over epochs that shows the latest loss; silent when stderr is not a terminal.
pub struct EpochBar(pub ProgressBar);

impl EpochBar {
    pub fn new() -> Self {
        let bar = ProgressBar::new(0);
        let style =
            ProgressStyle::with_template("training [{bar:30}] epoch {pos}/{len} {msg} eta {eta}").expect("template");
        bar.set_style(style.progress_chars("=> "));
        EpochBar(bar)
    }
}

impl Default for EpochBar {
    fn default() -> Self {
        Self::new()
    }
}

impl TrainObserver for EpochBar {
    fn on_start(&mut self, plan: &TrainPlan) {
        self.0.set_length(plan.epochs as u64);
    }

    fn on_epoch(&mut self, record: &EpochRecord) {
        self.0.set_message(format!("loss {:.4}", record.train.total));
        self.0.inc(1);
    }
}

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
/// the pairs and weights of training.
pub fn evaluate_loss(encoder: &mtlrp_model::Encoder, data: &Dataset, cfg: &Config) -> Result<LossReport> {
    let arrays = TransitionArrays::of(data);
    let transitions = arrays.view(data);
    if transitions.n_inputs != encoder.n_inputs() {
        let message = format!("width {}, but the encoder takes {}", transitions.n_inputs, encoder.n_inputs());
        return Err(Error::dataset(Path::new("--data"), "observations", message));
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

/// Writes `states` [n, M], `gates` χ [n, T] and `gate` (argmax) [n] to an `.npz`, atomically.
pub fn write_states(path: &Path, states: &ndarray::Array2<f32>, gates: &ndarray::Array2<f32>) -> Result<()> {
    let gate: ndarray::Array1<i64> =
        crate::encoders::learned::argmax_rows(gates).into_iter().map(|g| g as i64).collect();
    crate::atomic::write_atomic(path, |w| {
        let mut npz = ndarray_npy::NpzWriter::new(w);
        let e = |e: ndarray_npy::WriteNpzError| e.to_string();
        npz.add_array("states", states).map_err(e)?;
        npz.add_array("gates", gates).map_err(e)?;
        npz.add_array("gate", &gate).map_err(e)?;
        npz.finish().map_err(e)?;
        Ok(())
    })
}

/// `mtlrp bench train`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct TrainBench {
    pub backend: String,
    pub data: String,
    pub transitions: usize,
    pub batch_size: usize,
    pub gates: usize,
    pub state_dim: usize,
    pub n_inputs: usize,
    /// Median over the epochs after the first (warm-up).
    pub median_seconds_per_epoch: f64,
    pub min_seconds_per_epoch: f64,
    pub steps_per_second: f64,
    /// Peak resident memory of the process (VmHWM), in MiB, where the OS tells it.
    pub peak_memory_mib: Option<f64>,
}

/// Times MT-LRP training epochs on `data` (or on 8 000 synthetic transitions) on `backend`.
pub fn bench_train(data: Option<&Path>, epochs: usize, backend: Backend) -> Result<TrainBench> {
    let device = backend.open()?;
    let cfg = Config::default();
    let encoder_cfg = cfg.model.encoder(Method::Mtlrp, 768);
    let (label, transitions, seconds, steps) = match data {
        None => {
            let r = mtlrp_model::bench::bench_epoch(&encoder_cfg, epochs, &device);
            ("synthetic".to_string(), 8000 - 80, r.epoch_seconds, r.steps_per_epoch)
        }
        Some(path) => {
            let dataset = Dataset::read_npz(path)?;
            let mut cfg = cfg.clone();
            cfg.train.epochs = epochs;
            cfg.train.validation_fraction = 0.0;
            let trained = train_encoder(&cfg, Method::Mtlrp, &dataset, 0, &device, &mut mtlrp_model::Silent)?;
            let seconds = trained.history.iter().map(|r| r.seconds).collect();
            (path.display().to_string(), dataset.transition_rows().len(), seconds, trained.history[0].steps)
        }
    };
    let mut timed: Vec<f64> = seconds.iter().skip(1).copied().collect();
    timed.sort_by(f64::total_cmp);
    let median = timed[timed.len() / 2];
    Ok(TrainBench {
        backend: backend.name().to_string(),
        data: label,
        transitions,
        batch_size: cfg.train.batch_size,
        gates: cfg.model.gates,
        state_dim: cfg.model.state_dim,
        n_inputs: 768,
        median_seconds_per_epoch: median,
        min_seconds_per_epoch: timed[0],
        steps_per_second: steps as f64 / median,
        peak_memory_mib: peak_memory_mib(),
    })
}

/// `--backend` of `mtlrp bench train`: one backend, or every built one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BenchBackends {
    One(Backend),
    All,
}

impl std::str::FromStr for BenchBackends {
    type Err = String;

    fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
        if s == "all" {
            Ok(BenchBackends::All)
        } else {
            s.parse().map(BenchBackends::One).map_err(|e: mtlrp_model::BackendError| format!("{e}, or all"))
        }
    }
}

/// `mtlrp bench train --backend all`: every built backend, back to back.
#[derive(Debug, Clone, serde::Serialize)]
pub struct BackendComparison {
    pub runs: Vec<TrainBench>,
    /// Each backend's median seconds per epoch over ndarray's (below 1: faster).
    pub relative_to_ndarray: std::collections::BTreeMap<String, f64>,
    /// Built backends that could not start here (a GPU backend without a GPU), and why.
    pub skipped: std::collections::BTreeMap<String, String>,
}

/// Runs [`bench_train`] on every built backend that starts (ndarray always does). Peak memory
/// is the process's, so after the first run it is the largest so far, not the run's own.
pub fn compare_backends(data: Option<&Path>, epochs: usize) -> Result<BackendComparison> {
    let (mut runs, mut skipped) = (Vec::new(), std::collections::BTreeMap::new());
    for backend in Backend::built() {
        match bench_train(data, epochs, backend) {
            Ok(run) => runs.push(run),
            Err(Error::Backend(e @ mtlrp_model::BackendError::Unavailable { .. })) => {
                skipped.insert(backend.name().to_string(), e.to_string());
            }
            Err(e) => return Err(e),
        }
    }
    let base = runs[0].median_seconds_per_epoch;
    let relative_to_ndarray = runs.iter().map(|r| (r.backend.clone(), r.median_seconds_per_epoch / base)).collect();
    Ok(BackendComparison { runs, relative_to_ndarray, skipped })
}

fn peak_memory_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}
