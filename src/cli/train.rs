//! `mtlrp train`: an MT-LRP or LRP encoder from a dataset, into a checkpoint folder.

use std::path::PathBuf;

use super::{say, BackendArg, ConfigArg, Overrides};
use mtlrp::config::EncoderKind;
use mtlrp::dataset::Dataset;
use mtlrp::progress::EpochBar;
use mtlrp::representation::checkpoint;
use mtlrp::representation::training::{meta_for, save_trained, train_encoder};
use mtlrp::Error;

#[derive(clap::Args)]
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
    /// Epochs (default: the config's train.epochs).
    #[arg(long)]
    epochs: Option<usize>,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Replace the checkpoint already in --out (a folder with other files is never replaced).
    #[arg(long)]
    force: bool,
    #[command(flatten)]
    backend: BackendArg,
}

pub fn run(args: Args) -> Result<(), Error> {
    let (mut cfg, source) = args.config.load()?;
    let mut overrides = Overrides::default();
    overrides.set("--epochs", &mut cfg.train.epochs, args.epochs);
    overrides.set("--method", &mut cfg.model.method, args.method);
    overrides.validate(&cfg, &source)?;
    let kind = cfg.model.method;
    checkpoint::check_output(&args.out, args.force)?;
    let dataset = Dataset::read_npz(&args.data)?;
    let mut bar = EpochBar::new();
    let trained = train_encoder(&cfg, kind, &dataset, args.seed, &args.backend.open()?, &mut bar)?;
    bar.0.finish_and_clear();
    let meta = meta_for(&trained, kind, &dataset, args.seed);
    save_trained(&args.out, &trained, &meta, &cfg)?;
    let last = trained.best.history.last().expect("at least one epoch");
    let seconds: f64 = trained.best.history.iter().map(|r| r.seconds).sum();
    say!(
        "wrote {} ({} epochs, {} steps in {seconds:.2} s; final training loss {:.4})",
        args.out.display(),
        last.epoch,
        meta.steps,
        meta.final_loss
    );
    if meta.restart_final_losses.len() > 1 {
        let losses: Vec<String> = meta.restart_final_losses.iter().map(|l| format!("{l:.4}")).collect();
        say!("restarts' final losses {}; kept restart {}", losses.join(", "), meta.restart);
    }
    if let Some(v) = &last.validation {
        say!("validation loss {:.4}", v.total);
    }
    Ok(())
}
