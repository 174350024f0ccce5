//! `mtlrp reproduce`: every experiment of the paper from the configs embedded in the binary,
//! Fig. 4 and Fig. 6 from an encoder of the Fig. 3 runs, and `report.md` (see [`super::report`])
//! with the paper's claims beside what was measured. `--shard K/N` runs a share of the jobs of
//! all figures (see [`super::shard`]) and `--merge` gathers them into the same files.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

use burn::tensor::Device;
use mtlrp_model::Backend;

use super::job::{collected_data, experiment_jobs, experiment_rows, stage_rounds, ExperimentJob};
use super::report::{claims_summary, render_report};
use super::shard::{missing_jobs_error, Shard};
use super::verdict::MIN_REPETITIONS;
use super::{claim_output_folders, claimed_run, merge_experiment, run_dealt, shard_jobs};
use crate::config::{Config, Overrides};
use crate::error::{Error, Result};
use crate::io::{read_json, write_json, write_new_text, write_text};
use crate::representation::inspect::{inspect, Inspection};
use crate::representation::learned::LearnedEncoder;

/// The figure configs, embedded so that `reproduce` runs from any folder.
pub const FIGURES: [(&str, &str); 4] = [
    ("fig3-static", include_str!("../../configs/fig3-static.toml")),
    ("fig3-dynamic", include_str!("../../configs/fig3-dynamic.toml")),
    ("fig5-three-cars", include_str!("../../configs/fig5-three-cars.toml")),
    ("fig7-task-coherence", include_str!("../../configs/fig7-task-coherence.toml")),
];

/// How much of the protocol to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Scale {
    /// The paper's protocol (10 repetitions, 40 episodes per task, relearning every round).
    Full,
    /// A smoke test of every figure: 2 repetitions, 10 episodes per task, relearning every 5,
    /// training for at least 10 epochs and 400 Adam steps instead of the default budget.
    Quick,
}

impl Scale {
    /// The report's first paragraph: the scale and what its verdicts mean.
    pub fn explain(self) -> String {
        match self {
            Scale::Full => "Scale: **full**, the paper's protocol: 10 repetitions of every method, 40 episodes per \
                task, the representations relearned at every round. Every claim is judged."
                .into(),
            Scale::Quick => format!(
                "Scale: **quick**, a smoke test of every figure: {QUICK_REPETITIONS} repetitions, \
                 {QUICK_EPISODES} episodes per task (2 000 samples with two cars, 3 000 with three), two \
                 stages per learning curve (one for Fig. 7), and a small training budget. It shows that \
                 everything runs, and what each claim measures; it judges none of them. The claims speak of \
                 all data (the paper's 40 episodes per task), and those that compare methods need at least \
                 {MIN_REPETITIONS} repetitions for their 90 % intervals, so each reads \"not judged\" with \
                 its reason. The full run is `mtlrp reproduce` (its report: docs/results/report.md in the \
                 repository)."
            ),
        }
    }
}

/// The quick scale's repetitions and data (episodes per task).
const QUICK_REPETITIONS: usize = 2;
const QUICK_EPISODES: usize = 10;

/// The config of figure `name` at `scale`, then with `overrides` laid over it (so that they
/// also replace what the quick scale sets).
pub fn figure_config(name: &str, text: &str, scale: Scale, overrides: &Overrides) -> Result<Config> {
    let source = format!("<embedded configs/{name}.toml>");
    let mut cfg = Config::parse(text, Path::new(&source))?;
    if scale == Scale::Quick {
        let e = &mut cfg.experiment;
        let single_stage = e.retrain_every >= e.episodes_per_task;
        e.repetitions = QUICK_REPETITIONS;
        e.episodes_per_task = QUICK_EPISODES;
        e.retrain_every = if single_stage { 10 } else { 5 };
        // A smoke test of the training too: restarts, but a small budget (about 400 steps
        // at these data sizes; 60 epochs would give up to 1 800). The full budget makes the
        // run 4 × longer (120 s against 28 s on 2 cores) and still leaves 2 of 6 final
        // encoders off a car: at 2 000–3 000 samples the data, not the budget, is short
        // (in the full run no three-car encoder tracks every car below 2 700 samples).
        cfg.train.epochs = 10;
        cfg.train.min_steps = 400;
    }
    if overrides.is_empty() {
        return Ok(cfg);
    }
    let scaled = toml::to_string(&cfg).expect("a config serialises to TOML");
    overrides.apply(&scaled, Path::new(&source))
}

/// `reproduce.json`: the scale of the reproduction in a folder and the keys laid over every
/// figure's config, written by its first shard.
#[derive(Debug, Serialize, Deserialize, PartialEq)]
struct ReproduceClaim {
    scale: Scale,
    #[serde(default, skip_serializing_if = "Overrides::is_empty")]
    overrides: Overrides,
}

impl ReproduceClaim {
    /// The report's first paragraph: the scale, what it means, and the keys replaced.
    fn scale_paragraph(&self) -> String {
        let mut text = self.scale.explain();
        if !self.overrides.is_empty() {
            text += &format!(
                "\n\nEvery figure's config has these keys replaced (`--overlay`, `--set`), which take \
                 precedence over the scale above: {}.",
                self.overrides.describe()
            );
        }
        text
    }
}

/// What to reproduce: the scale, and keys laid over every figure's config (`--overlay`,
/// `--set`; none for the paper's figures under mtlrp's defaults).
#[derive(Debug, Clone, PartialEq)]
pub struct Protocol {
    pub scale: Scale,
    pub overrides: Overrides,
}

impl Protocol {
    pub fn at(scale: Scale) -> Protocol {
        Protocol { scale, overrides: Overrides::default() }
    }
}

/// `shards/shard-K-of-N.json`: what a shard ran, for the merged report's wall time.
#[derive(Debug, Serialize, Deserialize)]
struct ShardRecord {
    shard: String,
    jobs: usize,
    seconds: f64,
}

/// What a reproduction wrote: `report.md`, and its claims' verdicts counted in one line.
pub struct Reproduced {
    pub report: PathBuf,
    pub verdicts: String,
}

/// Runs everything into `out`, training encoders on `backend`, and writes `out/report.md`.
/// It is [`reproduce_shard`] of the whole run, then the merge.
pub fn reproduce(protocol: &Protocol, out: &Path, threads: Option<usize>, backend: Backend) -> Result<Reproduced> {
    let started = Instant::now();
    // Counted before the run; a folder this run refuses (another scale or config) is refused
    // by `reproduce_shard`'s claims with their own message, not here as damaged state.
    let stages = stages_left(protocol, out).ok();
    reproduce_shard(protocol, out, threads, backend, Shard::ALL)?;
    merge(out, false, Some(wall_words(started.elapsed().as_secs_f64(), stages)))
}

/// The report's wall time of a run on one machine that had `stages` (left, all) to run. A
/// resumed run timed only what it ran: "3 s" of a run whose stages took hours before would
/// mislead.
fn wall_words(seconds: f64, stages: Option<(usize, usize)>) -> String {
    match stages {
        Some((left, total)) if left < total => format!(
            "{seconds:.0} s for the {left} of {total} stages this run had left (resumed: the stages finished \
             before are not timed here; every stage's job time is in the figures' `timings.csv`)"
        ),
        _ => format!("{seconds:.0} s"),
    }
}

/// The stages of every figure at `scale` still to run in `out`, and all stages.
fn stages_left(protocol: &Protocol, out: &Path) -> Result<(usize, usize)> {
    let (mut left, mut total) = (0, 0);
    for (name, cfg) in figure_configs(protocol, None)? {
        let dir = out.join(name);
        for job in experiment_jobs(&cfg, &dir) {
            left += job.pending_stages()?;
            total += stage_rounds(&cfg).len();
        }
    }
    Ok((left, total))
}

/// Runs (or resumes) `shard`'s share of the jobs of every figure into `out`, one figure after
/// another, on `backend`; returns how many jobs were this shard's. Every shard must be given
/// the same protocol (the first one to start records it).
pub fn reproduce_shard(
    protocol: &Protocol,
    out: &Path,
    threads: Option<usize>,
    backend: Backend,
    shard: Shard,
) -> Result<usize> {
    let started = Instant::now();
    let figures = figure_configs(protocol, threads)?;
    claim_protocol(out, protocol)?;
    let dirs: Vec<PathBuf> = figures.iter().map(|(name, _)| out.join(name)).collect();
    let experiments: Vec<(&Config, &Path)> = figures.iter().zip(&dirs).map(|((_, c), d)| (c, d.as_path())).collect();
    claim_output_folders(&experiments, backend)?;
    let mine = shard_jobs(&experiments, shard);
    for ((name, cfg), dir) in figures.iter().zip(&dirs) {
        let jobs: Vec<ExperimentJob> = mine.iter().filter(|j| j.out == dir.as_path()).copied().collect();
        if jobs.is_empty() {
            continue;
        }
        let mut title = format!("{name}: {}", cfg.experiment.title);
        if !shard.is_all() {
            title += &format!(" (shard {shard}: {} jobs)", jobs.len());
        }
        eprintln!("{title}");
        run_dealt(&jobs, name, cfg.experiment.threads, backend, shard)?;
    }
    if !shard.is_all() {
        let record =
            ShardRecord { shard: shard.to_string(), jobs: mine.len(), seconds: started.elapsed().as_secs_f64() };
        write_json(&out.join("shards").join(format!("shard-{}-of-{}.json", shard.index, shard.count)), &record)?;
    }
    Ok(mine.len())
}

/// Gathers the shards of the reproduction in `out` into every figure's results, Fig. 4 and 6
/// and `report.md` (returns its path), as a run on one machine writes them. Jobs that have not
/// finished are an error naming them, unless `partial`.
pub fn merge_reproduction(out: &Path, partial: bool) -> Result<Reproduced> {
    merge(out, partial, None)
}

/// The merge; `wall` is the wall time of a run on one machine, in words (none: a merge of
/// shards, whose records give the wall time).
fn merge(out: &Path, partial: bool, wall: Option<String>) -> Result<Reproduced> {
    let claim_path = out.join("reproduce.json");
    if !claim_path.exists() {
        return Err(Error::input(
            format!("folder {}", out.display()),
            "it holds no reproduction (no reproduce.json): run `mtlrp reproduce --shard K/N --out DIR` first",
        ));
    }
    let claim = read_json::<ReproduceClaim>(&claim_path)?;
    let mut runs = Vec::new();
    let mut unfinished = Vec::new();
    for (name, _) in FIGURES {
        let dir = out.join(name);
        let (cfg, backend) = claimed_run(&dir)?;
        unfinished.extend(experiment_rows(&cfg, &dir)?.1);
        runs.push((name, cfg, backend, dir));
    }
    if !unfinished.is_empty() && !partial {
        return Err(missing_jobs_error(format!("reproduction {}", out.display()), &unfinished));
    }
    let mut outcomes = Vec::new();
    for (name, cfg, _, dir) in &runs {
        // The report times the run as a whole (`wall`), not figure by figure.
        let outcome = merge_experiment(cfg, dir, partial, 0.0)?;
        outcomes.push((*name, cfg.clone(), outcome));
    }
    let (_, _, backend, _) = &runs[0];
    let figure_runs: Vec<(&str, &Config, &Path)> = runs.iter().map(|(n, c, _, d)| (*n, c, d.as_path())).collect();
    let figures = inspect_encoders(out, &figure_runs, &unfinished, &backend.open()?)?;
    let wall = match wall {
        Some(wall) => wall,
        None => shards_wall_time(out)?,
    };
    let report = render_report(&claim.scale_paragraph(), out, &outcomes, &figures, &wall);
    let path = out.join("report.md");
    write_text(&path, &report)?;
    Ok(Reproduced { report: path, verdicts: claims_summary(&outcomes) })
}

/// Records `protocol` in `out/reproduce.json`, or checks that the folder holds a reproduction
/// of the same protocol.
fn claim_protocol(out: &Path, protocol: &Protocol) -> Result<()> {
    let path = out.join("reproduce.json");
    let claim = ReproduceClaim { scale: protocol.scale, overrides: protocol.overrides.clone() };
    if write_new_text(&path, &(serde_json::to_string_pretty(&claim).expect("claims serialise") + "\n"))? {
        return Ok(());
    }
    let existing: ReproduceClaim = read_json(&path)?;
    if existing == claim {
        return Ok(());
    }
    let held = match existing.overrides.is_empty() {
        true => format!("at scale {:?}", existing.scale),
        false => format!("at scale {:?} with {}", existing.scale, existing.overrides.describe()),
    };
    Err(Error::input(
        format!("output folder {}", out.display()),
        format!("it holds a reproduction {held}; choose another output folder or delete it"),
    ))
}

/// "N shards, the longest X s, Y s in all", from the shards' records.
fn shards_wall_time(out: &Path) -> Result<String> {
    let dir = out.join("shards");
    if !dir.exists() {
        return Ok("not recorded (no shard records in this folder)".into());
    }
    let mut seconds = Vec::new();
    for entry in std::fs::read_dir(&dir).map_err(|e| Error::io(&dir, e))?.flatten() {
        let path = entry.path();
        if path.extension().is_some_and(|e| e == "json") {
            seconds.push(read_json::<ShardRecord>(&path)?.seconds);
        }
    }
    let longest = seconds.iter().copied().fold(0.0, f64::max);
    let total: f64 = seconds.iter().sum();
    Ok(format!("{} shards, the longest {longest:.0} s, {total:.0} s in all", seconds.len()))
}

/// The figure configs at `scale`, with `threads` worker threads if given.
fn figure_configs(protocol: &Protocol, threads: Option<usize>) -> Result<Vec<(&'static str, Config)>> {
    let mut figures = Vec::new();
    for (name, text) in FIGURES {
        let mut cfg = figure_config(name, text, protocol.scale, &protocol.overrides)?;
        if let Some(t) = threads {
            cfg.experiment.threads = t;
            cfg.validate(Path::new(&format!("<embedded configs/{name}.toml> with {t} threads")))?;
        }
        figures.push((name, cfg));
    }
    Ok(figures)
}

/// The encoders whose Fig. 4 and Fig. 6 the report draws (repetition 0's final ones): the
/// figure run, the methods, and the folder prefix they are inspected into. The dynamic cue's
/// LRP-2 is the paper's Fig. 6 (its "two circles"); the static cue's were drawn first.
const INSPECTED: [(&str, [&str; 2], &str); 2] =
    [("fig3-static", ["mtlrp", "lrp-4"], "inspect-"), ("fig3-dynamic", ["mtlrp", "lrp-2"], "inspect-dynamic-")];

/// An encoder that [`inspect_encoders`] drew.
pub struct Inspected {
    pub figure: &'static str,
    pub method: &'static str,
    pub inspection: Inspection,
}

/// Fig. 4 and Fig. 6 of the [`INSPECTED`] encoders of `runs` (figure name, config, folder),
/// of those whose jobs are finished, ran the method, and kept their final encoder (a record
/// kept by `scripts/keep-run.sh` before it kept the dynamic cue's has none of those).
fn inspect_encoders(
    out: &Path,
    runs: &[(&str, &Config, &Path)],
    unfinished: &[PathBuf],
    device: &Device,
) -> Result<Vec<Inspected>> {
    let mut inspected = Vec::new();
    for (figure, methods, prefix) in INSPECTED {
        let Some((_, cfg, dir)) = runs.iter().find(|(name, _, _)| *name == figure) else { continue };
        let last = cfg.experiment.episodes_per_task;
        for method in methods {
            let job = dir.join("jobs").join(method).join("rep00");
            let checkpoint = job.join(format!("agent-r{last}/encoder"));
            if unfinished.contains(&job) || !checkpoint.is_dir() {
                continue;
            }
            let encoder = LearnedEncoder::load(&checkpoint, device)?;
            let data = collected_data(&job)?;
            let inspection = inspect(&encoder, &data, &out.join(format!("{prefix}{method}")))?;
            inspected.push(Inspected { figure, method, inspection });
        }
    }
    Ok(inspected)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_report_names_every_key_an_overlay_or_set_replaced() {
        let mut overrides = Overrides::default();
        for arg in ["train.lr=0.005", "experiment.seed=3"] {
            let (key, value) = Overrides::parse_set(arg).unwrap();
            overrides.insert(key, value);
        }
        let claim = ReproduceClaim { scale: Scale::Quick, overrides };
        let text = claim.scale_paragraph();
        assert!(text.starts_with(&Scale::Quick.explain()), "{text}");
        assert!(text.ends_with("precedence over the scale above: experiment.seed = 3, train.lr = 0.005."), "{text}");
        let plain = ReproduceClaim { scale: Scale::Quick, overrides: Overrides::default() };
        assert_eq!(plain.scale_paragraph(), Scale::Quick.explain());
    }
}
