//! `mtlrp experiment`: the learning-curve protocol of the paper's §5.1 for every method of a
//! config, repeated with independent seeds, run in parallel on all cores, resumable. All
//! methods and repetitions (of one experiment or several) go from stage to stage together, so
//! that the encoders of a stage train as populations (see [`job::run_series`]).

pub mod job;
pub mod report;
pub mod reproduce;
pub mod results;
pub mod sweep;

use mtlrp_model::Backend;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Instant;

use crate::config::{Config, Figure};
use crate::error::{Error, Result};
use crate::io::{write_json, write_text};
use job::{run_series, stage_rounds, Series, StageRow};
use results::{final_bars, learning_curves, results_csv, summarise, timings_csv, Summary};

/// What an experiment produced.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub rows: Vec<StageRow>,
    pub summary: Summary,
    pub seconds: f64,
}

/// Runs (or resumes) every method × repetition of `cfg` into `out`, training encoders on
/// `backend`, then writes `results.csv`, `summary.json` and the figure.
pub fn run_experiment(cfg: &Config, out: &Path, backend: Backend) -> Result<Outcome> {
    let mut outcomes = run_experiments(&[(cfg, out)], cfg.experiment.threads, backend)?;
    Ok(outcomes.pop().expect("one outcome per experiment"))
}

/// Runs (or resumes) several experiments side by side on `threads` worker threads (0: all
/// cores), each into its own folder, as [`run_experiment`] runs one; their repetitions go from
/// stage to stage together, so that encoders of one shape and training settings train as one
/// population whichever experiment they belong to (see [`job::run_series`]). The results of
/// each equal those of running it alone.
pub fn run_experiments(experiments: &[(&Config, &Path)], threads: usize, backend: Backend) -> Result<Vec<Outcome>> {
    let started = Instant::now();
    let device = backend.open()?;
    for &(cfg, out) in experiments {
        claim_output_folder(cfg, backend, out)?;
    }
    let series: Vec<Series> = experiments
        .iter()
        .flat_map(|&(cfg, out)| cfg.experiment.methods.iter().map(move |&method| Series { cfg, method, out }))
        .collect();
    let total: usize = series.iter().map(|s| s.cfg.experiment.repetitions * stage_rounds(s.cfg).len()).sum();
    let title = match experiments {
        [(cfg, _)] => cfg.experiment.title.clone(),
        _ => format!("{} experiments", experiments.len()),
    };
    let bar = crate::progress::bar(total as u64, &title, "stages");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|err| Error::Training(format!("cannot start worker threads: {err}")))?;
    let on_stage = |_: &StageRow| bar.inc(1);
    let per_series = pool.install(|| run_series(&series, &device, &on_stage));
    bar.finish_and_clear();
    let mut per_series = per_series?.into_iter();
    let mut outcomes = Vec::with_capacity(experiments.len());
    for &(cfg, out) in experiments {
        let rows: Vec<StageRow> = per_series.by_ref().take(cfg.experiment.methods.len()).flatten().collect();
        for &method in &cfg.experiment.methods {
            for rep in 0..cfg.experiment.repetitions {
                let name = method.to_string();
                let last =
                    rows.iter().rfind(|r| r.method == name && r.repetition == rep).map_or(f64::NAN, |r| r.reward);
                bar.println(format!("{method} rep {rep}: final mean reward {last:.2}"));
            }
        }
        outcomes.push(write_outcome(cfg, out, rows, started.elapsed().as_secs_f64())?);
    }
    Ok(outcomes)
}

/// Writes `results.csv`, `timings.csv`, `summary.json` and the figure of one experiment.
fn write_outcome(cfg: &Config, out: &Path, rows: Vec<StageRow>, seconds: f64) -> Result<Outcome> {
    let e = &cfg.experiment;
    let order: Vec<String> = e.methods.iter().map(|m| m.to_string()).collect();
    let summary = summarise(&e.title, &order, &rows);
    write_text(&out.join("results.csv"), &results_csv(&rows))?;
    write_text(&out.join("timings.csv"), &timings_csv(&rows))?;
    write_json(&out.join("summary.json"), &summary)?;
    match e.figure {
        Figure::Curve => learning_curves(&out.join("learning-curves.png"), &summary)?,
        Figure::Bars => final_bars(&out.join("final-rewards.png"), &summary)?,
    }
    Ok(Outcome { rows, summary, seconds })
}

/// `experiment.json`: what a run's results depend on besides the code.
#[derive(Debug, Serialize, Deserialize, PartialEq)]
struct FolderClaim {
    /// Backends round differently, so a resumed run must stay on its backend.
    backend: String,
    config: serde_json::Value,
}

impl FolderClaim {
    /// The claim in `text`; a bare config is a folder from before backends were recorded,
    /// when every run was on ndarray.
    fn parse(text: &str) -> Option<FolderClaim> {
        let value: serde_json::Value = serde_json::from_str(text).ok()?;
        if value.get("backend").is_some() && value.get("config").is_some() {
            serde_json::from_value(value).ok()
        } else {
            Some(FolderClaim { backend: Backend::Ndarray.name().into(), config: value })
        }
    }
}

/// Records `cfg` and `backend` in `out/experiment.json`, or checks that the folder holds a
/// run of the same config on the same backend (a resumed run must not mix results of two).
/// The thread count may differ.
fn claim_output_folder(cfg: &Config, backend: Backend, out: &Path) -> Result<()> {
    let path = out.join("experiment.json");
    let mut canonical = cfg.clone();
    canonical.experiment.threads = 0;
    let claim = FolderClaim {
        backend: backend.name().into(),
        config: serde_json::to_value(&canonical).expect("configs serialise"),
    };
    let refuse = |what: String| {
        Error::input(
            format!("output folder {}", out.display()),
            format!("it holds {what}; choose another output folder or delete it"),
        )
    };
    let Ok(text) = std::fs::read_to_string(&path) else {
        let text = serde_json::to_string_pretty(&claim).expect("claims serialise") + "\n";
        return write_text(&path, &text);
    };
    match FolderClaim::parse(&text) {
        Some(existing) if existing == claim => Ok(()),
        Some(existing) if existing.config == claim.config => Err(refuse(format!(
            "a run on backend {} (resume it on backend {}, or start afresh)",
            existing.backend, existing.backend
        ))),
        Some(_) => Err(refuse(format!("a run of another config ({} differs)", path.display()))),
        None => Err(refuse(format!("an unreadable {} (not JSON)", path.display()))),
    }
}
