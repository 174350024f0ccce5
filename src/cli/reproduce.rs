//! `mtlrp reproduce`: every figure of the paper and `report.md`.

use std::path::PathBuf;

use super::{say, BackendArg};
use mtlrp::experiment::reproduce::{reproduce, Scale};
use mtlrp::Error;

#[derive(clap::Args)]
pub struct Args {
    /// 2 repetitions of 10 episodes per task instead of the paper's 10 of 40, and a small
    /// training budget: a smoke test of every figure (under a minute).
    #[arg(long)]
    quick: bool,
    /// Output folder (default: artifacts/reproduce, or artifacts/reproduce-quick).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    #[command(flatten)]
    backend: BackendArg,
}

pub fn run(args: Args) -> Result<(), Error> {
    let (scale, default) =
        if args.quick { (Scale::Quick, "artifacts/reproduce-quick") } else { (Scale::Full, "artifacts/reproduce") };
    let out = args.out.unwrap_or_else(|| PathBuf::from(default));
    let report = reproduce(scale, &out, args.threads, args.backend.name)?;
    say!("wrote {}", report.display());
    Ok(())
}
