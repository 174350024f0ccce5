//! `mtlrp inspect`: Fig. 4, Fig. 6 and `gates.json` of a checkpoint on a dataset.

use std::path::PathBuf;

use super::{say, EncoderOnData};
use mtlrp::representation::inspect::inspect;
use mtlrp::Error;

#[derive(clap::Args)]
#[command(after_help = "Examples:\n  mtlrp inspect --encoder ckpt --data data/dataset.npz --out inspect")]
pub struct Args {
    #[command(flatten)]
    input: EncoderOnData,
    /// Folder for fig4-states.png, fig6-weights.png (where φ is linear) and gates.json.
    #[arg(long)]
    out: PathBuf,
}

pub fn run(args: Args) -> Result<(), Error> {
    let (encoder, dataset) = args.input.load()?;
    dataset.require_tasks(&args.input.data, "inspect (it compares χ with the true tasks)")?;
    let inspection = inspect(&encoder, &dataset, &args.out)?;
    for line in inspection.report.summary() {
        say!("{line}");
    }
    for path in inspection.written {
        say!("wrote {}", path.display());
    }
    Ok(())
}
