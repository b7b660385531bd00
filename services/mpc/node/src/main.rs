//! The mpc service as a binary of its own (the supervisor runs the same loop as `eddy node mpc`).

use clap::Parser;

fn main() -> std::process::ExitCode {
    eddy_mpc_node::main(&eddy_mpc_node::Args::parse())
}
