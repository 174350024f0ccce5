//! `mtlrp compare`: the methods of an experiment (or of every point of a sweep) ranked on the
//! final reward and the area under the curve, paired against the best.

use std::path::PathBuf;

use super::say;
use mtlrp::experiment::compare::compare_folder;
use mtlrp::io::write_text;
use mtlrp::Error;

#[derive(clap::Args)]
#[command(
    after_help = "Examples:\n  mtlrp compare artifacts/full/fig3-static\n  mtlrp compare artifacts/sweep-state-dims --out docs/results/state-dims.md"
)]
pub struct Args {
    /// An experiment's output folder, or a sweep's (every point is compared on its own).
    dir: PathBuf,
    /// Also write the tables to this markdown file.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Compare the stages finished so far, even if some jobs have not finished.
    #[arg(long)]
    partial: bool,
}

pub fn run(args: Args) -> Result<(), Error> {
    let text = compare_folder(&args.dir, args.partial)?;
    print!("{text}");
    if let Some(path) = &args.out {
        write_text(path, &text)?;
        say!("wrote {}", path.display());
    }
    Ok(())
}
