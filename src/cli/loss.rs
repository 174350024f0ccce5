//! `mtlrp loss`: every loss term of a checkpoint on a dataset, as JSON, in the shuffled
//! minibatches of the training's final loss.

use super::{say, EncoderOnData};
use mtlrp::representation::loss_report::evaluate_loss;
use mtlrp::Error;

#[derive(clap::Args)]
#[command(after_help = "Examples:\n  mtlrp loss --encoder ckpt --data data/dataset.npz")]
pub struct Args {
    #[command(flatten)]
    input: EncoderOnData,
}

pub fn run(args: Args) -> Result<(), Error> {
    let (encoder, dataset) = args.input.load()?;
    dataset.require_pairs(&args.input.data)?;
    let seed = encoder.checkpoint.meta.seed;
    let report = evaluate_loss(encoder.encoder(), &dataset, &args.input.data, &encoder.checkpoint.config, seed)?;
    say!("{}", serde_json::to_string_pretty(&report).expect("serialises"));
    Ok(())
}
