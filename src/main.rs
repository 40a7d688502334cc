//! The `prtref` command line. Usage errors exit 2 (clap's convention), every other failure
//! exits 1 with a message naming what failed; nothing here panics on user input.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(cli::Failure::Usage(msg)) => {
            eprintln!("prtref: {msg}");
            ExitCode::from(2)
        }
        Err(cli::Failure::Run(msg)) => {
            eprintln!("prtref: {msg}");
            ExitCode::from(1)
        }
    }
}
