//! `mtlrp experiment`: the learning-curve protocol for every method of a config; resumable,
//! and split over machines with `--shard K/N`, then `--merge DIR`.

use std::path::{Path, PathBuf};

use super::{say, BackendArg, FlagOverrides, OverlayArgs};
use mtlrp::config::Config;
use mtlrp::experiment::shard::Shard;
use mtlrp::experiment::{claimed_run, merge_experiment, run_experiment, run_shard, Outcome};
use mtlrp::Error;

#[derive(clap::Args)]
#[command(
    after_help = "Examples:\n  mtlrp experiment --config configs/fig3-static.toml --out fig3\n  mtlrp experiment --config configs/fig3-static.toml --out fig3 --shard 1/4   # one of 4 machines\n  mtlrp experiment --config configs/fig7-task-coherence.toml --set experiment.seed=3 --out fig7-seed-3\n  mtlrp experiment --merge fig3"
)]
pub struct Args {
    /// Config (TOML) with the methods and the protocol ([experiment]); not with --merge.
    #[arg(long, required_unless_present = "merge")]
    config: Option<PathBuf>,
    /// Output folder: results.csv, summary.json, the figure, and jobs/ (resume state).
    #[arg(long, required_unless_present = "merge")]
    out: Option<PathBuf>,
    /// Repetitions (default: the config's experiment.repetitions).
    #[arg(long)]
    repetitions: Option<usize>,
    /// Worker threads (default: the config's experiment.threads; 0 = all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Run only shard K of N of the jobs (method × repetition), for cluster job arrays; every
    /// shard writes into the same --out, and `--merge` gathers them.
    #[arg(long, value_name = "K/N")]
    shard: Option<Shard>,
    /// Gather the jobs in DIR into results.csv, summary.json and the figure (all of them must
    /// have finished, unless --partial).
    #[arg(
        long,
        value_name = "DIR",
        conflicts_with_all = ["config", "out", "shard", "repetitions", "threads", "backend", "overlay", "set"]
    )]
    merge: Option<PathBuf>,
    /// With --merge: gather the stages finished so far, even if some jobs have not finished.
    #[arg(long, requires = "merge")]
    partial: bool,
    #[command(flatten)]
    keys: OverlayArgs,
    #[command(flatten)]
    backend: BackendArg,
}

pub fn run(args: Args) -> Result<(), Error> {
    if let Some(dir) = &args.merge {
        let (cfg, _) = claimed_run(dir)?;
        let outcome = merge_experiment(&cfg, dir, args.partial, 0.0)?;
        say!(
            "merged {} stage rows of {} jobs",
            outcome.rows.len(),
            cfg.experiment.methods.len() * cfg.experiment.repetitions
        );
        print_final(&outcome);
        say!("wrote {}", dir.join("results.csv").display());
        return Ok(());
    }
    let (config, out) = (args.config.expect("clap requires --config"), args.out.expect("clap requires --out"));
    let mut cfg = load_config(&config, &args.keys)?;
    let mut overrides = FlagOverrides::default();
    overrides.set("--repetitions", &mut cfg.experiment.repetitions, args.repetitions);
    overrides.set("--threads", &mut cfg.experiment.threads, args.threads);
    overrides.validate(&cfg, &config)?;
    match args.shard {
        Some(shard) => run_one_shard(&cfg, &out, shard, args.backend),
        None => {
            let outcome = run_experiment(&cfg, &out, args.backend.name)?;
            print_final(&outcome);
            say!("wrote {} ({:.1} s)", out.join("results.csv").display(), outcome.seconds);
            Ok(())
        }
    }
}

/// The config at `path` with the `--overlay` and `--set` keys laid over it.
fn load_config(path: &Path, keys: &OverlayArgs) -> Result<Config, Error> {
    Config::load_with(path, &keys.overrides()?)
}

fn run_one_shard(cfg: &Config, out: &Path, shard: Shard, backend: BackendArg) -> Result<(), Error> {
    let jobs = run_shard(&[(cfg, out)], cfg.experiment.threads, backend.name, shard)?;
    let (_, unfinished) = mtlrp::experiment::job::experiment_rows(cfg, out)?;
    let total = cfg.experiment.methods.len() * cfg.experiment.repetitions;
    say!(
        "shard {shard}: its {jobs} job(s) finished; the experiment in {} has {} of {total} finished",
        out.display(),
        total - unfinished.len()
    );
    Ok(())
}

fn print_final(outcome: &Outcome) {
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Keys {
        #[command(flatten)]
        keys: OverlayArgs,
    }

    fn keys(args: &[&str]) -> OverlayArgs {
        Keys::parse_from(std::iter::once("test").chain(args.iter().copied())).keys
    }

    /// `--set` replaces only its key, over `--overlay`'s; a key no config has is refused.
    #[test]
    fn overlay_and_set_replace_only_their_keys_of_the_config() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let config = root.join("configs/fig7-task-coherence.toml");
        let overlay = root.join("configs/overlays/paper-settings.toml");
        let file = Config::load(&config).unwrap();
        let overlay = overlay.to_str().unwrap();
        let cfg = load_config(
            &config,
            &keys(&["--overlay", overlay, "--set", "experiment.seed=3", "--set", "loss.causality=3"]),
        )
        .unwrap();
        assert_eq!((file.experiment.seed, cfg.experiment.seed), (1, 3));
        assert_eq!((cfg.loss.causality, cfg.train.final_lr), (3.0, 0.005));
        let mut expected = file.clone();
        (expected.experiment.seed, expected.loss.causality) = (3, 3.0);
        (expected.train.lr, expected.train.final_lr) = (0.005, 0.005);
        assert_eq!(cfg, expected);
        let misspelt = load_config(&config, &keys(&["--set", "experiment.sed=3"])).unwrap_err().to_string();
        assert!(misspelt.contains("experiment.sed"), "{misspelt}");
    }
}
