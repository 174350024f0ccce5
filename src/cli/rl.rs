//! `mtlrp rl`: kNN-TD policies on a representation of a dataset, evaluated greedily in the
//! simulator, or (`--no-eval`) learnt only, from recorded data of any robot.

use std::path::{Path, PathBuf};

use super::{say, ConfigArg, FlagOverrides};
use mtlrp::config::{Config, Method};
use mtlrp::dataset::Dataset;
use mtlrp::progress::count;
use mtlrp::representation::checkpoint::DataOrigin;
use mtlrp::representation::learned::LearnedEncoder;
use mtlrp::representation::pca::Pca;
use mtlrp::rl::learn::{run_baseline, run_learned, Evaluate, RlOutcome};
use mtlrp::Error;
use mtlrp_model::Backend;

#[derive(clap::Args)]
#[command(group = clap::ArgGroup::new("representation").args(["encoder", "baseline"]).required(true))]
#[command(
    after_help = "Examples:\n  mtlrp rl --data data/dataset.npz --encoder ckpt --out rl-mtlrp\n  mtlrp rl --data data/dataset.npz --baseline pca --out rl-pca\n  mtlrp rl --data my.npz --encoder my-ckpt --no-eval --out my-agent"
)]
pub struct Args {
    #[command(flatten)]
    config: ConfigArg,
    /// Dataset (.npz) to learn from.
    #[arg(long)]
    data: PathBuf,
    /// An encoder checkpoint (MT-LRP: one policy per gate unit).
    #[arg(long)]
    encoder: Option<PathBuf>,
    /// A method that needs no checkpoint: pca (M = the config's rl.pca_components), pca-M, raw,
    /// true-position (upper baseline), random (lower baseline) or oracle (the ceiling).
    #[arg(long, value_name = "METHOD")]
    baseline: Option<String>,
    /// Greedy test episodes per task (default: the config's rl.test_episodes_per_task).
    #[arg(long, conflicts_with = "no_eval")]
    test_episodes: Option<usize>,
    /// Learn the policies only, with no evaluation in the simulator: writes agent.json and
    /// learn.json. For data of another robot or scenario; `mtlrp act` then applies the agent.
    #[arg(long)]
    no_eval: bool,
    /// With --no-eval: the number of actions (default: the highest action in the data + 1).
    /// It may only raise that count; the policies never choose an action the data lack.
    #[arg(long, requires = "no_eval")]
    actions: Option<usize>,
    /// Evaluate in the simulator even where the data (or the encoder's) were not collected
    /// there, or in another scenario than the config's [env].
    #[arg(long, conflicts_with = "no_eval")]
    eval_anyway: bool,
    /// Seeds the prototype sampling and the test episodes.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output folder: eval.json (learn.json with --no-eval), agent.json, velocity-along-lap.png
    /// (2-D states, in the simulator).
    #[arg(long)]
    out: PathBuf,
    /// Print what eval.json (learn.json) holds, as JSON, instead of a summary.
    #[arg(long)]
    json: bool,
    /// Burn backend the encoder checkpoint runs on (see `train --help`).
    #[arg(long = "backend", value_name = "NAME", default_value_t = Backend::Ndarray, requires = "encoder")]
    backend: Backend,
}

pub fn run(args: Args) -> Result<(), Error> {
    let (mut cfg, source) = args.config.load()?;
    let mut overrides = FlagOverrides::default();
    overrides.set("--test-episodes", &mut cfg.rl.test_episodes_per_task, args.test_episodes);
    overrides.validate(&cfg, &source)?;
    let dataset = Dataset::read_npz(&args.data)?;
    let evaluate = if args.no_eval {
        Evaluate::No { n_actions: actions_of_data(&dataset, args.actions)? }
    } else {
        Evaluate::InSimulator
    };
    let in_simulator = evaluate == Evaluate::InSimulator && !args.eval_anyway;
    let n_actions = match evaluate {
        Evaluate::No { n_actions } => n_actions,
        Evaluate::InSimulator => cfg.env.velocities.len(),
    };
    let (outcome, written) = match (&args.encoder, &args.baseline) {
        (Some(path), _) => {
            dataset.require_actions_below(&args.data, n_actions)?;
            if in_simulator {
                require_simulator_data(&dataset, &args.data, &cfg)?;
            }
            let encoder = LearnedEncoder::load(path, &args.backend.open()?)?;
            if in_simulator {
                require_simulator_checkpoint(&encoder, &cfg)?;
            }
            run_learned(&encoder, &dataset, &cfg.env, &cfg.rl, args.seed, &args.out, evaluate)?
        }
        (None, Some(name)) => {
            let method = baseline(name, &cfg)?;
            if method == Method::TruePosition {
                dataset.require_positions(&args.data, "--baseline true-position")?;
            }
            if method.learns() {
                dataset.require_actions_below(&args.data, n_actions)?;
            }
            if let Method::Pca(_) = method {
                let (n, d) = dataset.observations.dim();
                Pca::check_size(n, d).map_err(|message| Error::dataset(&args.data, "observations", message))?;
            }
            if in_simulator && method.learns() {
                require_simulator_data(&dataset, &args.data, &cfg)?;
            }
            run_baseline(method, &dataset, &cfg.env, &cfg.rl, args.seed, &args.out, evaluate)?
        }
        (None, None) => unreachable!("clap requires --encoder or --baseline"),
    };
    if args.json {
        let text = std::fs::read_to_string(&written).map_err(|e| Error::io(&written, e))?;
        say!("{}", text.trim_end());
    } else {
        print_outcome(&outcome, &written);
    }
    Ok(())
}

/// The action count of `--no-eval`: the highest action in `data` + 1, or `requested` where
/// given (at least 1, and raising it only), with a warning naming the actions the data lack.
fn actions_of_data(data: &Dataset, requested: Option<usize>) -> Result<usize, Error> {
    let seen = data.actions.iter().map(|&a| a.max(0) as usize + 1).max().unwrap_or(0);
    let n = match requested {
        Some(0) => {
            return Err(Error::Argument { arg: "--actions".into(), message: "expected at least 1 action".into() })
        }
        Some(n) => n,
        None => seen.max(1),
    };
    let missing: Vec<String> =
        (0..n).filter(|&a| !data.actions.iter().any(|&b| b == a as i64)).map(|a| a.to_string()).collect();
    if !missing.is_empty() && n >= seen {
        eprintln!(
            "warning: the data hold no transition with action {}: the policies will never choose {}",
            missing.join(", "),
            if missing.len() == 1 { "it" } else { "them" }
        );
    }
    Ok(n)
}

const WAY_OUT: &str = "learn the policies from the data only with --no-eval (then `mtlrp act`), \
    or evaluate in the simulator all the same with --eval-anyway";

/// Refuses to evaluate in the simulator policies learnt from `data` that it did not collect,
/// or collected in another scenario than `cfg`'s.
fn require_simulator_data(data: &Dataset, path: &Path, cfg: &Config) -> Result<(), Error> {
    let refuse = |message: String| Err(Error::dataset(path, "scenario", message));
    let Some(scenario) = &data.scenario else {
        return refuse(format!(
            "is missing: the data were not collected by mtlrp's simulator, so its test episodes say nothing \
             of policies learnt from them; {WAY_OUT}"
        ));
    };
    match cfg.env.differences(scenario) {
        Ok(keys) if keys.is_empty() => Ok(()),
        Ok(keys) => refuse(format!(
            "the data were collected in another scenario than the config's (they differ in {}): give \
             the config they were collected with, or {WAY_OUT}",
            keys.join(", ")
        )),
        Err(e) => refuse(format!("is not a scenario of this version of mtlrp ({e}); {WAY_OUT}")),
    }
}

/// Refuses to evaluate in the simulator an encoder trained on data it did not collect.
fn require_simulator_checkpoint(encoder: &LearnedEncoder, cfg: &Config) -> Result<(), Error> {
    let dataset = &encoder.checkpoint.meta.dataset;
    let refuse = |message: String| Err(Error::input(format!("encoder {}", encoder.path.display()), message));
    match (&dataset.origin, &dataset.scenario) {
        (Some(DataOrigin::OwnData), _) => refuse(format!(
            "it was trained on data that mtlrp's simulator did not collect (its meta.json: dataset.origin \
             \"own data\"); {WAY_OUT}"
        )),
        (_, Some(scenario)) => match cfg.env.differences(&scenario.to_string()) {
            Ok(keys) if !keys.is_empty() => refuse(format!(
                "it was trained on data of another scenario than the config's (they differ in {}): give \
                 the config it was trained with, or {WAY_OUT}",
                keys.join(", ")
            )),
            _ => Ok(()),
        },
        _ => Ok(()), // a checkpoint from before the origin was recorded
    }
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

fn print_outcome(outcome: &RlOutcome, written: &Path) {
    if let RlOutcome::Evaluated(r) = outcome {
        let e = &r.evaluation;
        say!(
            "{}: mean test reward {:.2} ± {:.2} over {} episodes (per task: {}); crashes in {:.2} % of steps",
            r.learning.method,
            e.overall.mean_reward,
            e.overall.sem_reward,
            e.overall.episodes,
            e.per_task.iter().map(|m| format!("{m:.2}")).collect::<Vec<_>>().join(", "),
            100.0 * e.overall.crash_rate
        );
    }
    let l = outcome.learning();
    say!(
        "{}: {} of {} from {} (per gate: {:?}); encode {:.3} s, learn {:.3} s; wrote {}",
        l.method,
        count(l.prototypes_per_policy.len(), "policy"),
        count(l.n_actions, "action"),
        count(l.transitions, "transition"),
        l.transitions_per_gate,
        l.encode_seconds,
        l.learn_seconds,
        written.display()
    );
}
