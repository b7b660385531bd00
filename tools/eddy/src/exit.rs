//! Process exit codes of `eddy`, one per fault class, and the error type that carries them.

use std::fmt;
use std::process::ExitCode;

/// A run that started but failed: the simulation diverged, or a result could not be written.
pub const RUNTIME: u8 = 1;
/// A usage or configuration error: unknown flag, missing value, value out of range. clap
/// reports these itself, before anything runs.
pub const USAGE: u8 = 2;
/// The output directory cannot be used: it already holds results (and `--force` was not
/// given), or it cannot be created.
pub const OUTPUT_DIR: u8 = 3;
/// `eddy up` was given a run name a live supervisor owns, or `eddy status` / `eddy down`
/// found no live run by the name (or several and no name).
pub const RUN_NAME: u8 = 4;
/// `eddy up`: a process of the stack failed for good (the simulator died, a process ran out
/// of restarts or exited with a configuration error); the others were stopped and what was
/// recorded is kept.
pub const PROCESS: u8 = 5;

/// The exit-code table shown at the end of every `--help`.
pub const HELP: &str = "\
Exit codes:
  0  success
  1  runtime failure (the run diverged, or its results could not be written)
  2  usage or configuration error (unknown flag, value out of range); nothing was run
  3  output directory error (it holds results and --force was not given, or cannot be created)
  4  run name error (up: the name is in use by a live run; status, down: no such live run)
  5  up: a process of the stack failed for good (the simulator died, a process ran out of
     restarts or had a configuration error); the run was ended, what was recorded is kept";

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
        Self { code: OUTPUT_DIR, error }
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
