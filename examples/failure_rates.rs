//! The failure-rate table of the README ("Training budget and restarts"): how often an MT-LRP
//! encoder trained on the protocol's own final datasets leaves a task whose state does not
//! track its car (smallest per-task position R² below 0.8), for every step budget × number of
//! restarts, and what a training costs.
//!
//!     cargo run --release --example failure_rates -- DIR [DIR ...]
//!
//! Each DIR is an experiment folder (`mtlrp experiment --out DIR`) with MT-LRP jobs; the data
//! of each repetition's last stage are used. `BUDGETS=2400 RESTARTS=1,2,4,8` (comma-separated)
//! replace the default grid. Restart r of a (dataset, budget) is trained once
//! and shared by every restart count: K restarts keep the lowest final loss among restarts
//! 0..K, exactly as `train.restarts = K` does. `REPS=5,7` keeps only those repetitions.
//! `BACKEND=flex` trains on another built backend than ndarray. `CONFIG=file.toml` takes the
//! model, loss and training settings from a config (for example other loss weights, such as
//! the paper's `[loss] causality = 1.0`: the losses compared, and so the restart kept, are then
//! under those).
//!
//! Under the table, every restart's final loss and fits are listed, and for each dataset
//! and budget the weighted loss terms of the restart kept by the most restarts beside those
//! of the best-fitting restart: which prior decides when the loss prefers a failed encoder.
//! Then every restart's training loss per epoch (the mean over the epoch's minibatches), to
//! tell how early the loss ranks the restarts as it does at the end.

use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::time::Instant;

use burn::tensor::Device;
use mtlrp::config::{Config, EncoderKind};
use mtlrp::dataset::Dataset;
use mtlrp::experiment::job::collected_data;
use mtlrp::representation::position_fit::{min_position_r2, task_fits};
use mtlrp::representation::training::transitions;
use mtlrp_model::{train_restart, Backend, LossValues, Silent, TERM_NAMES};

const BUDGETS: [usize; 4] = [800, 1600, 2400, 3200];
const RESTARTS: [usize; 3] = [1, 2, 4];

/// The comma-separated numbers of the environment variable `name`, or `default`.
fn grid(name: &str, default: &[usize]) -> Vec<usize> {
    match std::env::var(name) {
        Ok(text) => {
            text.split(',').map(|v| v.trim().parse().unwrap_or_else(|e| panic!("{name}={text}: {e}"))).collect()
        }
        Err(_) => default.to_vec(),
    }
}

/// One trained restart: its final loss terms (weighted), the smallest per-task affine and
/// nearest-neighbour R² of the controlled car, the largest distractor R², its seconds, and its
/// training loss per epoch.
#[derive(Clone)]
struct Run {
    loss: f64,
    weighted: [f64; TERM_NAMES.len()],
    min_r2: f64,
    min_knn_r2: f64,
    max_distractor_r2: f64,
    seconds: f64,
    epoch_losses: Vec<f64>,
}

fn main() {
    let dirs: Vec<PathBuf> = std::env::args().skip(1).map(PathBuf::from).collect();
    assert!(!dirs.is_empty(), "usage: failure_rates EXPERIMENT_DIR [...]");
    let reps = std::env::var("REPS").ok().map(|_| grid("REPS", &[]));
    let datasets: Vec<(String, Dataset)> = dirs.iter().flat_map(|d| repetitions(d, reps.as_deref())).collect();
    let cfg = match std::env::var("CONFIG") {
        Ok(path) => Config::load(Path::new(&path)).unwrap_or_else(|e| panic!("CONFIG={path}: {e}")),
        Err(_) => Config::default(),
    };
    let (budgets, restarts) = (grid("BUDGETS", &BUDGETS), grid("RESTARTS", &RESTARTS));
    let max_restarts = *restarts.iter().max().unwrap();
    let work: Vec<(usize, usize, usize)> = (0..datasets.len())
        .flat_map(|d| budgets.iter().flat_map(move |&b| (0..max_restarts).map(move |r| (d, b, r))))
        .collect();
    let backend: Backend =
        std::env::var("BACKEND").map_or(Backend::Ndarray, |b| b.parse().unwrap_or_else(|e| panic!("{e}")));
    let device = backend.open().unwrap_or_else(|e| panic!("{e}"));
    let runs: Vec<Run> =
        work.par_iter().map(|&(d, budget, r)| train_one(&cfg, &datasets[d].1, d, budget, r, &device)).collect();
    let run = |d: usize, b: usize, r: usize| &runs[(d * budgets.len() + b) * max_restarts + r];

    println!("{} datasets: {}\n", datasets.len(), datasets.iter().map(|d| d.0.as_str()).collect::<Vec<_>>().join(", "));
    let figures: Vec<String> = {
        let mut f: Vec<String> = datasets.iter().map(|(name, _)| figure_of(name).to_string()).collect();
        f.dedup();
        f
    };
    let mut header = String::from("| Adam steps | restarts |");
    for f in &figures {
        header += &format!(" {f}: min R² < 0.8 | {f}: < 0.5 (wrong car) | {f}: worst |");
    }
    println!("{header} median s per training |");
    println!("|{}", " --- |".repeat(3 + 3 * figures.len()));
    for (b, budget) in budgets.iter().enumerate() {
        for &k in &restarts {
            let kept: Vec<&Run> = (0..datasets.len())
                .map(|d| (0..k).map(|r| run(d, b, r)).min_by(|x, y| x.loss.total_cmp(&y.loss)).unwrap())
                .collect();
            let mut row = format!("| {budget} | {k} |");
            for f in &figures {
                let mine: Vec<&Run> =
                    kept.iter().zip(&datasets).filter(|(_, (name, _))| figure_of(name) == f).map(|(r, _)| *r).collect();
                // NaN (a task too small to fit) counts as failed.
                let below = |t: f64| mine.iter().filter(|r| r.min_r2.is_nan() || r.min_r2 < t).count();
                let worst = mine.iter().map(|r| r.min_r2).fold(f64::INFINITY, f64::min);
                row += &format!(" {} of {} | {} | {worst:.3} |", below(0.8), mine.len(), below(0.5));
            }
            let mut seconds: Vec<f64> =
                (0..datasets.len()).map(|d| (0..k).map(|r| run(d, b, r).seconds).sum()).collect();
            seconds.sort_by(f64::total_cmp);
            println!("{row} {:.2} |", seconds[seconds.len() / 2]);
        }
    }
    println!(
        "\nper dataset and budget, restarts 0..{max_restarts}: final loss / min R² / min kNN R² / max distractor R²"
    );
    for (d, (name, _)) in datasets.iter().enumerate() {
        for (b, budget) in budgets.iter().enumerate() {
            let cells: Vec<String> = (0..max_restarts)
                .map(|r| run(d, b, r))
                .map(|x| format!("{:.4}/{:.3}/{:.3}/{:.3}", x.loss, x.min_r2, x.min_knn_r2, x.max_distractor_r2))
                .collect();
            println!("{name} {budget}: {}", cells.join("  "));
        }
    }
    println!("\nweighted loss terms: the lowest loss of {max_restarts} restarts against the best-fitting restart");
    println!("| dataset | Adam steps | restart | min R² | {} | total |", TERM_NAMES.join(" | "));
    println!("|{}", " --- |".repeat(5 + TERM_NAMES.len()));
    for (d, (name, _)) in datasets.iter().enumerate() {
        for (b, budget) in budgets.iter().enumerate() {
            let by = |key: fn(&Run) -> f64| {
                (0..max_restarts).min_by(|&x, &y| key(run(d, b, x)).total_cmp(&key(run(d, b, y))))
            };
            let lowest = by(|r| r.loss).unwrap();
            let best_fit = by(|r| -r.min_r2).unwrap();
            for r in if lowest == best_fit { vec![lowest] } else { vec![lowest, best_fit] } {
                let x = run(d, b, r);
                let terms: Vec<String> = x.weighted.iter().map(|t| format!("{t:.4}")).collect();
                println!("| {name} | {budget} | {r} | {:.3} | {} | {:.4} |", x.min_r2, terms.join(" | "), x.loss);
            }
        }
    }
    println!("\ntraining loss per epoch: dataset budget restart min R²: epoch 1, 2, ...");
    for (d, (name, _)) in datasets.iter().enumerate() {
        for (b, budget) in budgets.iter().enumerate() {
            for r in 0..max_restarts {
                let x = run(d, b, r);
                let losses: Vec<String> = x.epoch_losses.iter().map(|l| format!("{l:.4}")).collect();
                println!("epochs {name} {budget} {r} {:.3}: {}", x.min_r2, losses.join(","));
            }
        }
    }
}

/// `fig3-static` of `fig3-static/rep00`.
fn figure_of(name: &str) -> &str {
    name.split('/').next().unwrap_or(name)
}

/// The last stage's data of every MT-LRP repetition of the experiment in `dir` (only the
/// repetitions `keep`, where given).
fn repetitions(dir: &Path, keep: Option<&[usize]>) -> Vec<(String, Dataset)> {
    let jobs = dir.join("jobs/mtlrp");
    let mut reps: Vec<PathBuf> = std::fs::read_dir(&jobs)
        .unwrap_or_else(|e| panic!("{}: {e}", jobs.display()))
        .map(|e| e.unwrap().path())
        .collect();
    reps.sort();
    if let Some(keep) = keep {
        reps.retain(|rep| keep.iter().any(|k| rep.ends_with(format!("rep{k:02}"))));
    }
    let figure = dir.file_name().unwrap().to_string_lossy().into_owned();
    reps.iter()
        .map(|rep| (format!("{figure}/{}", rep.file_name().unwrap().to_string_lossy()), collected_data(rep).unwrap()))
        .collect()
}

fn train_one(cfg: &Config, data: &Dataset, d: usize, budget: usize, r: usize, device: &Device) -> Run {
    let arrays = data.transition_arrays();
    let encoder = cfg.model.encoder(EncoderKind::Mtlrp, data.observation_len());
    let mut train = cfg.train.to_model(1000 + d as u64);
    train.epochs = 1;
    train.min_steps = budget;
    train.validation_fraction = 0.0;
    let started = Instant::now();
    let loss = cfg.loss.to_model();
    let trained = train_restart(&encoder, &transitions(&arrays, data), &loss, &train, r, device, &mut Silent).unwrap();
    let seconds = started.elapsed().as_secs_f64();
    let flat = data.observations.as_standard_layout();
    let (states, _) = trained.encoder.encode(flat.as_slice().unwrap(), 1024);
    let states = ndarray::Array2::from_shape_vec((data.len(), encoder.state_dim()), states).unwrap();
    let fits = task_fits(&states, data.ground_truth.as_ref().unwrap());
    let min_knn_r2 = fits.iter().map(|f| f.position_knn_r2).fold(f64::INFINITY, f64::min);
    let max_distractor_r2 = fits.iter().map(|f| f.affine.worst_distractor()).fold(f64::NAN, f64::max);
    let weighted = weighted_terms(&trained.final_loss, &loss.weights(encoder.n_gates()));
    Run {
        loss: trained.final_loss.total,
        weighted,
        min_r2: min_position_r2(fits.iter().map(|f| &f.affine)),
        min_knn_r2,
        max_distractor_r2,
        seconds,
        epoch_losses: trained.history.iter().map(|e| e.train.total).collect(),
    }
}

/// Each term times its weight, in the order of [`TERM_NAMES`]: they sum to the total.
fn weighted_terms(values: &LossValues, weights: &[f64; TERM_NAMES.len()]) -> [f64; TERM_NAMES.len()] {
    let all = values.as_array();
    std::array::from_fn(|i| all[i] * weights[i])
}
