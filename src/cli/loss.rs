//! `mtlrp loss`: every loss term of a checkpoint on a dataset, as JSON.

use std::path::PathBuf;

use super::{say, BackendArg};
use mtlrp::dataset::Dataset;
use mtlrp::representation::learned::LearnedEncoder;
use mtlrp::representation::loss_report::evaluate_loss;
use mtlrp::Error;

#[derive(clap::Args)]
pub struct Args {
    #[arg(long)]
    encoder: PathBuf,
    #[arg(long)]
    data: PathBuf,
    #[command(flatten)]
    backend: BackendArg,
}

pub fn run(args: Args) -> Result<(), Error> {
    let encoder = LearnedEncoder::load(&args.encoder, &args.backend.open()?)?;
    let dataset = Dataset::read_npz(&args.data)?;
    let report = evaluate_loss(encoder.encoder(), &dataset, &args.data, &encoder.checkpoint.config)?;
    say!("{}", serde_json::to_string_pretty(&report).expect("serialises"));
    Ok(())
}
