//! The `mtlrp` command line: one `#[derive(Args)]` struct and one `run` function per command
//! (a file each), dispatched from [`main`]. Commands parse, call the library and print; they
//! hold no logic of their own beyond applying command-line overrides to a config.

mod act;
mod bench;
mod calibrate;
mod check;
mod collect;
mod compare;
mod completions;
mod config;
mod convert;
mod encode;
mod experiment;
mod export;
mod inspect;
mod loss;
mod render;
mod reproduce;
mod rl;
mod sweep;
mod train;

use clap::{CommandFactory, Parser, Subcommand};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use mtlrp::config::{Config, Overrides};
use mtlrp::dataset::Dataset;
use mtlrp::representation::learned::LearnedEncoder;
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
pub(crate) use say;

#[derive(Parser)]
#[command(
    name = "mtlrp",
    version,
    about = "Multi-task state representation learning with robotic priors (MT-LRP) on slot-car racing",
    after_help = "Examples:\n  mtlrp reproduce --quick --out results          # every figure of the paper, in minutes\n  \
                  mtlrp collect --out data && mtlrp train --data data/dataset.npz --out ckpt\n  \
                  mtlrp check --data my.npz                      # what the priors will see in your own data\n  \
                  mtlrp rl --data my.npz --encoder ckpt --no-eval --out agent\n\n\
                  `mtlrp help COMMAND` gives the options and examples of each command."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print the complete config as commented TOML: every key, its value, range and meaning.
    Config(config::Args),
    /// Collect experience with a uniformly random policy and write DIR/dataset.npz.
    Collect(collect::Args),
    /// Report what the random agent, every constant velocity and the oracle earn.
    Calibrate(calibrate::Args),
    /// Read another tool's dataset (an srl-zoo folder) into mtlrp's .npz layout.
    Convert(convert::Args),
    /// Say what the robotic priors will see in a dataset, and warn where one has nothing to
    /// learn from (constant rewards, one action, one episode).
    Check(check::Args),
    /// Train an MT-LRP (or LRP) encoder and write a checkpoint folder.
    Train(train::Args),
    /// Encode a dataset with a checkpoint: states [n, M], gates χ [n, T], gate (argmax) [n].
    Encode(encode::Args),
    /// Write a checkpoint's encoder as safetensors (PyTorch layout) for PyTorch and numpy users.
    Export(export::Args),
    /// Every loss term of a checkpoint on a dataset, as JSON.
    ///
    /// `unweighted` terms, their `weights`, the `weighted` terms and the `weighted_total` (what
    /// training minimises), over minibatches of train.batch_size from the shuffle the
    /// training's final loss used: on the encoder's own training data, with nothing held out,
    /// the weighted total is meta.json's final_loss.
    Loss(loss::Args),
    /// Fig. 4 (states), Fig. 6 (weights) and gates.json for a checkpoint on a dataset.
    ///
    /// gates.json holds χ's purity and NMI against the true tasks and, where the data have
    /// `positions`, per task: the affine and kNN R² of the positions from the states, and
    /// srl-zoo's KNN-MSE (k = 5) and GTC.
    Inspect(inspect::Args),
    /// Learn kNN-TD policies on a representation of a dataset; evaluate them greedily in the
    /// simulator, or (--no-eval) keep them for recorded data of any robot.
    Rl(rl::Args),
    /// Apply a saved agent to recorded observations: greedy actions, Q-values, detected tasks.
    Act(act::Args),
    /// Run the learning-curve protocol (§5.1) for every method of a config; resumable.
    Experiment(experiment::Args),
    /// Run a grid of config overrides (a sweep file), or merge the finished points of one.
    Sweep(sweep::Args),
    /// Rank the methods of an experiment (or of every point of a sweep) on the final reward and
    /// the area under the curve, each paired against the best per repetition.
    Compare(compare::Args),
    /// Every figure of the paper (Fig. 3–7) from the embedded configs, and report.md.
    Reproduce(reproduce::Args),
    /// Measure the speed of a stage and print JSON.
    Bench(bench::Args),
    /// Write PNGs of observations (magnified), high-resolution frames and an episode strip.
    Render(render::Args),
    /// Print a shell completion script (bash, zsh, fish, elvish, powershell).
    Completions(completions::Args),
}

/// Parses the command line, runs the command, and turns an error into its message on stderr
/// and its exit code (2: bad input, 1: a failure while running).
pub fn main() -> ExitCode {
    let result = match Cli::parse().command {
        Command::Config(args) => config::run(args),
        Command::Collect(args) => collect::run(args),
        Command::Calibrate(args) => calibrate::run(args),
        Command::Check(args) => check::run(args),
        Command::Convert(args) => convert::run(args),
        Command::Train(args) => train::run(args),
        Command::Encode(args) => encode::run(args),
        Command::Export(args) => export::run(args),
        Command::Loss(args) => loss::run(args),
        Command::Inspect(args) => inspect::run(args),
        Command::Rl(args) => rl::run(args),
        Command::Act(args) => act::run(args),
        Command::Experiment(args) => experiment::run(args),
        Command::Sweep(args) => sweep::run(args),
        Command::Compare(args) => compare::run(args),
        Command::Reproduce(args) => reproduce::run(args),
        Command::Bench(args) => bench::run(args),
        Command::Render(args) => render::run(args),
        Command::Completions(args) => completions::run(args, Cli::command()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code() as u8)
        }
    }
}

/// `--backend`, on every command that runs Burn.
#[derive(clap::Args, Clone, Copy)]
pub struct BackendArg {
    /// Burn backend: ndarray (default), or flex, wgpu, cuda where built with that cargo feature.
    #[arg(id = "backend", long = "backend", value_name = "NAME", default_value_t = Backend::Ndarray)]
    pub name: Backend,
}

impl BackendArg {
    pub fn open(self) -> Result<burn::tensor::Device, Error> {
        Ok(self.name.open()?)
    }
}

/// `--config C`, optional: a config file, whose missing keys keep their defaults; without one,
/// every default (the two-car static scenario of `configs/two-cars-static.toml`).
#[derive(clap::Args)]
pub struct ConfigArg {
    /// Config (TOML); keys it leaves out keep their defaults (default: every default, the
    /// two-car static scenario).
    #[arg(long, value_name = "CONFIG")]
    pub config: Option<PathBuf>,
}

impl ConfigArg {
    /// The config, and the name to give it in messages.
    pub fn load(&self) -> Result<(Config, PathBuf), Error> {
        match &self.config {
            Some(path) => Ok((Config::load(path)?, path.clone())),
            None => Ok((Config::default(), PathBuf::from("<defaults>"))),
        }
    }
}

/// `--encoder CKPT --data D [--backend B]`: a checkpoint applied to a dataset.
#[derive(clap::Args)]
pub struct EncoderOnData {
    /// Checkpoint folder (written by `mtlrp train`).
    #[arg(long)]
    pub encoder: PathBuf,
    /// Dataset (.npz) in the layout of README "Your own data".
    #[arg(long)]
    pub data: PathBuf,
    #[command(flatten)]
    pub backend: BackendArg,
}

impl EncoderOnData {
    /// The checkpoint, loaded on the backend, and the dataset.
    pub fn load(&self) -> Result<(LearnedEncoder, Dataset), Error> {
        Ok((LearnedEncoder::load(&self.encoder, &self.backend.open()?)?, Dataset::read_npz(&self.data)?))
    }
}

/// `--overlay FILE` and `--set KEY=VALUE`…: the dotted keys a command lays over its configs,
/// the overlay's first and each `--set` after it, checked on their own before anything runs.
#[derive(clap::Args)]
pub struct OverlayArgs {
    /// A partial config whose keys replace the config's, every figure's for reproduce (e.g.
    /// configs/overlays/paper-settings.toml: the paper's hyperparameters).
    #[arg(long, value_name = "FILE")]
    overlay: Option<PathBuf>,
    /// Replace one key of the config, after --overlay (repeatable; VALUE in TOML, e.g.
    /// experiment.seed=3, train.final_lr=0.005, env.cue=dynamic).
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = Overrides::parse_set)]
    set: Vec<(String, toml::Value)>,
}

impl OverlayArgs {
    pub fn overrides(&self) -> Result<Overrides, Error> {
        let mut overrides = match &self.overlay {
            Some(path) => Overrides::load_overlay(path)?,
            None => Overrides::default(),
        };
        for (key, value) in &self.set {
            overrides.insert(key.clone(), value.clone());
        }
        overrides.validate("--overlay and --set")?;
        Ok(overrides)
    }
}

/// Command-line flags (`--epochs`, `--method`, …) that replace config keys, validated by the
/// same rules as the file: a value the file may not hold is an error from a flag too. (Dotted
/// keys from a sweep or `reproduce --set` are `mtlrp::config::Overrides`.)
#[derive(Default)]
pub struct FlagOverrides(Vec<&'static str>);

impl FlagOverrides {
    /// `*key = value` where the flag was given.
    pub fn set<T>(&mut self, flag: &'static str, key: &mut T, value: Option<T>) {
        if let Some(value) = value {
            *key = value;
            self.0.push(flag);
        }
    }

    /// Validates `cfg`, loaded from `path` and then overridden (nothing new to check without
    /// overrides).
    pub fn validate(&self, cfg: &Config, path: &Path) -> Result<(), Error> {
        if self.0.is_empty() {
            return Ok(());
        }
        cfg.validate(Path::new(&format!("{} with {}", path.display(), self.0.join(", "))))
    }
}

#[cfg(test)]
mod tests {
    use super::Cli;
    use clap::{CommandFactory, Parser};

    /// Every command and subcommand, with its path ("mtlrp bench train").
    fn commands() -> Vec<(String, clap::Command)> {
        fn walk(prefix: &str, cmd: &clap::Command, out: &mut Vec<(String, clap::Command)>) {
            for sub in cmd.get_subcommands() {
                let path = format!("{prefix} {}", sub.get_name());
                out.push((path.clone(), sub.clone()));
                walk(&path, sub, out);
            }
        }
        let mut out = Vec::new();
        walk("mtlrp", &Cli::command(), &mut out);
        out
    }

    #[test]
    fn every_option_has_help_text() {
        let missing: Vec<String> = commands()
            .iter()
            .flat_map(|(path, cmd)| {
                cmd.get_arguments()
                    .filter(|a| a.get_help().is_none() && !["help", "version"].contains(&a.get_id().as_str()))
                    .map(move |a| format!("{path} --{}", a.get_id()))
            })
            .collect();
        assert!(missing.is_empty(), "options without help: {missing:?}");
    }

    /// Each command that runs something shows an example of itself in `--help`.
    #[test]
    fn every_command_shows_an_example() {
        let missing: Vec<String> = commands()
            .iter()
            .filter(|(_, cmd)| !cmd.has_subcommands())
            .filter(|(path, cmd)| {
                let after = cmd.get_after_help().map(|h| h.to_string()).unwrap_or_default();
                !(after.contains("Example") && after.contains(path.as_str()))
            })
            .map(|(path, _)| path.clone())
            .collect();
        assert!(missing.is_empty(), "commands without an example: {missing:?}");
    }

    /// The commands of the code blocks of README.md and docs/cluster.md and of every `--help` example, each parsed by
    /// the command line as written, so that neither can name a command or option that is not
    /// there. (What they do is run by the tests of each command.)
    #[test]
    fn every_command_in_the_readme_and_the_examples_parses() {
        let docs = [include_str!("../../README.md"), include_str!("../../docs/cluster.md")];
        let readme = docs.iter().flat_map(|d| d.lines()).filter_map(|l| l.strip_prefix("    "));
        let help: Vec<String> = commands()
            .iter()
            .filter_map(|(_, cmd)| cmd.get_after_help().map(|h| h.to_string()))
            .flat_map(|h| h.lines().map(str::to_string).collect::<Vec<_>>())
            .collect();
        let lines = readme.map(str::to_string).chain(help);
        let command_lines: Vec<String> = lines
            .map(|l| l.trim().replace("cargo run --release -- ", "mtlrp "))
            .filter(|l| l.starts_with("mtlrp "))
            .collect();
        assert!(command_lines.len() >= 30, "found only {} commands", command_lines.len());
        let mut failures = Vec::new();
        for line in &command_lines {
            let without_comment = line.split(" #").next().unwrap_or_default();
            for command in without_comment.split("&&") {
                let command = command.split(" > ").next().unwrap_or_default().replace("${SLURM_ARRAY_TASK_ID}", "0");
                if let Err(e) = Cli::try_parse_from(command.split_whitespace()) {
                    failures.push(format!("{command}: {}", e.kind()));
                }
            }
        }
        assert!(failures.is_empty(), "{failures:#?}");
    }
}
