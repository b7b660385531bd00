//! The simulator service as a binary of its own (the supervisor runs the same loop as `eddy node simulator`).

use clap::Parser;

fn main() -> std::process::ExitCode {
    eddy_simulator_node::main(&eddy_simulator_node::Args::parse())
}
