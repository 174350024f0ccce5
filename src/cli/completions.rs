//! `mtlrp completions SHELL`: a completion script for the shell, from the command line's own
//! definition (clap_complete), so that it lists every command and option there is.

use super::say;
use mtlrp::Error;

#[derive(clap::Args)]
#[command(after_help = "Examples:\n  mtlrp completions bash > ~/.local/share/bash-completion/completions/mtlrp\n  \
                        mtlrp completions zsh > ~/.zfunc/_mtlrp")]
pub struct Args {
    /// The shell to write the script for.
    #[arg(value_enum)]
    shell: clap_complete::Shell,
}

pub fn run(args: Args, mut command: clap::Command) -> Result<(), Error> {
    let mut script = Vec::new();
    clap_complete::generate(args.shell, &mut command, "mtlrp", &mut script);
    say!("{}", String::from_utf8_lossy(&script).trim_end());
    Ok(())
}
