//! The simulator service: the vehicle, the clock and the recorder of the stack.
//!
//! Each cycle k it publishes measurement k and applies command k: in `lockstep` as soon as the
//! command arrives, in `realtime` on absolute 50 ms deadlines whatever happens; then it publishes
//! the cycle's record with every stage stamp (for `eddy latency`). It also records
//! every period into `timeseries.csv` (the same rows as `eddy mission`), so nothing is lost when
//! a controller process dies; it outlives them by design.
//!
//! Failsafe: without a valid command of the cycle by its deadline (the MPC is missing, late or
//! sent garbage), the last good command is held for `--failsafe-hold` cycles, then the fins go
//! to zero and the thrust off (the REMUS is positively buoyant and rises). Such periods carry
//! flag 1 in the telemetry and are counted in `run.json`.

mod clock;
mod recorder;

use std::path::PathBuf;

use eddy_runtime::{exit, NodeArgs};

/// Telemetry flag of a period flown without a fresh command.
pub const FLAG_FAILSAFE: u32 = 1;
/// Telemetry flag of a period whose command was computed without an observer.
pub const FLAG_FALLBACK: u32 = 2;

/// Run the simulator service.
#[derive(Clone, Debug, clap::Parser)]
#[command(name = "eddy-simulator", after_long_help = exit::help())]
pub struct Args {
    #[command(flatten)]
    pub node: NodeArgs,
    /// Directory for timeseries.csv, timing.csv and run.json
    #[arg(long)]
    pub out: PathBuf,
    /// Cycles the last good command is held before fins go to zero and thrust off
    #[arg(long, default_value_t = 20)]
    pub failsafe_hold: u32,
    /// Lockstep: how long to wait for a cycle's command before the failsafe applies (ms)
    #[arg(long, default_value_t = 2000)]
    pub command_timeout_ms: u64,
    /// Subscribers of the measurement service to wait for before the first cycle
    #[arg(long, default_value_t = 2)]
    pub subscribers: usize,
    /// How long to wait for them (s)
    #[arg(long, default_value_t = 20.0)]
    pub startup_timeout_s: f64,
    /// Lockstep: a scripted observer swap's first cycle; before it, wait (up to
    /// --startup-timeout-s) for the new observer's announcement (it subscribes to the
    /// measurements first), so that it sees every cycle from this one on (repeatable)
    #[arg(long, value_name = "K")]
    pub swap_step: Vec<u64>,
}

pub fn main(args: &Args) -> std::process::ExitCode {
    exit::report("simulator", clock::run(args))
}
