//! `mtlrp export`: a checkpoint's encoder as safetensors, for PyTorch and numpy users.

use std::path::PathBuf;

use super::say;
use mtlrp::representation::checkpoint;
use mtlrp::Error;

#[derive(clap::Args)]
#[command(
    after_help = "Examples:\n  mtlrp export --encoder ckpt                 # ckpt/encoder.safetensors\n  mtlrp export --encoder ckpt --out encoder.safetensors"
)]
pub struct Args {
    /// Checkpoint folder (written by `mtlrp train`).
    #[arg(long)]
    encoder: PathBuf,
    /// Output file (default: CKPT/encoder.safetensors).
    #[arg(long)]
    out: Option<PathBuf>,
}

pub fn run(args: Args) -> Result<(), Error> {
    let out = args.out.unwrap_or_else(|| args.encoder.join("encoder.safetensors"));
    let checkpoint = checkpoint::load(&args.encoder, &mtlrp_model::ndarray_device())?;
    checkpoint::export_safetensors(&checkpoint, &out)?;
    say!("wrote {}", out.display());
    Ok(())
}
