//! What every service process of the stack shares: its common command line ([`NodeArgs`]),
//! the shutdown flag set by SIGTERM / SIGINT, CPU pinning and real-time options ([`realtime`]), the clock mode, the one exit-code
//! table ([`exit`]), and the service loop ([`service`]) and its input screen ([`screen`]).

pub mod exit;
pub mod realtime;
pub mod screen;
pub mod service;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use eddy_ipc::{RunName, Transport, WaitMode, Waiter};
use eddy_stack::{ControllerKind, MissionConfig, Scenario};

pub use exit::Fault;
pub use realtime::RtArgs;

/// How the simulator paces the loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ClockMode {
    /// The simulator publishes measurement k and steps only when command k has arrived: as fast
    /// as the controller allows, and reproducible.
    Lockstep,
    /// The simulator steps every control period on absolute deadlines whatever happens; a
    /// command not there in time is a missed deadline (the previous command is held).
    Realtime,
}

impl ClockMode {
    pub fn name(self) -> &'static str {
        match self {
            Self::Lockstep => "lockstep",
            Self::Realtime => "realtime",
        }
    }
}

/// The command line every service shares: which run it belongs to and what mission it flies.
#[derive(Clone, Debug, clap::Args)]
pub struct NodeArgs {
    /// The run to join ([a-z0-9-], at most 20 characters); its services must exist
    #[arg(long)]
    pub run: String,
    /// current30, current120, vortex, or a scenario .toml file
    #[arg(long, default_value = "vortex")]
    pub scenario: String,
    /// mpc, leso-mpc or fteso-mpc
    #[arg(long, default_value = "fteso-mpc")]
    pub controller: ControllerKind,
    /// lockstep or realtime
    #[arg(long, value_enum, default_value_t = ClockMode::Lockstep)]
    pub mode: ClockMode,
    /// Mission time limit (s), overriding the scenario's
    #[arg(long)]
    pub duration: Option<f64>,
    /// Pin this process to one CPU core (index); unpinned by default
    #[arg(long)]
    pub cpu: Option<usize>,
    /// How the process waits for its inputs: deadline (sleep until shortly before the next
    /// input is due, then poll shared memory for at most 1 ms), block (sleep until notified) or
    /// spin (poll, yielding the core: a sample is seen within microseconds, a core stays busy)
    #[arg(long, default_value = "deadline")]
    pub wait: WaitMode,
    #[command(flatten)]
    pub rt: RtArgs,
}

impl NodeArgs {
    /// The mission configuration, built exactly as `eddy mission` builds it.
    pub fn mission_config(&self) -> Result<MissionConfig, Fault> {
        let mut scenario = Scenario::load(&self.scenario).map_err(|e| Fault::Config(format!("--scenario: {e}")))?;
        if let Some(d) = self.duration {
            scenario.duration_s = d;
            scenario.validate().map_err(|e| Fault::Config(format!("--duration: {e}")))?;
        }
        Ok(MissionConfig::new(scenario, self.controller))
    }

    /// Joins the run's transport, after pinning the process and applying its real-time options
    /// (`who` names it in a warning).
    pub fn transport(&self, who: &str) -> Result<Transport, Fault> {
        pin(self.cpu)?;
        self.rt.apply(who)?;
        let run = RunName::new(&self.run).map_err(|e| Fault::Config(format!("--run: {e}")))?;
        Transport::new(&run).map_err(Fault::transport)
    }

    /// The waiter of the process's inputs, as `--wait` says.
    pub fn waiter(&self) -> Result<Waiter, Fault> {
        Waiter::with_mode(self.wait).map_err(Fault::transport)
    }
}

/// Pins the calling thread to core `cpu`, if given.
pub fn pin(cpu: Option<usize>) -> Result<(), Fault> {
    let Some(cpu) = cpu else { return Ok(()) };
    let cores = core_affinity::get_core_ids().unwrap_or_default();
    let core =
        cores.into_iter().find(|c| c.id == cpu).ok_or_else(|| Fault::Config(format!("--cpu {cpu}: no such core")))?;
    if core_affinity::set_for_current(core) {
        Ok(())
    } else {
        Err(Fault::Config(format!("--cpu {cpu}: pinning refused")))
    }
}

/// Set once SIGTERM or SIGINT arrives: the loop leaves at its next check, so every port and
/// shared-memory segment is released by `Drop`.
#[derive(Clone, Debug)]
pub struct Shutdown(Arc<AtomicBool>);

impl Shutdown {
    pub fn install() -> Result<Self, Fault> {
        let flag = Arc::new(AtomicBool::new(false));
        for signal in [signal_hook::consts::SIGTERM, signal_hook::consts::SIGINT] {
            signal_hook::flag::register(signal, Arc::clone(&flag))
                .map_err(|e| Fault::Runtime(format!("signal handler: {e}")))?;
        }
        Ok(Self(flag))
    }

    pub fn requested(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

/// How long a node waits on its inboxes before it checks the shutdown flag again.
pub const POLL: Duration = Duration::from_millis(20);
