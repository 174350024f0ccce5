//! `mtlrp calibrate`: what the random agent, every constant velocity and the oracle earn.

use std::path::Path;

use super::{say, ConfigArg};
use mtlrp::sim::calibrate::{calibrate, Calibration};
use mtlrp::sim::rollout::EpisodeSummary;
use mtlrp::Error;

#[derive(clap::Args)]
#[command(
    after_help = "Examples:\n  mtlrp calibrate --rounds 100 --seed 7\n  mtlrp calibrate --config configs/three-cars-static.toml --json"
)]
pub struct Args {
    #[command(flatten)]
    config: ConfigArg,
    /// Rounds of one episode per task for each policy.
    #[arg(long, default_value_t = 250, value_parser = clap::value_parser!(u64).range(1..))]
    rounds: u64,
    /// Seeds the episodes' starts and the random agent.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> Result<(), Error> {
    let (cfg, source) = args.config.load()?;
    let result = calibrate(&cfg.env, args.rounds as usize, args.seed);
    if args.json {
        say!("{}", serde_json::to_string_pretty(&result).expect("calibration serialises"));
    } else {
        print_table(&source, &result);
    }
    Ok(())
}

fn print_table(config: &Path, c: &Calibration) {
    say!("{}: {:.1} % of the lap in limited corners", config.display(), 100.0 * c.limited_fraction);
    say!("{:<16} {:>9} {:>7} {:>11} {:>9}", "policy", "episodes", "mean", "s.e.", "crashes/step");
    let row = |name: String, s: &EpisodeSummary| {
        say!("{:<16} {:>9} {:>7.2} {:>11.2} {:>9.4}", name, s.episodes, s.mean_reward, s.sem_reward, s.crash_rate);
    };
    row("random".into(), &c.random);
    for (v, s) in &c.constant {
        row(format!("constant {v:.2}"), s);
    }
    row("oracle".into(), &c.oracle);
    say!(
        "best constant: {:.2} ({:.2}); oracle / best constant = {:.2}",
        c.best_constant.0,
        c.best_constant.1.mean_reward,
        c.oracle_over_best_constant
    );
}
