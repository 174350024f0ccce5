//! `mtlrp encode`: the states and gates of a dataset under a checkpoint, as `.npz`.

use std::path::PathBuf;

use super::{say, BackendArg};
use mtlrp::dataset::Dataset;
use mtlrp::representation::learned::LearnedEncoder;
use mtlrp::representation::states::write_states;
use mtlrp::representation::EncoderInput;
use mtlrp::Error;

#[derive(clap::Args)]
pub struct Args {
    #[arg(long)]
    encoder: PathBuf,
    #[arg(long)]
    data: PathBuf,
    /// Output .npz.
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    backend: BackendArg,
}

pub fn run(args: Args) -> Result<(), Error> {
    let encoder = LearnedEncoder::load(&args.encoder, &args.backend.open()?)?;
    let dataset = Dataset::read_npz(&args.data)?;
    let (states, gates) = encoder.states_and_gates(EncoderInput::of_dataset(&dataset))?;
    write_states(&args.out, &states, &gates)?;
    say!("wrote {} (states {:?}, gates {:?})", args.out.display(), states.dim(), gates.dim());
    Ok(())
}
