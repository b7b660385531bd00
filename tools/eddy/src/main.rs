//! `eddy`, the command-line tool of the eddy control stack. Each verb lives in its own module
//! under `command/`; this file only parses the command line and dispatches.

mod command;
mod exit;
mod output;
mod parse;
mod plot;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// eddy: a real-time control stack for the REMUS 100 AUV.
#[derive(Parser)]
#[command(name = "eddy", version, after_long_help = exit::HELP)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    Maneuver(command::maneuver::Maneuver),
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(error) => return exit::usage(error),
    };
    let outcome = match &cli.command {
        Command::Maneuver(args) => command::maneuver::run(args),
    };
    exit::report(outcome)
}
