//! `mtlrp inspect`: Fig. 4, Fig. 6 and `gates.json` of a checkpoint on a dataset.

use std::path::PathBuf;

use super::{say, BackendArg};
use mtlrp::dataset::Dataset;
use mtlrp::representation::inspect::inspect;
use mtlrp::representation::learned::LearnedEncoder;
use mtlrp::Error;

#[derive(clap::Args)]
pub struct Args {
    #[arg(long)]
    encoder: PathBuf,
    #[arg(long)]
    data: PathBuf,
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    backend: BackendArg,
}

pub fn run(args: Args) -> Result<(), Error> {
    let encoder = LearnedEncoder::load(&args.encoder, &args.backend.open()?)?;
    let dataset = Dataset::read_npz(&args.data)?;
    dataset.require_ground_truth(&args.data, "inspect (it compares χ with the true tasks)")?;
    for path in inspect(&encoder, &dataset, &args.out)? {
        say!("wrote {}", path.display());
    }
    Ok(())
}
