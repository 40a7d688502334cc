//! Argument parsing (clap derive) and dispatch to the pipeline stages.

mod sh;

use clap::{Parser, Subcommand};

/// prtref: a deterministic CPU reference renderer for hybrid PRT + shadow map + Phong (Kim 2015).
#[derive(Parser, Debug)]
#[command(name = "prtref", version, about)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Spherical-harmonics tools: evaluate the basis, project lights.
    Sh {
        #[command(subcommand)]
        command: sh::ShCommand,
    },
}

/// How a command failed: `Usage` exits 2, `Run` exits 1.
#[derive(Debug)]
pub enum Failure {
    Usage(String),
    Run(String),
}

pub fn run(cli: Cli) -> Result<(), Failure> {
    match cli.command {
        Command::Sh { command } => sh::run(command),
    }
}
