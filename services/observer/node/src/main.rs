//! The observer service as a binary of its own (the supervisor runs the same loop as `eddy node observer`).

use clap::Parser;

fn main() -> std::process::ExitCode {
    eddy_observer_node::main(&eddy_observer_node::Args::parse())
}
