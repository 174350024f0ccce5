//! `mtlrp collect`: random-policy data, rounds of one episode per task.

use std::path::PathBuf;

use super::{say, ConfigArg, FlagOverrides};
use mtlrp::sim::collect::collect;
use mtlrp::sim::policy::RandomPolicy;
use mtlrp::Error;

#[derive(clap::Args)]
#[command(
    after_help = "Examples:\n  mtlrp collect --episodes-per-task 40 --out data            # data/dataset.npz, 8 000 rows\n  mtlrp collect --config configs/two-cars-dynamic.toml --seed 2 --out dyn-data"
)]
pub struct Args {
    #[command(flatten)]
    config: ConfigArg,
    /// Episodes per task (default: the config's collect.episodes_per_task).
    #[arg(long)]
    episodes_per_task: Option<usize>,
    /// Seeds the episodes' starts and the random policy.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
}

pub fn run(args: Args) -> Result<(), Error> {
    let (mut cfg, source) = args.config.load()?;
    let mut overrides = FlagOverrides::default();
    overrides.set("--episodes-per-task", &mut cfg.collect.episodes_per_task, args.episodes_per_task);
    overrides.validate(&cfg, &source)?;
    let episodes = cfg.collect.episodes_per_task;
    let bar = mtlrp::progress::bar((episodes * cfg.env.n_cars) as u64, "collecting", "episodes");
    let policy = RandomPolicy { n_actions: cfg.env.velocities.len() };
    let (dataset, report) = collect(&cfg.env, policy, cfg.collect.epsilon, episodes, args.seed, |_| bar.inc(1));
    bar.finish_and_clear();
    let path = args.out.join("dataset.npz");
    dataset.write_npz(&path)?;
    let s = &report.summary;
    say!("wrote {} ({} rows, {} tasks)", path.display(), report.rows, report.tasks);
    say!(
        "episodes {}  mean reward {:.2} ± {:.2} (s.e.)  crash rate {:.4} per step  time {:.2} s",
        s.episodes,
        s.mean_reward,
        s.sem_reward,
        s.crash_rate,
        report.seconds
    );
    Ok(())
}
