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
    /// observer publishes nothing more), in the text form of `estimate_text`
    #[arg(long, value_name = "FILE", requires = "resume")]
    pub resume_file: Option<std::path::PathBuf>,
}

/// An estimate as text, one field a line: `seq sim_time_s generation kind` then z1, z2, z3,
/// d_hat and d_hat_filter (six numbers each), then rejected_inputs; what `--resume-file` reads.
pub fn estimate_text(e: &Estimate) -> String {
    let six = |v: &[f64; 6]| v.iter().map(|x| format!("{x:e}")).collect::<Vec<_>>().join(" ");
    format!(
        "{} {:e} {} {}\n{}\n{}\n{}\n{}\n{}\n{}\n",
        e.header.seq,
        e.header.sim_time_s,
        e.header.generation,
        e.kind,
        six(&e.z1),
        six(&e.z2),
        six(&e.z3),
        six(&e.d_hat),
        six(&e.d_hat_filter),
        e.rejected_inputs
    )
}

/// Reads [`estimate_text`] back; every number must be finite. (Not `Sample::validate`: its
/// plausibility ranges are for sensor values, and an observer's state, e.g. an unwrapped
/// angle, may leave them while being what the predecessor published.)
pub fn parse_estimate(text: &str) -> Result<Estimate, String> {
    let mut words = text.split_whitespace();
    let mut next = |what: &str| words.next().ok_or_else(|| format!("{what} is missing"));
    let mut e = Estimate::default();
    e.header.seq = next("seq")?.parse().map_err(|err| format!("seq: {err}"))?;
    e.header.sim_time_s = next("sim_time_s")?.parse().map_err(|err| format!("sim_time_s: {err}"))?;
    e.header.generation = next("generation")?.parse().map_err(|err| format!("generation: {err}"))?;
    e.kind = next("kind")?.parse().map_err(|err| format!("kind: {err}"))?;
    for (name, v) in [("z1", &mut e.z1), ("z2", &mut e.z2), ("z3", &mut e.z3), ("d_hat", &mut e.d_hat), ("d_hat_filter", &mut e.d_hat_filter)] {
        for x in v.iter_mut() {
            *x = next(name)?.parse().map_err(|err| format!("{name}: {err}"))?;
        }
    }
    e.rejected_inputs = next("rejected_inputs")?.parse().map_err(|err| format!("rejected_inputs: {err}"))?;
    let numbers = [e.header.sim_time_s].into_iter().chain(e.z1).chain(e.z2).chain(e.z3).chain(e.d_hat).chain(e.d_hat_filter);
    if numbers.into_iter().any(|x| !x.is_finite()) {
        return Err("a value is not finite".to_owned());
    }
    Ok(e)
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
    /// Measurements seen while a `--resume` waited.
    waited: usize,
    /// Measurements refused before they reached the observer: invalid (`Sample::validate`:
    /// NaN, Inf, out of range, a foreign layout) or of a cycle already processed. Published
    /// in every estimate's `rejected_inputs`, with the observer's own count.
    rejected: u64,
}

fn run(args: &Args) -> Result<(), Fault> {
    let shutdown = Shutdown::install()?;
    let mut config = args.node.mission_config()?;
    if let Some(kind) = args.kind {
        config.observer.kind = kind;
    }
    config.observer.validate().map_err(|e| Fault::Config(e.to_string()))?;
    // Read before anything is opened: a bad file is a configuration error, nothing started.
    let saved = match &args.resume_file {
        Some(path) => {
            let text = std::fs::read_to_string(path).map_err(|e| Fault::Config(format!("--resume-file {}: {e}", path.display())))?;
            Some(parse_estimate(&text).map_err(|e| Fault::Config(format!("--resume-file {}: {e}", path.display())))?)
        }
        None => None,
    };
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
        waited: 0,
        rejected: 0,
    };
    if let Some(e) = &saved {
        node.offer_predecessor(e);
    }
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
                e.rejected_inputs += node.rejected;
                estimates.send(|out| *out = e).map_err(Fault::transport)?;
            }
        }
    }
    if node.rejected > 0 {
        eprintln!("observer: {} measurements rejected (invalid or of an old cycle)", node.rejected);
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
    /// A measurement of an old cycle is counted and dropped (NaN/Inf ones are counted by the
    /// observer stage, which holds its last good state); the observer
    /// keeps its last good state and the cycle's real measurement is still to come.
    fn accept(&mut self, m: Measurement) -> Result<Option<Estimate>, Fault> {
        if self.last_seq.is_some_and(|s| m.header.seq <= s) {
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
        Ok(Some(stage.process(&m)))
    }

    /// Starts the observer: fresh, or resumed from the predecessor at the measurement of its
    /// cycle. Returns false while a resume still waits for that pair.
    fn start(&mut self) -> Result<bool, Fault> {
        let observer = self.config.observer.clone();
        self.waited += 1;
        let patient = self.waited < RESUME_PATIENCE;
        let matched = self.predecessor.and_then(|p| self.recent.iter().find(|m| m.header.seq == p.header.seq).map(|m| (p, *m)));
        let stage = if let (true, Some((p, at))) = (self.resume, matched) {
            self.last_seq = Some(at.header.seq);
            ObserverStage::resume(observer, self.generation, &p, &at)
        } else if self.resume && patient {
            return Ok(false);
        } else if let (true, Some(p), Some(at)) = (self.resume, self.predecessor, self.recent.back().copied()) {
            // The predecessor's cycle is out of reach: continue its state from the newest cycle.
            eprintln!("observer: resuming generation {}'s estimate of cycle {} at cycle {}", p.header.generation, p.header.seq, at.header.seq);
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
}
