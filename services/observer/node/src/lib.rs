//! The observer service: for every new measurement, one observer update, one estimate sent.
//! `--kind` (default: the controller's) picks FTESO, LESO or none; `--generation` numbers this
//! observer for the hand-over, and `--resume` starts it from the latest estimate of an older
//! generation, at the measurement of that estimate's cycle, so d̂ continues without a jump.
//! With `--shadow-cycles N` it is the new observer of a swap: it announces the cycle it takes
//! over at, publishes its first N estimates flagged shadow (the MPC keeps using the old
//! observer), and takes over after them; a shadow estimate that fails validation makes it
//! publish an abandonment and exit (code 1), so the old observer stays in charge.

mod resume;

use std::collections::VecDeque;

use eddy_ipc::{Outbox, StackSettings};
use eddy_observer::ObserverKind;
use eddy_runtime::{exit, Fault, NodeArgs, Shutdown, POLL};
use eddy_shared_types::{monotonic_ns, Estimate, Measurement, Sample};
use eddy_stack::stage::ObserverStage;
use eddy_stack::swap::shadow_fault;
use eddy_stack::MissionConfig;

pub use resume::{parse_resume, resume_text};

/// How many recent measurements are kept to match a predecessor's estimate on `--resume`.
const RECENT: usize = 16;
/// Measurements a `--resume` waits for its predecessor's estimate and the measurement of that
/// cycle. A dead predecessor (SIGKILLed, then restarted by the supervisor) publishes nothing
/// more, and iceoryx2 keeps no sample of a dead publisher for a newcomer, so after this many
/// the observer resumes from the newest predecessor estimate it has (from `--resume-file`,
/// which the supervisor writes from the estimates it watched) at the newest measurement
/// (d̂ continues), or, with none at all, starts fresh.
const RESUME_PATIENCE: usize = 4;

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
    /// With --resume: the predecessor's last estimate as the supervisor saved it (a dead
    /// observer publishes nothing more), in the text form of `resume_text`; when the file also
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

/// The loop's state: the observer once started, the newest predecessor estimate and the
/// recent measurements it is matched against.
struct Node {
    config: MissionConfig,
    generation: u32,
    resume: bool,
    shadow_cycles: Option<u64>,
    inject: Option<InjectedFault>,
    /// The announcement of a shadow that started, still to be published.
    announcement: Option<Estimate>,
    stage: Option<ObserverStage>,
    predecessor: Option<Estimate>,
    /// The predecessor's recent estimates: a swap's shadow re-aligns with the one of the
    /// cycle before its take-over (the predecessor may have sent a newer one already).
    earlier: VecDeque<Estimate>,
    recent: VecDeque<Measurement>,
    last_seq: Option<u64>,
    /// Measurements seen while a `--resume` waited.
    waited: usize,
    /// Measurements refused before they reached the observer: invalid (`Sample::validate`:
    /// NaN, Inf, out of range, a foreign layout) or of a cycle already processed. Published
    /// in every estimate's `rejected_inputs`, with the observer's own count.
    rejected: u64,
}

fn run(args: &Args) -> Result<(), Fault> {
    if args.inject_fault == Some(InjectedFault::Start) {
        return Err(Fault::Runtime("--inject-fault start: this observer does not start".to_owned()));
    }
    let shutdown = Shutdown::install()?;
    let mut config = args.node.mission_config()?;
    if let Some(kind) = args.kind {
        config.observer.kind = kind;
    }
    config.observer.validate().map_err(|e| Fault::Config(e.to_string()))?;
    // Read before anything is opened: a bad file is a configuration error, nothing started.
    let saved = match &args.resume_file {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| Fault::Config(format!("--resume-file {}: {e}", path.display())))?;
            Some(parse_resume(&text).map_err(|e| Fault::Config(format!("--resume-file {}: {e}", path.display())))?)
        }
        None => None,
    };
    let transport = args.node.transport()?;
    let settings = StackSettings::default();
    let mut node = Node {
        config,
        generation: args.generation,
        resume: args.resume,
        shadow_cycles: args.shadow_cycles,
        inject: args.inject_fault,
        announcement: None,
        stage: None,
        predecessor: None,
        earlier: VecDeque::with_capacity(RECENT),
        recent: VecDeque::with_capacity(RECENT),
        last_seq: None,
        waited: 0,
        rejected: 0,
    };
    // Every port before a swap's announcement: in lockstep the simulator waits for it before
    // the swap's first cycle, which this observer then receives, and the MPC has it by then.
    let mut estimates = transport.outbox::<Estimate>(&settings).map_err(Fault::transport)?;
    let mut predecessors = transport.inbox::<Estimate>(&settings).map_err(Fault::transport)?;
    let mut measurements = transport.inbox::<Measurement>(&settings).map_err(Fault::transport)?;
    match saved {
        Some((e, Some(at))) => node.start_from(&e, &at)?,
        Some((e, None)) => node.offer_predecessor(&e),
        None => {}
    }
    node.announce(&mut estimates)?;
    let waiter = args.node.waiter()?;
    while !shutdown.requested() {
        measurements.update_connections().map_err(Fault::transport)?;
        estimates.update_connections().map_err(Fault::transport)?;
        waiter.wait(&[&measurements], POLL).map_err(Fault::transport)?;
        let mut fresh = Vec::new();
        measurements.drain(|m| fresh.push(*m)).map_err(Fault::transport)?;
        // After the measurements: an estimate of the cycle before a measurement was sent
        // before it, so it is here for a swap's re-alignment at its take-over cycle.
        predecessors.drain(|e| node.offer_predecessor(e)).map_err(Fault::transport)?;
        for mut m in fresh {
            m.header.stamps.observer_received_ns = monotonic_ns();
            let Some(mut e) = node.accept(m)? else { continue };
            node.announce(&mut estimates)?;
            e.header.stamps.estimate_published_ns = monotonic_ns();
            e.rejected_inputs += node.rejected;
            let fault = node.judge(&mut e);
            estimates.send(|out| *out = e).map_err(Fault::transport)?;
            if let Some(why) = fault {
                return Err(Fault::Runtime(format!("generation {} {why}; the swap is abandoned", node.generation)));
            }
        }
    }
    if node.rejected > 0 {
        eprintln!("observer: {} measurements rejected (invalid or of an old cycle)", node.rejected);
    }
    Ok(())
}

impl Node {
    /// Keeps the newest estimate in charge of an older generation (the observer being
    /// replaced): a restart resumes from it, a swap's shadow re-aligns with it.
    fn offer_predecessor(&mut self, e: &Estimate) {
        if !(self.resume && e.in_charge() && e.header.generation < self.generation) {
            return;
        }
        if self.predecessor.is_none_or(|p| e.header.seq >= p.header.seq) {
            self.predecessor = Some(*e);
        }
        if self.earlier.len() == RECENT {
            self.earlier.pop_front();
        }
        self.earlier.push_back(*e);
    }

    /// Takes measurement `m`; returns the estimate to publish for it, if any.
    /// An invalid measurement (`Sample::validate`: NaN, Inf, out of range, a foreign layout,
    /// unknown flags; angles are continuous, see `eddy_shared_types::validate::ANGLE_RAD`)
    /// or one of an old cycle is counted and dropped before it reaches the observer, which
    /// keeps its last good state; the cycle's real measurement is still to come.
    fn accept(&mut self, m: Measurement) -> Result<Option<Estimate>, Fault> {
        if m.validate().is_err() || self.last_seq.is_some_and(|s| m.header.seq <= s) {
            self.rejected += 1;
            return Ok(None); // garbage, or a repeated or old cycle: never processed twice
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
        if stage.takeover() == Some(m.header.seq) {
            self.realign(m.header.seq)?;
        }
        Ok(Some(self.stage.as_mut().expect("started").process(&m)))
    }

    /// At the take-over cycle `seq`: re-aligns the shadow with the estimate in charge of the
    /// cycle before, at its measurement; without them it takes over from its own state.
    fn realign(&mut self, seq: u64) -> Result<(), Fault> {
        let stage = self.stage.as_mut().expect("started");
        let previous = self.earlier.iter().rev().find(|p| p.header.seq + 1 == seq);
        let Some((p, at)) =
            previous.and_then(|p| self.recent.iter().find(|m| m.header.seq == p.header.seq).map(|m| (*p, *m)))
        else {
            eprintln!("observer: generation {}: no estimate in charge of cycle {} to re-align with; taking over from its own state", self.generation, seq.saturating_sub(1));
            return Ok(());
        };
        stage.realign(&p, &at).map_err(|e| {
            Fault::Runtime(format!(
                "generation {}: re-aligning at cycle {seq}: {e}; the swap is abandoned",
                self.generation
            ))
        })
    }

    /// Starts the observer: fresh, or resumed from the predecessor at the measurement of its
    /// cycle. Returns false while a resume still waits for that pair.
    fn start(&mut self) -> Result<bool, Fault> {
        let observer = self.config.observer.clone();
        self.waited += 1;
        let patient = self.waited < RESUME_PATIENCE;
        let matched =
            self.predecessor.and_then(|p| self.recent.iter().find(|m| m.header.seq == p.header.seq).map(|m| (p, *m)));
        let stage = if let (true, Some((p, at))) = (self.resume, matched) {
            self.start_from(&p, &at)?;
            return Ok(true);
        } else if self.resume && patient {
            return Ok(false);
        } else if self.shadow_cycles.is_some() {
            return Err(Fault::Runtime(format!("generation {}: no estimate of the observer in charge with its measurement to resume from; the swap is abandoned", self.generation)));
        } else if let (true, Some(p), Some(at)) = (self.resume, self.predecessor, self.recent.back().copied()) {
            // The predecessor's cycle is out of reach: continue its state from the newest cycle.
            eprintln!(
                "observer: resuming generation {}'s estimate of cycle {} at cycle {}",
                p.header.generation, p.header.seq, at.header.seq
            );
            self.last_seq = at.header.seq.checked_sub(1);
            ObserverStage::resume(observer, self.generation, &p, &at)
        } else {
            if self.resume {
                eprintln!("observer: no estimate of an older generation to resume from; starting fresh");
            }
            ObserverStage::new(observer, self.generation)
        };
        self.stage = Some(stage.map_err(|e| Fault::Config(format!("observer: {e}")))?);
        Ok(true)
    }

    /// Resumes from the predecessor's estimate `p` at the measurement of its cycle, `at`: at
    /// once for a restart, in shadow with its announcement pending for a swap.
    fn start_from(&mut self, p: &Estimate, at: &Measurement) -> Result<(), Fault> {
        let observer = self.config.observer.clone();
        let stage = match self.shadow_cycles {
            Some(n) => ObserverStage::shadow(observer, self.generation, p, at, n),
            None => ObserverStage::resume(observer, self.generation, p, at),
        };
        let stage = stage.map_err(|e| Fault::Config(format!("observer: {e}")))?;
        self.announcement = stage.announcement();
        self.last_seq = Some(at.header.seq);
        self.stage = Some(stage);
        Ok(())
    }

    /// Publishes the pending announcement of a shadow, once.
    fn announce(&mut self, estimates: &mut Outbox<Estimate>) -> Result<(), Fault> {
        if let Some(a) = self.announcement.take() {
            eprintln!("observer: generation {} in shadow, taking over at cycle {}", self.generation, a.header.seq);
            estimates.send(|out| *out = a).map_err(Fault::transport)?;
        }
        Ok(())
    }

    /// Judges a shadow estimate (after the fault `--inject-fault shadow` puts in): an invalid
    /// one is replaced by the abandonment, and the reason returned.
    fn judge(&self, e: &mut Estimate) -> Option<String> {
        if e.in_charge() {
            return None;
        }
        if self.inject == Some(InjectedFault::Shadow) {
            e.d_hat = [f64::NAN; 6];
        }
        let why = shadow_fault(e)?;
        *e = Estimate {
            header: e.header,
            kind: e.kind,
            flags: Estimate::SHADOW | Estimate::ABANDON,
            ..Estimate::default()
        };
        Some(why)
    }
}
