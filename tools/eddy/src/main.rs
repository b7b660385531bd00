//! `eddy`, the command-line tool of the eddy control stack. Each verb lives in its own module
//! under `command/`; this file only parses the command line and dispatches.

mod command;
mod exit;
mod flight;
mod output;
mod parse;
mod plot;
mod report;
mod supervisor;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// eddy: a real-time control stack for the REMUS 100 AUV.
#[derive(Parser)]
#[command(name = "eddy", version, after_long_help = exit::help())]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    Maneuver(command::maneuver::Maneuver),
    Mission(command::mission::MissionArgs),
    Compare(command::compare::CompareArgs),
    Sweep(command::sweep::SweepArgs),
    Config(command::config::ConfigArgs),
    Up(command::up::UpArgs),
    Status(command::status::StatusArgs),
    Down(command::down::DownArgs),
    SwapObserver(command::swap_observer::SwapObserverArgs),
    Latency(command::latency::LatencyArgs),
    Record(command::record::RecordArgs),
    Export(command::export::ExportArgs),
    Replay(command::replay::ReplayArgs),
    Top(command::top::TopArgs),
    Clean(command::clean::CleanArgs),
    #[command(subcommand, hide = true, after_long_help = eddy_runtime::exit::help())]
    Node(command::node::Node),
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(error) => return exit::usage(error),
    };
    if let Command::Node(node) = &cli.command {
        return command::node::run(node);
    }
    let outcome = match &cli.command {
        Command::Maneuver(args) => command::maneuver::run(args),
        Command::Mission(args) => command::mission::run(args),
        Command::Compare(args) => command::compare::run(args),
        Command::Sweep(args) => command::sweep::run(args),
        Command::Config(args) => command::config::run(args),
        Command::Up(args) => command::up::run(args),
        Command::Status(args) => command::status::run(args),
        Command::Down(args) => command::down::run(args),
        Command::SwapObserver(args) => command::swap_observer::run(args),
        Command::Latency(args) => command::latency::run(args),
        Command::Record(args) => command::record::run(args),
        Command::Export(args) => command::export::run(args),
        Command::Replay(args) => command::replay::run(args),
        Command::Top(args) => command::top::run(args),
        Command::Clean(args) => command::clean::run(args),
        Command::Node(_) => unreachable!("dispatched above"),
    };
    exit::report(outcome)
}
