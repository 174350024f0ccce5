//! The `mtlrp` command line: argument parsing and printing, nothing else.

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use mtlrp::calibrate::{calibrate, Calibration};
use mtlrp::collect::collect;
use mtlrp::config::Config;
use mtlrp::config::Method;
use mtlrp::dataset::Dataset;
use mtlrp::encoders::learned::LearnedEncoder;
use mtlrp::encoders::EncoderInput;
use mtlrp::experiment::sweep::{merge_sweep, run_sweep, Shard, Sweep};
use mtlrp::policy::RandomPolicy;
use mtlrp::report::frames::render_frames;
use mtlrp::report::inspect::inspect;
use mtlrp::report::reproduce::{reproduce, Scale};
use mtlrp::rl::stage::run_learned;
use mtlrp::rl::stage::{run_baseline, Baseline, RlReport};
use mtlrp::training::{
    bench_train, compare_backends, evaluate_loss, meta_for, save_trained, train_encoder, write_states, BenchBackends,
    EpochBar,
};
use mtlrp::Error;
use mtlrp_model::Backend;

/// `println!` that ends the process quietly when stdout has been closed (output piped into
/// `head`, say), instead of panicking.
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        if writeln!(std::io::stdout(), $($arg)*).is_err() {
            std::process::exit(0);
        }
    }};
}

#[derive(Parser)]
#[command(
    name = "mtlrp",
    version,
    about = "Multi-task state representation learning with robotic priors (MT-LRP) on slot-car racing"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// `--backend`, on every command that runs Burn.
#[derive(clap::Args, Clone, Copy)]
struct BackendArg {
    /// Burn backend: ndarray (default), or flex, wgpu, cuda where built with that cargo feature.
    #[arg(id = "backend", long = "backend", value_name = "NAME", default_value_t = Backend::Ndarray)]
    name: Backend,
}

impl BackendArg {
    fn open(self) -> Result<burn::tensor::Device, Error> {
        Ok(self.name.open()?)
    }
}

#[derive(Subcommand)]
enum Command {
    /// Collect experience with a uniformly random policy and write DIR/dataset.npz.
    Collect {
        /// Scenario config (TOML).
        #[arg(long)]
        config: PathBuf,
        /// Episodes per task (default: the config's collect.episodes_per_task).
        #[arg(long)]
        episodes_per_task: Option<usize>,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
    },
    /// Report what the random agent, every constant velocity and the oracle earn.
    Calibrate {
        #[arg(long)]
        config: PathBuf,
        /// Rounds of one episode per task for each policy.
        #[arg(long, default_value_t = 250)]
        rounds: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Train an MT-LRP (or LRP) encoder and write a checkpoint folder.
    Train {
        #[arg(long)]
        config: PathBuf,
        /// Dataset (.npz) to learn from.
        #[arg(long)]
        data: PathBuf,
        /// Checkpoint folder to write (encoder.bpk, config.json, meta.json, train_log.csv, loss.png).
        #[arg(long)]
        out: PathBuf,
        /// Encoder to train (default: the config's model.method).
        #[arg(long, value_enum)]
        method: Option<Method>,
        /// Epochs (default: the config's train.epochs).
        #[arg(long)]
        epochs: Option<usize>,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[command(flatten)]
        backend: BackendArg,
    },
    /// Encode a dataset with a checkpoint: states [n, M], gates χ [n, T], gate (argmax) [n].
    Encode {
        #[arg(long)]
        encoder: PathBuf,
        #[arg(long)]
        data: PathBuf,
        /// Output .npz.
        #[arg(long)]
        out: PathBuf,
        #[command(flatten)]
        backend: BackendArg,
    },
    /// Write a checkpoint's encoder as safetensors (PyTorch layout) for PyTorch and numpy users.
    Export {
        #[arg(long)]
        encoder: PathBuf,
        /// Output file (default: CKPT/encoder.safetensors).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Every loss term of a checkpoint on a dataset, as JSON.
    Loss {
        #[arg(long)]
        encoder: PathBuf,
        #[arg(long)]
        data: PathBuf,
        #[command(flatten)]
        backend: BackendArg,
    },
    /// Fig. 4 (states), Fig. 6 (weights) and gates.json for a checkpoint on a dataset.
    Inspect {
        #[arg(long)]
        encoder: PathBuf,
        #[arg(long)]
        data: PathBuf,
        #[arg(long)]
        out: PathBuf,
        #[command(flatten)]
        backend: BackendArg,
    },
    /// Learn kNN-TD policies on a representation of a dataset and evaluate them greedily.
    Rl {
        #[arg(long)]
        config: PathBuf,
        /// Dataset (.npz) to learn from.
        #[arg(long)]
        data: PathBuf,
        /// An encoder checkpoint (MT-LRP: one policy per gate unit).
        #[arg(long, conflicts_with = "baseline", required_unless_present = "baseline")]
        encoder: Option<PathBuf>,
        /// A baseline representation (or policy) instead of an encoder checkpoint.
        #[arg(long, value_enum)]
        baseline: Option<Baseline>,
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
    },
    /// Run the learning-curve protocol (§5.1) for every method of a config; resumable.
    Experiment {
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
    },
    /// Run a grid of config overrides (a sweep file), or merge the finished points of one.
    Sweep {
        /// Sweep file (TOML: base, [set], [grid]); not needed with --merge.
        #[arg(long, required_unless_present = "merge")]
        config: Option<PathBuf>,
        /// Output folder of the sweep.
        #[arg(long, required_unless_present = "merge")]
        out: Option<PathBuf>,
        /// Run only the points whose index ≡ K mod N (for cluster job arrays).
        #[arg(long, value_name = "K/N")]
        shard: Option<Shard>,
        /// Gather the finished points of the sweep in DIR into sweep.csv and a PNG per key.
        #[arg(long, value_name = "DIR", conflicts_with_all = ["config", "out", "shard", "backend"])]
        merge: Option<PathBuf>,
        #[command(flatten)]
        backend: BackendArg,
    },
    /// Every figure of the paper (Fig. 3–7) from the embedded configs, and report.md.
    Reproduce {
        /// 2 repetitions of 10 episodes per task instead of the paper's 10 of 40 (minutes).
        #[arg(long)]
        quick: bool,
        /// Output folder (default: artifacts/reproduce, or artifacts/reproduce-quick).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        #[command(flatten)]
        backend: BackendArg,
    },
    /// Measure the speed of a stage and print JSON.
    Bench {
        #[command(subcommand)]
        what: BenchCommand,
    },
    /// Write PNGs of observations (magnified), high-resolution frames and an episode strip.
    Render {
        #[arg(long)]
        config: PathBuf,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long)]
        out: PathBuf,
    },
}

#[derive(Subcommand)]
enum BenchCommand {
    /// Seconds per MT-LRP training epoch (8 000 transitions, B = 100, T = 5, M = 2, N = 768).
    Train {
        /// Real data instead of synthetic.
        #[arg(long)]
        data: Option<PathBuf>,
        #[arg(long, default_value_t = 11)]
        epochs: usize,
        /// A built backend, or `all` to compare every built backend.
        #[arg(long, value_name = "NAME|all", default_value = "ndarray")]
        backend: BenchBackends,
    },
    /// Seconds to learn a policy from 8 000 random transitions for M = 2, 20 and 768.
    Rl {
        /// Scenario and [rl] settings (default: the built-in two-car static scenario).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Repetitions per size (the median is reported).
        #[arg(long, default_value_t = 5)]
        repeats: usize,
    },
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code() as u8)
        }
    }
}

fn run(cli: Cli) -> Result<(), Error> {
    match cli.command {
        Command::Collect { config, episodes_per_task, seed, out } => {
            let cfg = Config::load(&config)?;
            let episodes = episodes_per_task.unwrap_or(cfg.collect.episodes_per_task);
            if episodes == 0 {
                return Err(Error::Argument {
                    arg: "--episodes-per-task".into(),
                    message: "must be at least 1".into(),
                });
            }
            let bar = progress_bar((episodes * cfg.env.n_cars) as u64, "collecting");
            let policy = RandomPolicy { n_actions: cfg.env.velocities.len() };
            let (dataset, report) = collect(&cfg.env, policy, cfg.collect.epsilon, episodes, seed, |_| bar.inc(1));
            bar.finish_and_clear();
            let path = out.join("dataset.npz");
            dataset.write_npz(&path)?;
            let s = &report.summary;
            say!("wrote {} ({} rows, {} tasks)", path.display(), report.rows, report.tasks);
            say!(
                "episodes {}  mean reward {:.2} ± {:.2} (s.e.)  crash rate {:.4} per step  time {:.2} s",
                s.episodes,
                s.mean_reward,
                s.sem_reward,
                s.crash_rate,
                report.seconds
            );
            Ok(())
        }
        Command::Calibrate { config, rounds, seed, json } => {
            let cfg = Config::load(&config)?;
            let result = calibrate(&cfg.env, rounds.max(1), seed);
            if json {
                say!("{}", serde_json::to_string_pretty(&result).expect("calibration serialises"));
            } else {
                print_calibration(&config, &result);
            }
            Ok(())
        }
        Command::Train { config, data, out, method, epochs, seed, backend } => {
            let mut cfg = Config::load(&config)?;
            if let Some(epochs) = epochs {
                cfg.train.epochs = epochs.max(1);
            }
            let method = method.unwrap_or(cfg.model.method);
            cfg.model.method = method;
            let dataset = Dataset::read_npz(&data)?;
            let mut bar = EpochBar::new();
            let trained = train_encoder(&cfg, method, &dataset, seed, &backend.open()?, &mut bar)?;
            bar.0.finish_and_clear();
            let meta = meta_for(&trained, method, &dataset, &cfg, seed);
            save_trained(&out, &trained, &meta, &cfg)?;
            let last = trained.history.last().expect("at least one epoch");
            let seconds: f64 = trained.history.iter().map(|r| r.seconds).sum();
            say!(
                "wrote {} ({} epochs in {seconds:.2} s; final training loss {:.4})",
                out.display(),
                last.epoch,
                last.train.total
            );
            if let Some(v) = &last.validation {
                say!("validation loss {:.4}", v.total);
            }
            Ok(())
        }
        Command::Encode { encoder, data, out, backend } => {
            let encoder = LearnedEncoder::load(&encoder, &backend.open()?)?;
            let dataset = Dataset::read_npz(&data)?;
            let (states, gates) = encoder.states_and_gates(EncoderInput::of_dataset(&dataset))?;
            write_states(&out, &states, &gates)?;
            say!("wrote {} (states {:?}, gates {:?})", out.display(), states.dim(), gates.dim());
            Ok(())
        }
        Command::Export { encoder, out } => {
            let out = out.unwrap_or_else(|| encoder.join("encoder.safetensors"));
            let checkpoint = mtlrp::checkpoint::load(&encoder, &mtlrp_model::ndarray_device())?;
            mtlrp::checkpoint::export_safetensors(&checkpoint, &out)?;
            say!("wrote {}", out.display());
            Ok(())
        }
        Command::Loss { encoder, data, backend } => {
            let encoder = LearnedEncoder::load(&encoder, &backend.open()?)?;
            let dataset = Dataset::read_npz(&data)?;
            let report = evaluate_loss(encoder.encoder(), &dataset, &encoder.checkpoint.config)?;
            say!("{}", serde_json::to_string_pretty(&report).expect("serialises"));
            Ok(())
        }
        Command::Inspect { encoder, data, out, backend } => {
            let encoder = LearnedEncoder::load(&encoder, &backend.open()?)?;
            let dataset = Dataset::read_npz(&data)?;
            dataset.require_ground_truth(&data, "inspect (it compares χ with the true tasks)")?;
            for path in inspect(&encoder, &dataset, &out)? {
                say!("wrote {}", path.display());
            }
            Ok(())
        }
        Command::Rl { config, data, encoder, baseline, test_episodes, seed, out, backend } => {
            let mut cfg = Config::load(&config)?;
            if let Some(n) = test_episodes {
                cfg.rl.test_episodes_per_task = n.max(1);
            }
            let dataset = Dataset::read_npz(&data)?;
            if baseline == Some(Baseline::TruePosition) {
                dataset.require_ground_truth(&data, "--baseline true-position")?;
            }
            let report = match (encoder, baseline) {
                (Some(path), _) => {
                    let encoder = LearnedEncoder::load(&path, &backend.open()?)?;
                    run_learned(&encoder, &dataset, &cfg.env, &cfg.rl, seed, &out)?
                }
                (None, Some(baseline)) => run_baseline(baseline, &dataset, &cfg.env, &cfg.rl, seed, &out)?,
                (None, None) => unreachable!("clap requires --encoder or --baseline"),
            };
            print_rl(&report, &out);
            Ok(())
        }
        Command::Experiment { config, out, repetitions, threads, backend } => {
            let mut cfg = Config::load(&config)?;
            if let Some(r) = repetitions {
                cfg.experiment.repetitions = r.max(1);
            }
            if let Some(t) = threads {
                cfg.experiment.threads = t;
            }
            let outcome = mtlrp::experiment::run_experiment(&cfg, &out, backend.name)?;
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
            say!("wrote {} ({:.1} s)", out.join("results.csv").display(), outcome.seconds);
            Ok(())
        }
        Command::Sweep { config, out, shard, merge, backend } => {
            if let Some(dir) = merge {
                let (written, points) = merge_sweep(&dir)?;
                say!("merged {points} finished points");
                written.iter().for_each(|p| say!("wrote {}", p.display()));
                return Ok(());
            }
            let (config, out) = (config.expect("clap requires --config"), out.expect("clap requires --out"));
            let sweep = Sweep::load(&config)?;
            let done = run_sweep(&sweep, &out, shard, backend.name)?;
            say!("{} of {} points finished in {}", done.len(), sweep.points.len(), out.display());
            Ok(())
        }
        Command::Reproduce { quick, out, threads, backend } => {
            let (scale, default) =
                if quick { (Scale::Quick, "artifacts/reproduce-quick") } else { (Scale::Full, "artifacts/reproduce") };
            let out = out.unwrap_or_else(|| PathBuf::from(default));
            let report = reproduce(scale, &out, threads, backend.name)?;
            say!("wrote {}", report.display());
            Ok(())
        }
        Command::Bench { what: BenchCommand::Train { data, epochs, backend } } => {
            let json = match backend {
                BenchBackends::One(b) => serde_json::to_string_pretty(&bench_train(data.as_deref(), epochs.max(2), b)?),
                BenchBackends::All => serde_json::to_string_pretty(&compare_backends(data.as_deref(), epochs.max(2))?),
            };
            say!("{}", json.expect("bench serialises"));
            Ok(())
        }
        Command::Bench { what: BenchCommand::Rl { config, repeats } } => {
            let cfg = match config {
                Some(path) => Config::load(&path)?,
                None => Config::default(),
            };
            let result = mtlrp::rl::bench::bench_rl(&cfg, repeats.max(1));
            say!("{}", serde_json::to_string_pretty(&result).expect("bench serialises"));
            Ok(())
        }
        Command::Render { config, seed, out } => {
            let cfg = Config::load(&config)?;
            for path in render_frames(&cfg.env, seed, &out)? {
                say!("wrote {}", path.display());
            }
            Ok(())
        }
    }
}

fn progress_bar(len: u64, what: &str) -> ProgressBar {
    // indicatif draws nothing when stderr is not a terminal.
    let bar = ProgressBar::new(len);
    let style =
        ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} {per_sec} eta {eta}").expect("valid template");
    bar.set_style(style.progress_chars("=> "));
    bar.set_message(what.to_string());
    bar
}

fn print_calibration(config: &Path, c: &Calibration) {
    say!("{}: {:.1} % of the lap in limited corners", config.display(), 100.0 * c.limited_fraction);
    say!("{:<16} {:>9} {:>7} {:>11} {:>9}", "policy", "episodes", "mean", "s.e.", "crashes/step");
    let row = |name: String, s: &mtlrp::rollout::Summary| {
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

fn print_rl(r: &RlReport, out: &Path) {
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
