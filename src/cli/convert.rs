//! `mtlrp convert`: other tools' datasets into mtlrp's `.npz`.

use std::path::PathBuf;

use super::say;
use mtlrp::dataset::check::DataCheck;
use mtlrp::dataset::srl_zoo;
use mtlrp::progress::count;
use mtlrp::Error;

#[derive(clap::Args)]
#[command(after_help = "Examples:\n  \
    mtlrp convert --srl-zoo data/mobile_robot --out mobile_robot.npz\n  \
    mtlrp convert --srl-zoo data/kuka_button --srl-zoo data/mobile_robot --out two-tasks.npz")]
pub struct Args {
    /// An srl-zoo (S-RL Toolbox) dataset folder: preprocessed_data.npz, ground_truth.npz and
    /// the record_NNN/ frames. Given several times, folder i becomes task i.
    #[arg(long = "srl-zoo", value_name = "DIR", required = true)]
    srl_zoo: Vec<PathBuf>,
    /// The frames' side after area averaging (the simulator's is 16). At most 512, whose
    /// 512 × 512 × 3 inputs are within what an encoder takes.
    #[arg(long, default_value_t = 16, value_parser = clap::value_parser!(u16).range(1..=512))]
    size: u16,
    /// Where to write the dataset (.npz).
    #[arg(long)]
    out: PathBuf,
}

pub fn run(args: Args) -> Result<(), Error> {
    let dataset = srl_zoo::read_tasks(&args.srl_zoo, usize::from(args.size))?;
    dataset.write_npz(&args.out)?;
    let width =
        dataset.positions().map_or("no true states".into(), |p| format!("true states of {} columns", p.ncols()));
    say!(
        "wrote {}: {} in {} of {} task(s), {}",
        args.out.display(),
        count(dataset.len(), "row"),
        count(dataset.n_episodes(), "episode"),
        args.srl_zoo.len(),
        width
    );
    say!("{}: {}", args.out.display(), DataCheck::of(&dataset));
    Ok(())
}
