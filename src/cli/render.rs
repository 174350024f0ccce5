//! `mtlrp render`: PNGs of what the agent sees.

use std::path::PathBuf;

use super::{say, ConfigArg};
use mtlrp::sim::frames::render_frames;
use mtlrp::Error;

#[derive(clap::Args)]
#[command(
    after_help = "Examples:\n  mtlrp render --out frames\n  mtlrp render --config configs/three-cars-static.toml --seed 3 --out frames-3"
)]
pub struct Args {
    #[command(flatten)]
    config: ConfigArg,
    /// Seeds the episodes' starts and the random driver.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Folder for frames.png, frames-high.png and strip.png.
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
