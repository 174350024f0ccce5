//! The `mtlrp` binary: the command line of [`cli`] over the `mtlrp` library.

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
