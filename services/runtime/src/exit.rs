//! Exit codes of the service processes, one per fault class, so a supervisor (or a person)
//! tells a bad configuration from a lost peer without reading logs.

use std::process::ExitCode;

/// 0: the process finished its job or was asked to stop.
pub const OK: u8 = 0;
/// A failure while running that fits no other class.
pub const RUNTIME: u8 = 1;
/// Invalid command line or configuration: nothing was started.
pub const CONFIG: u8 = 2;
/// The iceoryx2 transport failed (services missing, incompatible types, resources).
pub const TRANSPORT: u8 = 4;
/// A peer the process cannot do without did not show up or stopped answering.
pub const PEER_LOST: u8 = 5;
/// Results could not be written.
pub const OUTPUT: u8 = 6;

/// The documentation of the codes, for `--help`.
pub const HELP: &str = "\
Exit codes:
  0  finished, or stopped by SIGTERM / SIGINT
  1  runtime failure
  2  invalid command line or configuration; nothing was started
  4  iceoryx2 transport failure (services missing, incompatible sample layout)
  5  a peer did not show up or stopped answering
  6  results could not be written";

/// A fault of a service process, with its class.
#[derive(Debug, thiserror::Error)]
pub enum Fault {
    #[error("{0}")]
    Runtime(String),
    #[error("configuration: {0}")]
    Config(String),
    #[error("transport: {0}")]
    Transport(String),
    #[error("peer lost: {0}")]
    PeerLost(String),
    #[error("output: {0}")]
    Output(String),
}

impl Fault {
    pub fn transport(e: impl std::fmt::Display) -> Self {
        Self::Transport(e.to_string())
    }

    pub fn code(&self) -> u8 {
        match self {
            Self::Runtime(_) => RUNTIME,
            Self::Config(_) => CONFIG,
            Self::Transport(_) => TRANSPORT,
            Self::PeerLost(_) => PEER_LOST,
            Self::Output(_) => OUTPUT,
        }
    }
}

/// Prints the fault (if any) with the process's role and turns it into the exit code.
pub fn report(role: &str, outcome: Result<(), Fault>) -> ExitCode {
    match outcome {
        Ok(()) => ExitCode::from(OK),
        Err(fault) => {
            eprintln!("eddy {role}: {fault}");
            ExitCode::from(fault.code())
        }
    }
}
