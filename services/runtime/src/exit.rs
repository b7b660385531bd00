//! The one exit-code table of the `eddy` binary and its service processes: one code per fault
//! class, so a supervisor (or a person) tells a bad configuration from a lost peer without
//! reading logs. `--help` of every verb and service prints [`help`], generated from [`TABLE`].

use std::process::ExitCode;
use std::sync::LazyLock;

/// The job finished, or the process was asked to stop (SIGTERM / SIGINT).
pub const OK: u8 = 0;
/// A failure while running that fits no other class.
pub const RUNTIME: u8 = 1;
/// Invalid command line or configuration: nothing was started.
pub const USAGE: u8 = 2;
/// The output directory cannot be used (it holds results, or cannot be created); for a
/// service, its output files cannot be created or written.
pub const OUTPUT: u8 = 3;
/// `eddy up`: the run name is in use by a live run; `status`, `down`: no such live run.
pub const RUN_NAME: u8 = 4;
/// `eddy up`: a process of the stack failed for good; the run was ended.
pub const PROCESS: u8 = 5;
/// The iceoryx2 transport failed (services missing, incompatible sample layout, resources).
pub const TRANSPORT: u8 = 6;
/// A peer the process cannot do without did not show up or stopped answering.
pub const PEER_LOST: u8 = 7;

/// One row of the table: the code, its class in a few words, and what it means.
#[derive(Clone, Copy, Debug)]
pub struct Class {
    pub code: u8,
    pub name: &'static str,
    pub meaning: &'static str,
}

/// Every exit code, in order.
pub const TABLE: [Class; 8] = [
    Class { code: OK, name: "ok", meaning: "success: finished, or stopped by SIGTERM / SIGINT" },
    Class { code: RUNTIME, name: "runtime failure", meaning: "runtime failure (the run diverged, or its results could not be written)" },
    Class {
        code: USAGE,
        name: "configuration error",
        meaning: "usage or configuration error (unknown flag, value out of range); nothing was run",
    },
    Class {
        code: OUTPUT,
        name: "output error",
        meaning: "output directory error (it holds results and --force was not given, or cannot be\n     created; a service: its output files cannot be created or written)",
    },
    Class {
        code: RUN_NAME,
        name: "run name error",
        meaning: "run name error (up: the name is in use by a live run; status, down: no such live run)",
    },
    Class {
        code: PROCESS,
        name: "stack process failed",
        meaning: "up: a process of the stack failed for good (the simulator died, a process ran out of\n     restarts or had a configuration error); the run was ended, what was recorded is kept",
    },
    Class {
        code: TRANSPORT,
        name: "transport failure",
        meaning: "iceoryx2 transport failure (services missing, incompatible sample layout)",
    },
    Class { code: PEER_LOST, name: "peer lost", meaning: "a peer process did not show up or stopped answering" },
];

/// The class name of `code` ("peer lost"), if it is one of the table's.
pub fn name(code: i32) -> Option<&'static str> {
    TABLE.iter().find(|c| i32::from(c.code) == code).map(|c| c.name)
}

/// The table as `--help` shows it at its end: `Exit codes:`, then one `  N  meaning` a code.
pub fn help() -> &'static str {
    static HELP: LazyLock<String> = LazyLock::new(|| {
        let rows: Vec<String> = TABLE.iter().map(|c| format!("  {}  {}", c.code, c.meaning)).collect();
        format!("Exit codes:\n{}", rows.join("\n"))
    });
    &HELP
}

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
            Self::Config(_) => USAGE,
            Self::Transport(_) => TRANSPORT,
            Self::PeerLost(_) => PEER_LOST,
            Self::Output(_) => OUTPUT,
        }
    }
}

/// Writes `line` and a newline to stderr in one write, so that it stays whole among the other
/// processes' lines on the supervisor's stderr (`eprintln!` writes each formatted piece apart).
pub fn say(line: &str) {
    let _ = std::io::Write::write_all(&mut std::io::stderr(), format!("{line}\n").as_bytes());
}

/// Prints the fault (if any) with the process's role and turns it into the exit code.
pub fn report(role: &str, outcome: Result<(), Fault>) -> ExitCode {
    match outcome {
        Ok(()) => ExitCode::from(OK),
        Err(fault) => {
            say(&format!("eddy {role}: {fault}"));
            ExitCode::from(fault.code())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_codes_are_distinct_and_in_order() {
        for (i, c) in TABLE.iter().enumerate() {
            assert_eq!(usize::from(c.code), i, "{}", c.name);
        }
        assert_eq!(name(7), Some("peer lost"));
        assert_eq!(name(42), None);
        assert!(help().starts_with("Exit codes:\n  0  success"));
        assert_eq!(help().lines().filter(|l| l.starts_with("  ") && !l.starts_with("   ")).count(), TABLE.len());
    }
}
