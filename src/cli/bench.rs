//! `mtlrp bench train` and `mtlrp bench rl`: the speed of a stage, as JSON.

use clap::Subcommand;
use std::path::PathBuf;

use super::say;
use mtlrp::config::Config;
use mtlrp::representation::bench::{bench_population, bench_train, compare_backends};
use mtlrp::rl::bench::bench_rl;
use mtlrp::Error;
use mtlrp_model::Backend;

#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    what: What,
}

#[derive(Subcommand)]
enum What {
    /// Seconds per MT-LRP training epoch (8 000 transitions, B = 100, T = 5, M = 2, N = 768).
    #[command(after_help = "Examples:\n  mtlrp bench train --backend all --epochs 6\n  \
                            mtlrp bench train --population 8 --shared")]
    Train {
        /// Real data instead of synthetic.
        #[arg(long)]
        data: Option<PathBuf>,
        /// Epochs to time; the first is a warm-up and is not counted.
        #[arg(long, default_value_t = 11, value_parser = clap::value_parser!(u64).range(2..))]
        epochs: u64,
        /// A built backend, or `all` to compare every built backend.
        #[arg(long, value_name = "NAME|all", default_value = "ndarray")]
        backend: BenchBackends,
        /// Train R encoders as one population (synthetic data, each its own unless --shared)
        /// and compare with R = 1.
        #[arg(long, value_name = "R", value_parser = clap::value_parser!(u64).range(1..=256))]
        population: Option<u64>,
        /// With --population: one batch for every member, as restarts share theirs.
        #[arg(long, requires = "population")]
        shared: bool,
        /// With --population: synthetic episodes of 100 steps per member (80: 8 000 transitions).
        #[arg(long, requires = "population", default_value_t = 80, value_parser = clap::value_parser!(u64).range(2..=10_000))]
        episodes: u64,
    },
    /// Seconds to learn a policy from 8 000 random transitions for M = 2, 20 and 768.
    #[command(after_help = "Example:\n  mtlrp bench rl --repeats 3")]
    Rl {
        /// Scenario and [rl] settings (default: the built-in two-car static scenario).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Repetitions per size (the median is reported).
        #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u64).range(1..))]
        repeats: u64,
    },
}

pub fn run(args: Args) -> Result<(), Error> {
    let json = match args.what {
        What::Train { data, epochs, backend, population, shared, episodes } => {
            let epochs = epochs as usize;
            if let Some(members) = population {
                let BenchBackends::One(backend) = backend else {
                    return Err(Error::Argument {
                        arg: "--backend".into(),
                        message: "--population times one backend, not `all`".into(),
                    });
                };
                if data.is_some() {
                    return Err(Error::Argument {
                        arg: "--data".into(),
                        message: "--population times synthetic data; leave out --data".into(),
                    });
                }
                let bench = bench_population(members as usize, shared, epochs, episodes as usize, backend)?;
                say!("{}", serde_json::to_string_pretty(&bench).expect("bench results serialise"));
                return Ok(());
            }
            match backend {
                BenchBackends::One(b) => serde_json::to_string_pretty(&bench_train(data.as_deref(), epochs, b)?),
                BenchBackends::All => serde_json::to_string_pretty(&compare_backends(data.as_deref(), epochs)?),
            }
        }
        What::Rl { config, repeats } => {
            let cfg = match config {
                Some(path) => Config::load(&path)?,
                None => Config::default(),
            };
            serde_json::to_string_pretty(&bench_rl(&cfg, repeats as usize))
        }
    };
    say!("{}", json.expect("bench results serialise"));
    Ok(())
}

/// `--backend` of `mtlrp bench train`: one backend, or every built one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum BenchBackends {
    One(Backend),
    All,
}

impl std::str::FromStr for BenchBackends {
    type Err = String;

    fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
        if s == "all" {
            Ok(BenchBackends::All)
        } else {
            s.parse().map(BenchBackends::One).map_err(|e: mtlrp_model::BackendError| format!("{e}, or all"))
        }
    }
}
