//! `mtlrp config`: the complete config as commented TOML (every key, its value, its range and
//! its meaning), or as the key table of docs/config-keys.md.

use super::{say, ConfigArg};
use mtlrp::config::keys::{commented_toml, markdown_table, SCENARIOS};
use mtlrp::config::Config;
use mtlrp::Error;
use std::path::Path;

#[derive(clap::Args)]
#[command(after_help = "Examples:\n  mtlrp config > my.toml                      # every default, to edit\n  \
                        mtlrp config --scenario two-cars-dynamic\n  mtlrp config --config configs/fig3-static.toml")]
pub struct Args {
    /// A shipped scenario: two-cars-static (the defaults), two-cars-dynamic, three-cars-static.
    #[arg(long, value_name = "NAME", conflicts_with = "config")]
    scenario: Option<String>,
    #[command(flatten)]
    config: ConfigArg,
    /// The key table of docs/config-keys.md (key, default, range, meaning) instead of TOML.
    #[arg(long)]
    markdown: bool,
}

pub fn run(args: Args) -> Result<(), Error> {
    let (cfg, title) = match &args.scenario {
        Some(name) => {
            let Some((_, text)) = SCENARIOS.iter().find(|(n, _)| n == name) else {
                let names: Vec<&str> = SCENARIOS.iter().map(|(n, _)| *n).collect();
                let message = format!("unknown scenario {name:?}; expected one of {}", names.join(", "));
                return Err(Error::Argument { arg: "--scenario".into(), message });
            };
            (Config::parse(text, Path::new(&format!("<embedded configs/{name}.toml>")))?, format!("scenario {name}"))
        }
        None => {
            let (cfg, source) = args.config.load()?;
            (cfg, format!("config {}", source.display()))
        }
    };
    let text = if args.markdown { markdown_table(&cfg) } else { commented_toml(&cfg, &format!("mtlrp {title}")) };
    say!("{}", text.trim_end());
    Ok(())
}
