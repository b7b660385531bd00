use std::time::{Duration, Instant};

use anyhow::{anyhow, Context};
use eddy_stack::swap::ObserverKind;

use crate::exit::{self, Failure};
use crate::supervisor::control::{self, Request, Status};
use crate::supervisor::registry;

/// How long `swap-observer` waits for the swap to settle.
const PATIENCE: Duration = Duration::from_secs(30);

/// Swap the observer of a running stack, make-before-break.
///
/// Tells the supervisor (`eddy up`) of a live run to start an observer of KIND under the next
/// generation. It resumes from the latest estimate of the observer in charge (its full z1, z2,
/// z3 state), runs in shadow for the launch file's [swap] shadow_cycles (the MPC keeps using
/// the old observer), then takes over, and the old observer exits. If the new one fails to
/// start, exits, or its shadow output is invalid, the swap is abandoned and the old observer
/// stays in charge. Waits until the swap has settled and prints how (exit code 1 when it was
/// abandoned). `eddy status` lists the run's swaps.
#[derive(Debug, clap::Args)]
#[command(verbatim_doc_comment, after_long_help = exit::help())]
pub struct SwapObserverArgs {
    /// fteso, leso or none
    kind: ObserverKind,
    /// The run [default: the only live one]
    #[arg(long, value_name = "NAME")]
    run: Option<String>,
    /// Testing: start the new observer with `--inject-fault FAULT` (start: it does not
    /// start; shadow: its shadow output is NaN)
    #[arg(long, value_name = "FAULT", hide = true)]
    inject_fault: Option<String>,
}

pub fn run(args: &SwapObserverArgs) -> Result<(), Failure> {
    let run = registry::pick(args.run.as_deref())?;
    let request = Request::SwapObserver { kind: args.kind.to_string(), inject_fault: args.inject_fault.clone() };
    let reply = control::request(&run, request).map_err(Failure::run_name)?;
    let index = reply["swap"].as_u64().context("the reply names no swap")? as usize;
    let until = Instant::now() + PATIENCE;
    loop {
        let reply = control::request(&run, Request::Status).map_err(Failure::run_name)?;
        let status: Status = serde_json::from_value(reply).context("reading the status")?;
        let swap = status.swaps.get(index).with_context(|| format!("run {run} lost swap {index}"))?;
        match swap.state.as_str() {
            "took over" => {
                println!("run {run}: swapped the observer to {}: {}", swap.kind, swap.detail);
                return Ok(());
            }
            "abandoned" => {
                return Err(anyhow!("run {run}: the swap to {} was abandoned: {}", swap.kind, swap.detail).into())
            }
            _ if Instant::now() > until => {
                return Err(anyhow!(
                    "run {run}: the swap to {} has not settled after {} s ({})",
                    swap.kind,
                    PATIENCE.as_secs(),
                    swap.state
                )
                .into())
            }
            _ => std::thread::sleep(Duration::from_millis(20)),
        }
    }
}
