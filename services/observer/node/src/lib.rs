//! The observer service: for every new measurement, one observer update, one estimate sent.
//! `--kind` (default: the controller's) picks FTESO, LESO or none; `--generation` numbers this
//! observer for the hand-over, and `--resume` starts it from the latest estimate of an older
//! generation, at the measurement of that estimate's cycle, so d̂ continues without a jump.
//! With `--shadow-cycles N` it is the new observer of a swap: it announces the cycle it takes
//! over at, publishes its first N estimates flagged shadow (the MPC keeps using the old
//! observer), and takes over after them; a shadow estimate that fails validation makes it
//! publish an abandonment and exit (code 1), so the old observer stays in charge.

mod service;

use eddy_ipc::StackSettings;
use eddy_observer::ObserverKind;
use eddy_runtime::service::{serve, Ports};
use eddy_runtime::{exit, Fault, NodeArgs, Shutdown};

/// Run the observer service.
#[derive(Clone, Debug, clap::Parser)]
#[command(name = "eddy-observer", after_long_help = exit::help())]
pub struct Args {
    #[command(flatten)]
    pub node: NodeArgs,
    /// fteso, leso or none [default: the controller's]
    #[arg(long)]
    pub kind: Option<ObserverKind>,
    /// Generation this observer publishes under (a hand-over starts a newer one)
    #[arg(long, default_value_t = 1)]
    pub generation: u32,
    /// Start from the latest published estimate of an older generation
    #[arg(long)]
    pub resume: bool,
    /// With --resume: the predecessor's last estimate as the supervisor saved it (a dead
    /// observer publishes nothing more), the observer stage's snapshot (JSON); when it also
    /// holds the measurement of that cycle, the observer resumes from the pair at once
    #[arg(long, value_name = "FILE", requires = "resume")]
    pub resume_file: Option<std::path::PathBuf>,
    /// With --resume: a swap; run in shadow this many cycles (1 … 100) before taking over
    #[arg(long, value_name = "N", requires = "resume", value_parser = clap::value_parser!(u64).range(1..=100))]
    pub shadow_cycles: Option<u64>,
    /// Testing: `start` exits at once (code 1) as an observer that cannot start; `shadow`
    /// publishes NaN estimates while in shadow
    #[arg(long, value_enum, value_name = "FAULT")]
    pub inject_fault: Option<InjectedFault>,
}

/// A fault `--inject-fault` makes the observer have.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum InjectedFault {
    Start,
    Shadow,
}

pub fn main(args: &Args) -> std::process::ExitCode {
    exit::report("observer", run(args))
}

fn run(args: &Args) -> Result<(), Fault> {
    if args.inject_fault == Some(InjectedFault::Start) {
        return Err(Fault::Runtime("--inject-fault start: this observer does not start".to_owned()));
    }
    let shutdown = Shutdown::install()?;
    let mut config = args.node.mission_config()?;
    config.observer.kind = args.kind.unwrap_or(config.observer.kind);
    config.observer.validate().map_err(|e| Fault::Config(e.to_string()))?;
    // Read before anything is opened: a bad file is a configuration error, nothing started.
    let saved = args.resume_file.as_deref().map(service::read_snapshot).transpose()?;
    let transport = args.node.transport("observer")?;
    let settings = StackSettings::default();
    // Every port before a swap's announcement: in lockstep the simulator waits for it before
    // the swap's first cycle, which this observer then receives, and the MPC has it by then.
    let mut ports = Ports {
        output: transport.outbox(&settings).map_err(Fault::transport)?,
        second: transport.inbox(&settings).map_err(Fault::transport)?,
        first: transport.inbox(&settings).map_err(Fault::transport)?,
    };
    let mut node = service::Node::new(config, args, saved)?;
    serve(&mut node, &mut ports, &args.node.waiter()?, &shutdown)
}
