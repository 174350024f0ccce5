//! `mtlrp experiment`: the learning-curve protocol of the paper's §5.1 for every method of a
//! config, repeated with independent seeds, run in parallel on all cores, resumable, and split
//! over machines with `--shard K/N` then `--merge` (see [`shard`]). All methods and repetitions
//! (of one experiment or several) go from stage to stage together, so that the encoders of a
//! stage train as populations (see [`job::run_jobs`]).

pub mod claims;
pub mod compare;
pub mod figure_rows;
pub mod job;
pub mod profile;
pub mod report;
pub mod reproduce;
pub mod results;
pub mod shard;
pub mod sweep;
pub mod verdict;

use mtlrp_model::Backend;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Instant;

use crate::config::{differing_keys, Config, Figure};
use crate::error::{Error, Result};
use crate::io::{write_json, write_new_text, write_text};
use job::{experiment_jobs, experiment_rows, run_jobs, ExperimentJob, StageRow};
use results::{final_bars, learning_curves, results_csv, summarise, timings_csv, Summary};
use shard::{missing_jobs_error, JobLock, Shard};

/// What an experiment produced.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub rows: Vec<StageRow>,
    pub summary: Summary,
    pub seconds: f64,
    /// Jobs that have not finished (a `--partial` merge): the last stage gathered is then not
    /// the experiment's final one.
    pub unfinished: usize,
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
/// population whichever experiment they belong to (see [`job::run_jobs`]). The results of
/// each equal those of running it alone. It is [`run_shard`] of the whole run, then
/// [`merge_experiment`] of each.
pub fn run_experiments(experiments: &[(&Config, &Path)], threads: usize, backend: Backend) -> Result<Vec<Outcome>> {
    let started = Instant::now();
    run_shard(experiments, threads, backend, Shard::ALL)?;
    let mut outcomes = Vec::with_capacity(experiments.len());
    for &(cfg, out) in experiments {
        let outcome = merge_experiment(cfg, out, false, started.elapsed().as_secs_f64())?;
        for &method in &cfg.experiment.methods {
            for rep in 0..cfg.experiment.repetitions {
                let name = method.to_string();
                let last = outcome.rows.iter().rfind(|r| r.method == name && r.repetition == rep);
                eprintln!("{method} rep {rep}: final mean reward {:.2}", last.map_or(f64::NAN, |r| r.reward));
            }
        }
        outcomes.push(outcome);
    }
    Ok(outcomes)
}

/// Runs (or resumes) `shard`'s share of the jobs (method × repetition) of `experiments` (see
/// [`shard_jobs`]) side by side; returns how many jobs were this shard's. Every shard of a run
/// must be given the same experiments in the same order. Nothing but the jobs' folders and the
/// experiments' claims (`experiment.json`) is written: [`merge_experiment`] writes the results.
pub fn run_shard(experiments: &[(&Config, &Path)], threads: usize, backend: Backend, shard: Shard) -> Result<usize> {
    claim_output_folders(experiments, backend)?;
    let mine = shard_jobs(experiments, shard);
    let mut title = match experiments {
        [(cfg, _)] => cfg.experiment.title.clone(),
        _ => format!("{} experiments", experiments.len()),
    };
    if !shard.is_all() {
        title += &format!(", shard {shard}");
    }
    run_dealt(&mine, &title, threads, backend, shard)?;
    Ok(mine.len())
}

/// Claims the output folder of each experiment (see [`claim_output_folder`]).
pub fn claim_output_folders(experiments: &[(&Config, &Path)], backend: Backend) -> Result<()> {
    experiments.iter().try_for_each(|&(cfg, out)| claim_output_folder(cfg, backend, out))
}

/// `shard`'s share of the jobs of `experiments`, dealt over all of them in order by
/// [`Shard::deal`] (a job that trains an encoder is a heavy one).
pub fn shard_jobs<'a>(experiments: &[(&'a Config, &'a Path)], shard: Shard) -> Vec<ExperimentJob<'a>> {
    let all: Vec<ExperimentJob> = experiments.iter().flat_map(|&(cfg, out)| experiment_jobs(cfg, out)).collect();
    let heavy: Vec<bool> = all.iter().map(|j| j.job.method.trains_encoder()).collect();
    all.into_iter().zip(shard.deal(&heavy)).filter(|(_, mine)| *mine).map(|(job, _)| job).collect()
}

/// Runs (or resumes) `jobs` of claimed folders on `threads` worker threads (0: all cores),
/// holding each job's lock while they run, with a progress bar named `title`; every round's
/// profile goes to `shard`'s profile file in each job's experiment folder ([`profile`]).
pub fn run_dealt(jobs: &[ExperimentJob], title: &str, threads: usize, backend: Backend, shard: Shard) -> Result<()> {
    let device = backend.open()?;
    let _locks = jobs.iter().map(|j| JobLock::take(&j.dir())).collect::<Result<Vec<_>>>()?;
    let mut log = profile::ProfileLog::open(jobs.iter().map(|j| j.out), &shard.profile_file_name())?;
    let pending = jobs.iter().map(|j| j.pending_stages()).collect::<Result<Vec<usize>>>()?;
    let bar = crate::progress::bar(pending.iter().sum::<usize>() as u64, title, "stages");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|err| Error::Training(format!("cannot start worker threads: {err}")))?;
    let on_stage = |_: &StageRow| bar.inc(1);
    let ran = pool.install(|| run_jobs(jobs, &device, backend, &on_stage, &mut |round| log.add(round)));
    bar.finish_and_clear();
    ran
}

/// Gathers the jobs of the experiment `cfg` in `out` into `results.csv`, `timings.csv`,
/// `summary.json` and the figure (`seconds`: the wall time the outcome carries; 0 where the
/// caller times the run as a whole, as `reproduce` does). A job that has not
/// finished is an error naming it, unless `partial`, which gathers the stages finished so far.
pub fn merge_experiment(cfg: &Config, out: &Path, partial: bool, seconds: f64) -> Result<Outcome> {
    let (rows, unfinished) = experiment_rows(cfg, out)?;
    if !unfinished.is_empty() && !partial {
        return Err(missing_jobs_error(format!("experiment {}", out.display()), &unfinished));
    }
    write_outcome(cfg, out, rows, unfinished.len(), seconds)
}

/// The config and backend of the run in `out`, from its claim (`experiment.json`): what
/// `--merge` gathers with.
pub fn claimed_run(out: &Path) -> Result<(Config, Backend)> {
    let path = out.join("experiment.json");
    if !path.exists() {
        return Err(Error::input(
            format!("folder {}", out.display()),
            "it holds no experiment (no experiment.json): run `mtlrp experiment --config C --out DIR` \
             (with --shard K/N) first",
        ));
    }
    let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
    let bad = |message: String| Error::Json { path: path.clone(), message };
    let claim = FolderClaim::parse(&text).ok_or_else(|| bad("expected an experiment's claim".into()))?;
    let cfg: Config = serde_json::from_value(claim.config).map_err(|e| bad(format!("its config: {e}")))?;
    let backend = claim.backend.parse().map_err(|e| bad(format!("its backend: {e}")))?;
    Ok((cfg, backend))
}

/// Writes `results.csv`, `timings.csv`, the figure and, last, `summary.json` of one
/// experiment. `summary.json` is what marks a sweep's point as finished, so it comes after
/// everything else: a kill before it leaves the outcome to be
/// written again, whole (the kill-point test found a figure left half-written under a
/// `summary.json`).
fn write_outcome(cfg: &Config, out: &Path, rows: Vec<StageRow>, unfinished: usize, seconds: f64) -> Result<Outcome> {
    let e = &cfg.experiment;
    let order: Vec<String> = e.methods.iter().map(|m| m.to_string()).collect();
    let summary = summarise(&e.title, &order, &rows);
    write_text(&out.join("results.csv"), &results_csv(&rows))?;
    write_text(&out.join("timings.csv"), &timings_csv(&rows))?;
    match e.figure {
        Figure::Curve => learning_curves(&out.join("learning-curves.png"), &summary, &rows)?,
        Figure::Bars => {
            final_bars(&out.join("final-rewards.png"), &summary, &rows, cfg.rl.final_test_episodes_per_task)?
        }
    }
    write_json(&out.join("summary.json"), &summary)?;
    Ok(Outcome { rows, summary, seconds, unfinished })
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
        let mut claim = if value.get("backend").is_some() && value.get("config").is_some() {
            serde_json::from_value(value).ok()?
        } else {
            FolderClaim { backend: Backend::Ndarray.name().into(), config: value }
        };
        Config::upgrade_stored(&mut claim.config);
        Some(claim)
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
    let text = serde_json::to_string_pretty(&claim).expect("claims serialise") + "\n";
    // Shards that start at once on a shared folder: one writes the claim, the others check it.
    if write_new_text(&path, &text)? {
        return Ok(());
    }
    let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
    match FolderClaim::parse(&text) {
        Some(existing) if existing == claim => Ok(()),
        Some(existing) if existing.config == claim.config => Err(refuse(format!(
            "a run on backend {} (resume it on backend {}, or start afresh)",
            existing.backend, existing.backend
        ))),
        Some(existing) => Err(refuse(format!(
            "a run of another config ({} differs in {})",
            path.display(),
            differing_keys(&existing.config, &claim.config).join(", ")
        ))),
        None => Err(refuse(format!("an unreadable {} (not JSON)", path.display()))),
    }
}
