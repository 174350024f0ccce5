//! `mtlrp sweep`: a grid of config overrides (a sweep file), or the merge of its finished points.

use std::path::PathBuf;

use super::{say, BackendArg};
use mtlrp::experiment::sweep::{merge_sweep, run_sweep, unfinished_points, Shard, Sweep};
use mtlrp::Error;

#[derive(clap::Args)]
#[command(
    after_help = "Examples:\n  mtlrp sweep --config configs/sweeps/gates.toml --out sweep\n  mtlrp sweep --merge sweep --partial"
)]
pub struct Args {
    /// Sweep file (TOML: base, [set], [grid]); not needed with --merge.
    #[arg(long, required_unless_present = "merge")]
    config: Option<PathBuf>,
    /// Output folder of the sweep.
    #[arg(long, required_unless_present = "merge")]
    out: Option<PathBuf>,
    /// Run only the points whose index ≡ K mod N (for cluster job arrays).
    #[arg(long, value_name = "K/N")]
    shard: Option<Shard>,
    /// Gather the points of the sweep in DIR into sweep.csv and a PNG per key (all of them must
    /// have finished, unless --partial).
    #[arg(long, value_name = "DIR", conflicts_with_all = ["config", "out", "shard", "backend"])]
    merge: Option<PathBuf>,
    /// With --merge: merge the finished points even if others have not finished.
    #[arg(long, requires = "merge")]
    partial: bool,
    #[command(flatten)]
    backend: BackendArg,
}

pub fn run(args: Args) -> Result<(), Error> {
    if let Some(dir) = args.merge {
        let missing = unfinished_points(&dir)?;
        let (written, points) = merge_sweep(&dir, args.partial)?;
        say!("merged {points} finished points");
        if !missing.is_empty() {
            say!("left out {} unfinished point(s): {}", missing.len(), missing.join(", "));
        }
        written.iter().for_each(|p| say!("wrote {}", p.display()));
        return Ok(());
    }
    let (config, out) = (args.config.expect("clap requires --config"), args.out.expect("clap requires --out"));
    let sweep = Sweep::load(&config)?;
    let mine = run_sweep(&sweep, &out, args.shard, args.backend.name)?;
    let unfinished = unfinished_points(&out)?.len();
    let total = sweep.points.len();
    say!(
        "this shard's {} point(s) finished; the sweep in {} has {} of {total} finished",
        mine.len(),
        out.display(),
        total - unfinished
    );
    Ok(())
}
