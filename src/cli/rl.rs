//! `mtlrp rl`: kNN-TD policies on a representation of a dataset, evaluated greedily.

use std::path::{Path, PathBuf};

use super::{say, Overrides};
use mtlrp::config::{Config, Method};
use mtlrp::dataset::Dataset;
use mtlrp::representation::learned::LearnedEncoder;
use mtlrp::rl::learn::{run_baseline, run_learned, RlReport};
use mtlrp::Error;
use mtlrp_model::Backend;

#[derive(clap::Args)]
pub struct Args {
    #[arg(long)]
    config: PathBuf,
    /// Dataset (.npz) to learn from.
    #[arg(long)]
    data: PathBuf,
    /// An encoder checkpoint (MT-LRP: one policy per gate unit).
    #[arg(long, conflicts_with = "baseline", required_unless_present = "baseline")]
    encoder: Option<PathBuf>,
    /// A method that needs no checkpoint: pca (M = the config's rl.pca_components), pca-M, raw,
    /// true-position (upper baseline), random (lower baseline) or oracle (the ceiling).
    #[arg(long, value_name = "METHOD")]
    baseline: Option<String>,
    /// Greedy test episodes per task (default: the config's rl.test_episodes_per_task).
    #[arg(long)]
    test_episodes: Option<usize>,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output folder: eval.json, agent.json, velocity-along-lap.png (2-D states).
    #[arg(long)]
    out: PathBuf,
    /// Burn backend the encoder checkpoint runs on (see `train --help`).
    #[arg(long = "backend", value_name = "NAME", default_value_t = Backend::Ndarray, requires = "encoder")]
    backend: Backend,
}

pub fn run(args: Args) -> Result<(), Error> {
    let mut cfg = Config::load(&args.config)?;
    let mut overrides = Overrides::default();
    overrides.set("--test-episodes", &mut cfg.rl.test_episodes_per_task, args.test_episodes);
    overrides.validate(&cfg, &args.config)?;
    let dataset = Dataset::read_npz(&args.data)?;
    let report = match (&args.encoder, &args.baseline) {
        (Some(path), _) => {
            dataset.require_actions_below(&args.data, cfg.env.velocities.len())?;
            let encoder = LearnedEncoder::load(path, &args.backend.open()?)?;
            run_learned(&encoder, &dataset, &cfg.env, &cfg.rl, args.seed, &args.out)?
        }
        (None, Some(name)) => {
            let method = baseline(name, &cfg)?;
            if method == Method::TruePosition {
                dataset.require_ground_truth(&args.data, "--baseline true-position")?;
            }
            if method.learns() {
                dataset.require_actions_below(&args.data, cfg.env.velocities.len())?;
            }
            run_baseline(method, &dataset, &cfg.env, &cfg.rl, args.seed, &args.out)?
        }
        (None, None) => unreachable!("clap requires --encoder or --baseline"),
    };
    print_report(&report, &args.out);
    Ok(())
}

/// The method `--baseline NAME` names.
fn baseline(name: &str, cfg: &Config) -> Result<Method, Error> {
    let refuse = |message: String| Error::Argument { arg: "--baseline".into(), message };
    let expected = "pca, pca-M, raw, true-position, random or oracle (an encoder's checkpoint goes to --encoder)";
    let method = match name {
        "pca" => Method::Pca(cfg.rl.pca_components),
        _ => name.parse().map_err(|_| refuse(format!("unknown baseline {name:?}; expected {expected}")))?,
    };
    if method.trains_encoder() {
        return Err(refuse(format!("{method} is trained with the robotic priors: pass its checkpoint with --encoder")));
    }
    Ok(method)
}

fn print_report(r: &RlReport, out: &Path) {
    let e = &r.evaluation;
    say!(
        "{}: mean test reward {:.2} ± {:.2} over {} episodes (per task: {})  crash rate {:.4}",
        r.method,
        e.overall.mean_reward,
        e.overall.sem_reward,
        e.overall.episodes,
        e.per_task.iter().map(|m| format!("{m:.2}")).collect::<Vec<_>>().join(", "),
        e.overall.crash_rate
    );
    say!("encode {:.3} s, learn {:.3} s; wrote {}", r.encode_seconds, r.learn_seconds, out.join("eval.json").display());
}
