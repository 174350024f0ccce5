//! `mtlrp act`: a saved agent's greedy actions, Q-values and detected tasks on recorded data.

use std::path::PathBuf;

use super::{say, BackendArg};
use mtlrp::dataset::Dataset;
use mtlrp::representation::EncoderInput;
use mtlrp::rl::act::{decide, write_decisions};
use mtlrp::rl::saved::load_agent;
use mtlrp::Error;

#[derive(clap::Args)]
#[command(after_help = "Example:\n  mtlrp rl --data own.npz --encoder own-ckpt --no-eval --actions 5 --out own-rl\n  \
                        mtlrp act --agent own-rl/agent.json --data own.npz --out own-actions.npz")]
pub struct Args {
    /// An agent.json (written by `mtlrp rl` or `experiment`); a checkpoint it names is found
    /// relative to its folder.
    #[arg(long)]
    agent: PathBuf,
    /// Observations (.npz with `observations`; `positions` for a true-position agent).
    #[arg(long)]
    data: PathBuf,
    /// Output .npz: `actions` [n] (−1 where the detected task has no policy), `q_values`
    /// [n, actions], `gates` [n], `states` [n, M].
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    backend: BackendArg,
}

pub fn run(args: Args) -> Result<(), Error> {
    let agent = load_agent(&args.agent)?;
    let base = args.agent.parent().unwrap_or(std::path::Path::new("."));
    let encoder = agent.encoder.build(base, &args.backend.open()?)?;
    let data = Dataset::read_npz(&args.data)?;
    let decisions = decide(&agent, encoder.as_ref(), EncoderInput::of_dataset(&data))?;
    write_decisions(&args.out, &decisions)?;
    let without = decisions.actions.iter().filter(|&&a| a < 0).count();
    say!(
        "{}: {} observations, {} without a policy for their detected task; wrote {}",
        agent.method,
        decisions.actions.len(),
        without,
        args.out.display()
    );
    Ok(())
}
