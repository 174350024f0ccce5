//! `mtlrp inspect`: Fig. 4, Fig. 6 and `gates.json` of a checkpoint on a dataset.

use std::path::PathBuf;

use super::{say, EncoderOnData};
use mtlrp::representation::inspect::inspect;
use mtlrp::Error;

#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    input: EncoderOnData,
    #[arg(long)]
    out: PathBuf,
}

pub fn run(args: Args) -> Result<(), Error> {
    let (encoder, dataset) = args.input.load()?;
    dataset.require_ground_truth(&args.input.data, "inspect (it compares χ with the true tasks)")?;
    for path in inspect(&encoder, &dataset, &args.out)? {
        say!("wrote {}", path.display());
    }
    Ok(())
}
