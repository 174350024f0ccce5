//! `mtlrp encode`: the states and gates of a dataset under a checkpoint, as `.npz`.

use std::path::PathBuf;

use super::{say, EncoderOnData};
use mtlrp::representation::states::write_states;
use mtlrp::representation::EncoderInput;
use mtlrp::Error;

#[derive(clap::Args)]
#[command(after_help = "Examples:\n  mtlrp encode --encoder ckpt --data data/dataset.npz --out states.npz")]
pub struct Args {
    #[command(flatten)]
    input: EncoderOnData,
    /// Output .npz.
    #[arg(long)]
    out: PathBuf,
}

pub fn run(args: Args) -> Result<(), Error> {
    let (encoder, dataset) = args.input.load()?;
    let (states, gates) = encoder.states_and_gates(EncoderInput::of_dataset(&dataset))?;
    write_states(&args.out, &states, &gates)?;
    say!("wrote {} (states {:?}, gates {:?})", args.out.display(), states.dim(), gates.dim());
    Ok(())
}
