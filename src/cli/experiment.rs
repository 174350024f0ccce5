//! `mtlrp experiment`: the learning-curve protocol for every method of a config; resumable.

use std::path::PathBuf;

use super::{say, BackendArg, Overrides};
use mtlrp::config::Config;
use mtlrp::experiment::run_experiment;
use mtlrp::Error;

#[derive(clap::Args)]
pub struct Args {
    #[arg(long)]
    config: PathBuf,
    /// Output folder: results.csv, summary.json, the figure, and jobs/ (resume state).
    #[arg(long)]
    out: PathBuf,
    /// Repetitions (default: the config's experiment.repetitions).
    #[arg(long)]
    repetitions: Option<usize>,
    /// Worker threads (default: the config's experiment.threads; 0 = all cores).
    #[arg(long)]
    threads: Option<usize>,
    #[command(flatten)]
    backend: BackendArg,
}

pub fn run(args: Args) -> Result<(), Error> {
    let mut cfg = Config::load(&args.config)?;
    let mut overrides = Overrides::default();
    overrides.set("--repetitions", &mut cfg.experiment.repetitions, args.repetitions);
    overrides.set("--threads", &mut cfg.experiment.threads, args.threads);
    overrides.validate(&cfg, &args.config)?;
    let outcome = run_experiment(&cfg, &args.out, args.backend.name)?;
    for (method, curve) in &outcome.summary.methods {
        if let Some(p) = curve.last() {
            say!(
                "{method:<20} d = {:>5}: {:>8.2} ± {:.2} ({} repetitions)",
                p.samples,
                p.reward,
                p.reward_sem,
                p.repetitions
            );
        }
    }
    say!("wrote {} ({:.1} s)", args.out.join("results.csv").display(), outcome.seconds);
    Ok(())
}
