//! `mtlrp reproduce`: every figure of the paper and `report.md`; split over machines with
//! `--shard K/N`, then `--merge DIR`.

use std::path::PathBuf;

use super::{say, BackendArg, OverlayArgs};
use mtlrp::experiment::reproduce::{merge_reproduction, reproduce, reproduce_shard, Protocol, Scale};
use mtlrp::experiment::shard::Shard;
use mtlrp::Error;

#[derive(clap::Args)]
#[command(
    after_help = "Examples:\n  mtlrp reproduce --quick                  # artifacts/reproduce-quick, about 30 s\n  mtlrp reproduce --threads 2 --out artifacts/reproduce\n  mtlrp reproduce --set experiment.seed=3 --out artifacts/seed-3   # another experiment seed\n  mtlrp reproduce --overlay configs/overlays/paper-settings.toml --out artifacts/paper\n  mtlrp reproduce --shard 2/4 --out shared/run && mtlrp reproduce --merge shared/run"
)]
pub struct Args {
    /// 2 repetitions of 10 episodes per task instead of the paper's 10 of 40, and a small
    /// training budget: a smoke test of every figure (under a minute).
    #[arg(long)]
    quick: bool,
    /// Output folder (default: artifacts/reproduce, or artifacts/reproduce-quick).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads (default: all cores), at most 1 024 as in a config's experiment.threads.
    #[arg(long, value_parser = clap::value_parser!(u64).range(0..=1024))]
    threads: Option<u64>,
    /// Run only shard K of N of the jobs of every figure, for cluster job arrays; every shard
    /// writes into the same --out, and `--merge` gathers them.
    #[arg(long, value_name = "K/N")]
    shard: Option<Shard>,
    /// Gather the shards in DIR into every figure, the results and report.md (all jobs must
    /// have finished, unless --partial).
    #[arg(long, value_name = "DIR", conflicts_with_all = ["quick", "out", "shard", "threads", "backend", "overlay", "set"])]
    merge: Option<PathBuf>,
    #[command(flatten)]
    keys: OverlayArgs,
    /// With --merge: gather the stages finished so far, even if some jobs have not finished.
    #[arg(long, requires = "merge")]
    partial: bool,
    #[command(flatten)]
    backend: BackendArg,
}

pub fn run(args: Args) -> Result<(), Error> {
    if let Some(dir) = &args.merge {
        let done = merge_reproduction(dir, args.partial)?;
        say!("wrote {}: {}", done.report.display(), done.verdicts);
        return Ok(());
    }
    let (scale, default) =
        if args.quick { (Scale::Quick, "artifacts/reproduce-quick") } else { (Scale::Full, "artifacts/reproduce") };
    let mut protocol = Protocol::at(scale);
    protocol.overrides = args.keys.overrides()?;
    let out = args.out.unwrap_or_else(|| PathBuf::from(default));
    let threads = args.threads.map(|t| t as usize);
    match args.shard {
        Some(shard) => {
            let jobs = reproduce_shard(&protocol, &out, threads, args.backend.name, shard)?;
            say!("shard {shard}: its {jobs} job(s) finished in {}; merge with --merge", out.display());
        }
        None => {
            let done = reproduce(&protocol, &out, threads, args.backend.name)?;
            say!("wrote {}: {}", done.report.display(), done.verdicts);
        }
    }
    Ok(())
}
