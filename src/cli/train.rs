//! `mtlrp train`: an MT-LRP or LRP encoder from a dataset, into a checkpoint folder.

use std::path::PathBuf;

use super::{say, BackendArg, ConfigArg, FlagOverrides};
use mtlrp::config::EncoderKind;
use mtlrp::dataset::check::DataCheck;
use mtlrp::dataset::Dataset;
use mtlrp::progress::count;
use mtlrp::representation::checkpoint;
use mtlrp::representation::resumable::{train_into, Outcome, STOP};
use mtlrp::representation::spread::StateSpread;
use mtlrp::representation::training::{meta_for, EncoderTraining};
use mtlrp::Error;
use mtlrp_model::{LossValues, Split, TERM_NAMES};

#[derive(clap::Args)]
#[command(
    after_help = "Examples:\n  mtlrp train --data data/dataset.npz --out ckpt\n  mtlrp train --config my.toml --data my.npz --out my-ckpt --method lrp --seed 2\n  mtlrp train --data data/dataset.npz --out ckpt --resume     # after Ctrl-C"
)]
pub struct Args {
    #[command(flatten)]
    config: ConfigArg,
    /// Dataset (.npz) to learn from.
    #[arg(long)]
    data: PathBuf,
    /// Checkpoint folder to write (encoder.bpk, config.json, meta.json, train_log.csv, loss.png).
    #[arg(long)]
    out: PathBuf,
    /// Encoder to train (default: the config's model.method).
    #[arg(long, value_enum)]
    method: Option<EncoderKind>,
    /// Epochs, at least (default: the config's train.epochs): train.min_steps raises them on
    /// small datasets, and `--json` reports the epochs run.
    #[arg(long)]
    epochs: Option<usize>,
    /// Seeds the validation split, the minibatches and the initial weights.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Replace the checkpoint (or stopped training) already in --out; a folder with other
    /// files is never replaced.
    #[arg(long, conflicts_with = "resume")]
    force: bool,
    /// Continue the training stopped in --out (Ctrl-C, or a kill after the first epochs), to the
    /// result an uninterrupted one gives; with a finished one there, do nothing; with nothing
    /// there, start. The config, data, method and seed must be those it was started with.
    #[arg(long)]
    resume: bool,
    /// Print the checkpoint's meta.json (epochs, steps, losses, the kept restart) as JSON
    /// instead of a summary.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    backend: BackendArg,
}

pub fn run(args: Args) -> Result<(), Error> {
    let (mut cfg, source) = args.config.load()?;
    let mut overrides = FlagOverrides::default();
    overrides.set("--epochs", &mut cfg.train.epochs, args.epochs);
    overrides.set("--method", &mut cfg.model.method, args.method);
    overrides.validate(&cfg, &source)?;
    let kind = cfg.model.method;
    if !args.resume {
        checkpoint::check_output(&args.out, args.force)?; // before reading data: fail fast
    }
    let dataset = Dataset::read_npz(&args.data)?;
    dataset.require_pairs(&args.data)?;
    let check = DataCheck::of(&dataset);
    eprintln!("{}: {check}", args.data.display());
    check.warnings().iter().for_each(|w| eprintln!("warning: {w}"));
    let device = args.backend.open()?;
    stop_on_ctrl_c();
    let input = EncoderTraining { cfg: &cfg, data: &dataset, seed: args.seed, warm: None };
    let trained = match train_into(input, kind, &device, &args.out, args.resume, args.force)? {
        Outcome::Trained(trained) => *trained,
        Outcome::AlreadyFinished => {
            say!("{} holds this training finished already: nothing to resume", args.out.display());
            return Ok(());
        }
    };
    let meta = meta_for(&trained, kind, &dataset, args.seed);
    let spread = StateSpread::of(&trained.best.encoder, dataset.observations.view());
    spread.warnings().iter().for_each(|w| eprintln!("warning: {w}"));
    if args.json {
        // What was written, checksum included.
        let path = args.out.join("meta.json");
        say!("{}", std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?.trim_end());
        return Ok(());
    }
    let last = trained.best.history.last().expect("at least one epoch");
    let seconds: f64 = trained.best.history.iter().map(|r| r.seconds).sum();
    say!(
        "wrote {} ({}, {} in {seconds:.2} s; final training loss {:.4})",
        args.out.display(),
        count(last.epoch, "epoch"),
        count(meta.steps, "Adam step"),
        meta.final_loss
    );
    if meta.restart_final_losses.len() > 1 {
        let losses: Vec<String> =
            meta.restart_final_losses.iter().map(|l| l.map_or("non-finite".into(), |l| format!("{l:.4}"))).collect();
        say!("restarts' final losses {}; kept restart {}", losses.join(", "), meta.restart);
    }
    if let Some(v) = &last.validation {
        let episodes = dataset.n_episodes();
        let held_out = Split::held_out_episodes(episodes, cfg.train.validation_fraction);
        say!("{}", validation_lines(v, &last.train, held_out, episodes));
    }
    say!("{spread}");
    Ok(())
}

/// The validation loss beside the training loss, term by term, and why the two differ.
fn validation_lines(validation: &LossValues, train: &LossValues, held_out: usize, episodes: usize) -> String {
    let terms: Vec<String> = TERM_NAMES
        .iter()
        .zip(validation.as_array().iter().zip(train.as_array()))
        .map(|(name, (v, t))| format!("{name} {v:.4} / {t:.4}"))
        .collect();
    let one = if held_out == 1 {
        "; task separation compares rows of different episodes, so on one held-out episode it is 0"
    } else {
        ""
    };
    format!(
        "validation loss {:.4} on {held_out} of {episodes} episodes held out (train.validation_fraction); \
         per term, validation / training: {}\n  the validation loss is taken after the last epoch, the \
         training loss is the mean during it, and the pair terms see only pairs within the held-out \
         episodes{one}",
        validation.total,
        terms.join(", ")
    )
}

/// Ctrl-C once: stop after the current Adam step, keeping the last finished epoch. Twice: quit
/// at once (what the last write left stays; a write in progress is never half-visible).
fn stop_on_ctrl_c() {
    let handler = || {
        if STOP.swap(true, std::sync::atomic::Ordering::Relaxed) {
            std::process::exit(130);
        }
        eprintln!("\nstopping after the current step (Ctrl-C again quits at once)");
    };
    if let Err(e) = ctrlc::set_handler(handler) {
        eprintln!("note: Ctrl-C will not stop training cleanly: {e}");
    }
}
