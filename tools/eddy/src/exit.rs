//! The error type of `eddy`'s verbs, carrying its exit code: one of the table in
//! [`eddy_runtime::exit`], which the service processes share.

use std::fmt;
use std::process::ExitCode;

pub use eddy_runtime::exit::help;
use eddy_runtime::exit::{OUTPUT, PROCESS, RUNTIME, RUN_NAME, USAGE};

/// An error with the exit code of its fault class.
#[derive(Debug)]
pub struct Failure {
    pub code: u8,
    pub error: anyhow::Error,
}

impl Failure {
    /// A configuration error found after parsing (a scenario file, a launch file).
    pub fn usage(error: anyhow::Error) -> Self {
        Self { code: USAGE, error }
    }

    pub fn run_name(error: anyhow::Error) -> Self {
        Self { code: RUN_NAME, error }
    }

    pub fn process(error: anyhow::Error) -> Self {
        Self { code: PROCESS, error }
    }

    pub fn output_dir(error: anyhow::Error) -> Self {
        Self { code: OUTPUT, error }
    }
}

/// Anything that goes wrong once the run has started is a runtime failure.
impl From<anyhow::Error> for Failure {
    fn from(error: anyhow::Error) -> Self {
        Self { code: RUNTIME, error }
    }
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:#}", self.error)
    }
}

/// Prints clap's message (or the help text it was asked for) and picks the exit code:
/// `USAGE` for an error, 0 for `--help` and `--version`.
pub fn usage(error: clap::Error) -> ExitCode {
    // Nothing more can be reported when stderr itself is gone.
    let _ = error.print();
    if error.use_stderr() {
        ExitCode::from(USAGE)
    } else {
        ExitCode::SUCCESS
    }
}

/// Prints the error, if any, and turns the outcome into the process exit code.
pub fn report(outcome: Result<(), Failure>) -> ExitCode {
    match outcome {
        Ok(()) => ExitCode::SUCCESS,
        Err(failure) => {
            eprintln!("error: {failure}");
            ExitCode::from(failure.code)
        }
    }
}
