//! `mtlrp reproduce`: every experiment of the paper from the configs embedded in the binary,
//! Fig. 4 and Fig. 6 from an encoder of the Fig. 3 runs, and `report.md` (see [`super::report`])
//! with the paper's claims beside what was measured.

use std::path::{Path, PathBuf};
use std::time::Instant;

use burn::tensor::Device;
use mtlrp_model::Backend;

use super::job::collected_data;
use super::report::render_report;
use super::run_experiment;
use crate::config::Config;
use crate::error::Result;
use crate::io::write_text;
use crate::representation::inspect::inspect;
use crate::representation::learned::LearnedEncoder;

/// The figure configs, embedded so that `reproduce` runs from any folder.
pub const FIGURES: [(&str, &str); 4] = [
    ("fig3-static", include_str!("../../configs/fig3-static.toml")),
    ("fig3-dynamic", include_str!("../../configs/fig3-dynamic.toml")),
    ("fig5-three-cars", include_str!("../../configs/fig5-three-cars.toml")),
    ("fig7-task-coherence", include_str!("../../configs/fig7-task-coherence.toml")),
];

/// How much of the protocol to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    /// The paper's protocol (10 repetitions, 40 episodes per task, relearning every round).
    Full,
    /// A smoke test of every figure: 2 repetitions, 10 episodes per task, relearning every 5,
    /// training for at least 400 Adam steps instead of the default budget.
    Quick,
}

impl Scale {
    /// The scale in words, for the report.
    pub fn describe(self) -> &'static str {
        match self {
            Scale::Quick => "quick (2 repetitions, 10 episodes per task)",
            Scale::Full => "full (the paper's protocol)",
        }
    }
}

/// The config of figure `name` at `scale`.
pub fn figure_config(name: &str, text: &str, scale: Scale) -> Result<Config> {
    let mut cfg = Config::parse(text, Path::new(&format!("<embedded configs/{name}.toml>")))?;
    if scale == Scale::Quick {
        let e = &mut cfg.experiment;
        let single_stage = e.retrain_every >= e.episodes_per_task;
        e.repetitions = 2;
        e.episodes_per_task = 10;
        e.retrain_every = if single_stage { 10 } else { 5 };
        // A smoke test of the training too: restarts, but a small step budget.
        cfg.train.min_steps = 400;
    }
    Ok(cfg)
}

/// Runs everything into `out`, training encoders on `backend`, and writes `out/report.md`;
/// returns its path.
pub fn reproduce(scale: Scale, out: &Path, threads: Option<usize>, backend: Backend) -> Result<PathBuf> {
    let started = Instant::now();
    let mut outcomes = Vec::new();
    for (name, text) in FIGURES {
        let mut cfg = figure_config(name, text, scale)?;
        if let Some(t) = threads {
            cfg.experiment.threads = t;
            cfg.validate(Path::new(&format!("<embedded configs/{name}.toml> with {t} threads")))?;
        }
        eprintln!("{name}: {}", cfg.experiment.title);
        let outcome = run_experiment(&cfg, &out.join(name), backend)?;
        outcomes.push((name, cfg, outcome));
    }
    let static_run = &outcomes[0];
    let figures = inspect_encoders(out, &static_run.1, &backend.open()?)?;
    let report = render_report(scale.describe(), out, &outcomes, &figures, started.elapsed().as_secs_f64());
    let path = out.join("report.md");
    write_text(&path, &report)?;
    Ok(path)
}

/// Fig. 4 and Fig. 6 of repetition 0's final MT-LRP and LRP-4 encoders of the static run.
fn inspect_encoders(out: &Path, cfg: &Config, device: &Device) -> Result<Vec<(String, PathBuf)>> {
    let last = cfg.experiment.episodes_per_task;
    let mut figures = Vec::new();
    for method in ["mtlrp", "lrp-4"] {
        let job = out.join("fig3-static/jobs").join(method).join("rep00");
        let encoder = LearnedEncoder::load(&job.join(format!("agent-r{last}/encoder")), device)?;
        let data = collected_data(&job)?;
        let dir = out.join(format!("inspect-{method}"));
        for path in inspect(&encoder, &data, &dir)? {
            figures.push((method.to_string(), path));
        }
    }
    Ok(figures)
}
