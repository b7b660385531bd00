//! The MPC service: for every cycle, waits for the measurement and the estimate of that cycle,
//! runs guidance and the adaptive MPC, and sends the command.
//!
//! Estimates are selected by generation, never by arrival order: from the cycle the MPC first
//! sees a newer generation in charge it uses only that one (the observer hand-over). A swap's
//! shadow observer is never used; its announcement names the cycle it takes over at, and
//! from that cycle the MPC waits for the new generation's estimate rather than take the old
//! one's (within the timeout; an abandonment cancels the wait). Without an estimate
//! of the cycle within `--estimate-timeout-ms` (the observer is missing or late) it falls back
//! to the measured state with d̂ = 0, flags the command, and counts it.
//!
//! Every input is screened before it is used: a measurement that fails `Sample::validate`
//! (NaN, Inf, outside the physical bounds, a foreign layout, unknown flags) is refused as
//! invalid, and so is an estimate that is [`Estimate::malformed`] (NaN, Inf, a foreign layout, an
//! unknown kind or flag, an implausible header); a measurement of a finished cycle, or an
//! estimate of a finished cycle or of an older generation, as old. Both are counted and the
//! counts printed when the MPC exits ([`Refused`]); a refused sample changes nothing, the
//! cycle waits for its real inputs.

mod inputs;

use std::time::Duration;

use eddy_ipc::StackSettings;
use eddy_runtime::service::{serve, Ports};
use eddy_runtime::{exit, ClockMode, Fault, NodeArgs, Shutdown};

pub use inputs::Refused;

/// Run the MPC service.
#[derive(Clone, Debug, clap::Parser)]
#[command(name = "eddy-mpc", after_long_help = exit::help())]
pub struct Args {
    #[command(flatten)]
    pub node: NodeArgs,
    /// How long to wait for the cycle's estimate before falling back to the measured state
    /// (ms) [default: 1000 in lockstep, 10 in realtime]
    #[arg(long)]
    pub estimate_timeout_ms: Option<u64>,
    /// Wall-clock budget of one MPC cycle (ms): no damping level or line-search trial starts
    /// after it, the plan found so far is sent (status TimeBudget); 0: none [default: none in
    /// lockstep, so that runs are reproducible; 30 in realtime, within the 50 ms period]
    #[arg(long)]
    pub time_budget_ms: Option<u64>,
    /// Testing: sleep this long (ms) in every cycle before sending, to inject latency
    #[arg(long, default_value_t = 0)]
    pub inject_delay_ms: u64,
}

pub fn main(args: &Args) -> std::process::ExitCode {
    exit::report("mpc", run(args))
}

fn run(args: &Args) -> Result<(), Fault> {
    let shutdown = Shutdown::install()?;
    let mut config = args.node.mission_config()?;
    let lockstep = args.node.mode == ClockMode::Lockstep;
    let budget_ms = args.time_budget_ms.unwrap_or(if lockstep { 0 } else { 30 });
    config.mpc.time_budget = (budget_ms > 0).then(|| Duration::from_millis(budget_ms));
    let stage = config.controller_stage().map_err(|e| Fault::Config(e.to_string()))?;
    let timeout = Duration::from_millis(args.estimate_timeout_ms.unwrap_or(if lockstep { 1000 } else { 10 }));
    let transport = args.node.transport("mpc")?;
    let settings = StackSettings::default();
    let mut ports = Ports {
        first: transport.inbox(&settings).map_err(Fault::transport)?,
        second: transport.inbox(&settings).map_err(Fault::transport)?,
        output: transport.outbox(&settings).map_err(Fault::transport)?,
    };
    let mut mpc = inputs::Mpc::new(stage, timeout, Duration::from_millis(args.inject_delay_ms));
    serve(&mut mpc, &mut ports, &args.node.waiter()?, &shutdown)
}
