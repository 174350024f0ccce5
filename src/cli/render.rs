//! `mtlrp render`: PNGs of what the agent sees.

use std::path::PathBuf;

use super::{say, ConfigArg};
use mtlrp::sim::frames::render_frames;
use mtlrp::Error;

#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    config: ConfigArg,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    #[arg(long)]
    out: PathBuf,
}

pub fn run(args: Args) -> Result<(), Error> {
    let (cfg, _) = args.config.load()?;
    for path in render_frames(&cfg.env, args.seed, &args.out)? {
        say!("wrote {}", path.display());
    }
    Ok(())
}
