//! `eddy node <role>`: runs one service process of the stack. The supervisor (`eddy up`)
//! starts its children this way, so one installed binary carries the whole stack; the
//! stand-alone binaries `eddy-simulator`, `eddy-observer` and `eddy-mpc` run the same loops.

use std::process::ExitCode;

/// Run one service of the stack (started by `eddy up`; rarely by hand).
#[derive(Debug, clap::Subcommand)]
pub enum Node {
    /// The simulator: vehicle, clock and recorder
    Simulator(eddy_simulator_node::Args),
    /// The observer: FTESO, LESO or none
    Observer(eddy_observer_node::Args),
    /// The MPC: guidance and the adaptive NMPC
    Mpc(eddy_mpc_node::Args),
}

pub fn run(node: &Node) -> ExitCode {
    match node {
        Node::Simulator(args) => eddy_simulator_node::main(args),
        Node::Observer(args) => eddy_observer_node::main(args),
        Node::Mpc(args) => eddy_mpc_node::main(args),
    }
}
