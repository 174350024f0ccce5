//! `mtlrp check`: what the robotic priors will see in a dataset, and what they lack.

use std::path::PathBuf;

use super::say;
use mtlrp::dataset::check::DataCheck;
use mtlrp::dataset::Dataset;
use mtlrp::Error;

#[derive(clap::Args)]
#[command(after_help = "Examples:\n  mtlrp check --data my.npz")]
pub struct Args {
    /// Dataset (.npz) to check.
    #[arg(long)]
    data: PathBuf,
}

pub fn run(args: Args) -> Result<(), Error> {
    let dataset = Dataset::read_npz(&args.data)?;
    let check = DataCheck::of(&dataset);
    say!("{}: {check}", args.data.display());
    let warnings = check.warnings();
    for w in &warnings {
        say!("warning: {w}");
    }
    if warnings.is_empty() {
        say!("every prior has pairs to learn from");
    }
    Ok(())
}
