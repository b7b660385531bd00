//! The observer service: for every new measurement, one observer update, one estimate sent.
//! `--kind` (default: the controller's) picks FTESO, LESO or none; `--generation` numbers this
//! observer for the hand-over, and `--resume` starts it from the latest estimate of an older
//! generation, at the measurement of that estimate's cycle, so d̂ continues without a jump.

use std::collections::VecDeque;

use eddy_ipc::{StackSettings, Waiter};
use eddy_mission::stage::ObserverStage;
use eddy_mission::MissionConfig;
use eddy_observer::ObserverKind;
use eddy_runtime::{exit, Fault, NodeArgs, Shutdown, POLL};
use eddy_shared_types::{monotonic_ns, Estimate, Measurement};

/// How many recent measurements are kept to match a predecessor's estimate on `--resume`.
const RECENT: usize = 16;

/// Run the observer service.
#[derive(Clone, Debug, clap::Parser)]
#[command(name = "eddy-observer", after_long_help = exit::HELP)]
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
}

pub fn main(args: &Args) -> std::process::ExitCode {
    exit::report("observer", run(args))
}

/// The loop's state: the observer once started, the newest predecessor estimate and the
/// recent measurements it is matched against.
struct Node {
    config: MissionConfig,
    generation: u32,
    resume: bool,
    stage: Option<ObserverStage>,
    predecessor: Option<Estimate>,
    recent: VecDeque<Measurement>,
    last_seq: Option<u64>,
}

fn run(args: &Args) -> Result<(), Fault> {
    let shutdown = Shutdown::install()?;
    let mut config = args.node.mission_config()?;
    if let Some(kind) = args.kind {
        config.observer.kind = kind;
    }
    config.observer.validate().map_err(|e| Fault::Config(e.to_string()))?;
    let transport = args.node.transport()?;
    let settings = StackSettings::default();
    let mut measurements = transport.inbox::<Measurement>(&settings).map_err(Fault::transport)?;
    let mut predecessors = transport.inbox::<Estimate>(&settings).map_err(Fault::transport)?;
    let mut estimates = transport.outbox::<Estimate>(&settings).map_err(Fault::transport)?;
    let waiter = Waiter::new().map_err(Fault::transport)?;
    let mut node = Node {
        config,
        generation: args.generation,
        resume: args.resume,
        stage: None,
        predecessor: None,
        recent: VecDeque::with_capacity(RECENT),
        last_seq: None,
    };
    while !shutdown.requested() {
        measurements.update_connections().map_err(Fault::transport)?;
        estimates.update_connections().map_err(Fault::transport)?;
        waiter.wait(&[&measurements], POLL).map_err(Fault::transport)?;
        predecessors.drain(|e| node.offer_predecessor(e)).map_err(Fault::transport)?;
        let mut fresh = Vec::new();
        measurements.drain(|m| fresh.push(*m)).map_err(Fault::transport)?;
        for mut m in fresh {
            m.header.stamps.observer_received_ns = monotonic_ns();
            if let Some(mut e) = node.accept(m)? {
                e.header.stamps.estimate_published_ns = monotonic_ns();
                estimates.send(|out| *out = e).map_err(Fault::transport)?;
            }
        }
    }
    Ok(())
}

impl Node {
    /// Keeps the newest estimate of an older generation (the observer being replaced).
    fn offer_predecessor(&mut self, e: &Estimate) {
        let newer = self.predecessor.is_none_or(|p| e.header.seq >= p.header.seq);
        if self.resume && self.stage.is_none() && e.header.generation < self.generation && newer {
            self.predecessor = Some(*e);
        }
    }

    /// Takes measurement `m`; returns the estimate to publish for it, if any.
    fn accept(&mut self, m: Measurement) -> Result<Option<Estimate>, Fault> {
        if self.last_seq.is_some_and(|s| m.header.seq <= s) {
            return Ok(None); // a repeated or old cycle: never processed twice
        }
        if self.recent.len() == RECENT {
            self.recent.pop_front();
        }
        self.recent.push_back(m);
        if self.stage.is_none() && !self.start()? {
            return Ok(None);
        }
        let stage = self.stage.as_mut().expect("started");
        if self.last_seq.is_some_and(|s| m.header.seq <= s) {
            return Ok(None); // the cycle the hand-over started from
        }
        self.last_seq = Some(m.header.seq);
        Ok(Some(stage.process(&m)))
    }

    /// Starts the observer: fresh, or resumed from the predecessor at the measurement of its
    /// cycle. Returns false while a resume still waits for that pair.
    fn start(&mut self) -> Result<bool, Fault> {
        let observer = self.config.observer.clone();
        let stage = if self.resume {
            let Some(p) = self.predecessor else { return Ok(false) };
            let Some(at) = self.recent.iter().find(|m| m.header.seq == p.header.seq) else { return Ok(false) };
            self.last_seq = Some(at.header.seq);
            ObserverStage::resume(observer, self.generation, &p, at)
        } else {
            ObserverStage::new(observer, self.generation)
        };
        self.stage = Some(stage.map_err(|e| Fault::Config(format!("observer: {e}")))?);
        Ok(true)
    }
}
