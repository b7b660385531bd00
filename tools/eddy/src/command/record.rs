//! `eddy record`: the stack's flight recorder, a read-only subscriber of a running stack. The
//! file's logic (JSON, schemas, events, the writer thread) is the `eddy-flight` crate; this
//! module only talks to the run.

use std::collections::{BTreeMap, VecDeque};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, Receiver};
use std::time::Duration;

use anyhow::{anyhow, Context};
use eddy_flight::{Entry, Event, EventKind, Events, Follow, Metadata, Recorder, Report};
use eddy_ipc::{RunName, StackSettings, Transport, Waiter};
use eddy_runtime::screen::Screen;
use eddy_runtime::{Shutdown, POLL};
use eddy_shared_types::{monotonic_ns, Command, Cycle, Estimate, Measurement};
use eddy_stack::TelemetryRow;

use crate::exit::{self, Failure};
use crate::flight;
use crate::supervisor::control::{self, Request, Status};

/// The nice value of the thread that receives the samples in a realtime run: off the cycle's
/// path, so on a loaded machine the stack's processes go first; its inboxes hold
/// `LISTENER_BUFFER` samples per publisher, seconds of a realtime flight. A lockstep run
/// (hundreds of cycles a second, that buffer a fraction of a second) keeps it at the default,
/// so no sample is lost.
const REALTIME_NICE: libc::c_int = 10;
/// The least time between two drains of the inboxes: in lockstep (thousands of cycles a
/// second) a batch of cycles per wake-up instead of a wake-up and a file read per cycle, well
/// inside the inboxes' `LISTENER_BUFFER`; in realtime (a cycle per 50 ms) no change.
const BATCH: Duration = Duration::from_millis(10);
/// How often the supervisor is asked for its processes' restarts.
const STATUS_EVERY: Duration = Duration::from_secs(1);
/// Cycle records kept for the telemetry rows' log times (rows trail the cycles by the
/// simulator's flush interval).
const CYCLES_KEPT: usize = 4096;

/// Record a running stack into flight.mcap (Foxglove, `eddy replay`).
///
/// `eddy record --run NAME --out DIR` attaches to run NAME (`eddy up` starts it unless
/// --record none) as one more read-only subscriber of its measurement, estimate, command and
/// cycle samples, follows the simulator's DIR/timeseries.csv for the telemetry rows, asks the
/// supervisor once a second for restarts, and writes DIR/flight.mcap until the run's
/// simulator is gone or SIGTERM / SIGINT:
///   /eddy/measurement, /eddy/estimate, /eddy/command, /eddy/cycle   every sample received
///   /eddy/telemetry   every timeseries.csv row, one number per column
///   /eddy/events      failsafe and fallback periods, observer generations, swaps, MPC cold
///                     starts, restarts (foxglove.Log: Foxglove's Log panel lists them)
/// each with a JSON Schema; log time: the CLOCK_MONOTONIC stamp of the stage that published
/// the sample; publish time: the simulated time; zstd chunks; the metadata of --metadata.
/// The file is written on a thread of its own at a lower priority behind a queue, so a slow
/// disk delays the file, never a cycle. Samples never received (gaps in the sequence
/// numbers), entries dropped from a full queue, failed writes and the writer's lag are
/// counted: printed at the end and written to --report.
#[derive(Debug, clap::Args)]
#[command(verbatim_doc_comment, after_long_help = exit::help())]
pub struct RecordArgs {
    /// The run to attach to, [a-z0-9-], at most 20 characters
    #[arg(long, value_name = "NAME", value_parser = RunName::new)]
    run: RunName,
    /// The run's output directory: timeseries.csv is read there, flight.mcap written
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// MCAP metadata, JSON: {record: {key: value}} [default: none]
    #[arg(long, value_name = "FILE.json")]
    metadata: Option<PathBuf>,
    /// Write the recorder's counts here as JSON (`eddy up` puts them into run.json)
    #[arg(long, value_name = "FILE.json")]
    report: Option<PathBuf>,
    /// Pin this process to one CPU core (index) [default: unpinned]
    #[arg(long)]
    cpu: Option<usize>,
    #[command(flatten)]
    rt: eddy_runtime::RtArgs,
}

pub fn run(args: &RecordArgs) -> Result<(), Failure> {
    let shutdown = Shutdown::install().map_err(anyhow::Error::from)?;
    eddy_runtime::pin(args.cpu).map_err(|e| Failure::usage(e.into()))?;
    args.rt.apply("recorder").map_err(|e| Failure::from(anyhow::Error::from(e)))?;

    let metadata = match &args.metadata {
        Some(path) => read_metadata(path).map_err(Failure::usage)?,
        None => Metadata::new(),
    };
    let recorder = flight::start(&args.out, &metadata)?;
    let report = listen(&args.run, &args.out, recorder, &shutdown)?;
    eprintln!("eddy record: {}", flight::summary(&report));
    if let Some(path) = &args.report {
        crate::output::write_json(path, &report)?;
    }
    Ok(())
}

fn read_metadata(path: &Path) -> anyhow::Result<Metadata> {
    let text = std::fs::read_to_string(path).with_context(|| format!("--metadata {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("--metadata {}", path.display()))
}

/// The run's samples, until a signal or until its simulator is gone; then the rows it left.
fn listen(run: &RunName, out: &Path, recorder: Recorder, shutdown: &Shutdown) -> anyhow::Result<Report> {
    let transport = Transport::new(run)?;
    let settings = StackSettings::listener();
    // The simulator starts once its measurement subscribers are there: the other inboxes are
    // opened first, so they are connected before the first cycle.
    let mut cycles = transport.inbox::<Cycle>(&settings)?;
    let mut commands = transport.inbox::<Command>(&settings)?;
    let mut estimates = transport.inbox::<Estimate>(&settings)?;
    let mut measurements = transport.inbox::<Measurement>(&settings)?;
    let waiter = Waiter::new()?;
    let mut tap = Tap::new(recorder, out);
    let statuses = watch_status(run.clone());
    let mut simulator_seen = false;
    loop {
        cycles.update_connections()?;
        commands.update_connections()?;
        estimates.update_connections()?;
        measurements.update_connections()?;
        if waiter.wait(&[&cycles], POLL)?.is_empty() {
            transport.cleanup_dead_nodes(); // a killed simulator's ports go, so it is seen gone
        }
        // Checked before draining: whatever the simulator sent before it left is drained below.
        let gone = simulator_seen && cycles.publishers() == 0;
        simulator_seen |= cycles.publishers() > 0;
        measurements.drain(|m| tap.measurement(m))?;
        estimates.drain(|e| tap.estimate(e))?;
        commands.drain(|c| tap.command(c))?;
        cycles.drain(|c| tap.cycle(c))?;
        tap.rows()?;
        for status in statuses.try_iter() {
            tap.status(&status);
        }
        if gone || shutdown.requested() {
            tap.rows()?; // the simulator flushed its last rows before it left
            return Ok(tap.finish());
        }
        std::thread::sleep(BATCH);
    }
}

/// Asks the supervisor for its status every [`STATUS_EVERY`], on a thread of its own (a
/// reply can take a while; the samples cannot wait).
fn watch_status(run: RunName) -> Receiver<Status> {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || loop {
        let status = control::request(&run, Request::Status).and_then(|v| Ok(serde_json::from_value(v)?));
        if let Ok(status) = status {
            if tx.send(status).is_err() {
                return;
            }
        }
        std::thread::sleep(STATUS_EVERY);
    });
    rx
}

/// What the recorder has seen of the run.
struct Tap {
    recorder: Recorder,
    rows: Follow,
    events: Events,
    found: Vec<Event>,
    /// The measurements' and cycle records' sequences, for the gaps: a sample out of sequence
    /// (old, or injected far ahead) is recorded but not followed.
    screens: [Screen; 2],
    lost: u64,
    /// Log times of the latest cycle records, by cycle, for their rows.
    cycle_ns: VecDeque<(u64, u64)>,
    /// The next row's cycle.
    row: u64,
    /// The newest measurement's cycle and time, for events found outside the samples.
    now: (u64, f64),
    restarts: BTreeMap<String, u32>,
    /// Whether this thread has taken [`REALTIME_NICE`].
    niced: bool,
}

impl Tap {
    fn new(recorder: Recorder, out: &Path) -> Self {
        Self {
            recorder,
            rows: Follow::new(out.join("timeseries.csv"), 1),
            events: Events::default(),
            found: Vec::new(),
            screens: Default::default(),
            lost: 0,
            cycle_ns: VecDeque::new(),
            row: 0,
            now: (0, 0.0),
            restarts: BTreeMap::new(),
            niced: false,
        }
    }

    /// Whether `seq` follows sequence `which` (0 measurements, 1 cycles), counting the cycles
    /// skipped before it (all before the first one seen); a sample the screen refuses is not.
    fn follows(&mut self, which: usize, seq: u64) -> bool {
        let screen = &mut self.screens[which];
        let (floor, resyncs) = (screen.floor(), screen.resyncs);
        if !screen.fresh(seq) {
            return false;
        }
        if screen.resyncs == resyncs {
            self.lost += floor.map_or(seq, |f| seq - f - 1);
        }
        screen.done(seq);
        true
    }

    fn measurement(&mut self, m: &Measurement) {
        if self.follows(0, m.header.seq) {
            self.now = (m.header.seq, m.header.sim_time_s);
        }
        self.recorder.record(Entry::Measurement(*m), monotonic_ns());
    }

    fn estimate(&mut self, e: &Estimate) {
        self.events.estimate(e, &mut self.found);
        self.recorder.record(Entry::Estimate(*e), monotonic_ns());
        self.flush_events(monotonic_ns());
    }

    fn command(&mut self, c: &Command) {
        self.events.command(c, &mut self.found);
        self.recorder.record(Entry::Command(*c), monotonic_ns());
        self.flush_events(monotonic_ns());
    }

    fn cycle(&mut self, c: &Cycle) {
        if !self.niced && c.has(Cycle::REALTIME) {
            self.niced = true;
            // SAFETY: a plain syscall; on Linux it sets this thread's nice value only.
            unsafe { libc::setpriority(libc::PRIO_PROCESS, 0, REALTIME_NICE) };
        }
        let now = monotonic_ns();
        if self.follows(1, c.header.seq) {
            let s = &c.header.stamps;
            let ns = [s.command_received_ns, s.measurement_published_ns, now].into_iter().find(|t| *t > 0);
            self.cycle_ns.push_back((c.header.seq, ns.unwrap_or(now)));
            if self.cycle_ns.len() > CYCLES_KEPT {
                self.cycle_ns.pop_front();
            }
        }
        self.recorder.record(Entry::Cycle(*c), now);
    }

    /// The rows the simulator has written since, each at its cycle record's log time.
    fn rows(&mut self) -> anyhow::Result<()> {
        for line in self.rows.lines().context("reading timeseries.csv")? {
            let k = self.row;
            self.row += 1;
            while self.cycle_ns.front().is_some_and(|(seq, _)| *seq < k) {
                self.cycle_ns.pop_front();
            }
            let ns = self.cycle_ns.front().filter(|(seq, _)| *seq == k).map_or_else(monotonic_ns, |(_, ns)| *ns);
            let t = match TelemetryRow::parse(&line) {
                Ok(row) => {
                    self.events.row(k, &row, &mut self.found);
                    row.t
                }
                Err(_) => self.now.1,
            };
            self.recorder.record(Entry::Telemetry { t, line }, ns);
            self.flush_events(ns);
        }
        Ok(())
    }

    /// Restart events: a process's restart count went up.
    fn status(&mut self, status: &Status) {
        for p in &status.processes {
            let before = self.restarts.insert(p.role.clone(), p.restarts).unwrap_or(0);
            if p.restarts > before {
                let (cycle, t) = self.now;
                let message = format!("the {} was restarted (restart {}; now {})", p.role, p.restarts, p.state);
                self.found.push(Event { cycle, t, kind: EventKind::Restart, message });
            }
        }
        self.flush_events(monotonic_ns());
    }

    fn flush_events(&mut self, ns: u64) {
        for event in self.found.drain(..) {
            self.recorder.record(Entry::Event(event), ns);
        }
    }

    fn finish(mut self) -> Report {
        self.events.finish(&mut self.found);
        self.flush_events(monotonic_ns());
        let mut report = self.recorder.finish();
        report.lost = self.lost;
        report.out_of_sequence = self.screens.iter().map(|s| s.old + s.ahead).sum();
        report.resyncs = self.screens.iter().map(|s| s.resyncs).sum();
        report
    }
}

/// `run.json` with the recorder's report (`report_file`) under `recorder`; a recorder that
/// left no report (it died) is said so there.
pub fn merge_report(run_json: &Path, report_file: &Path) -> anyhow::Result<()> {
    let text = std::fs::read_to_string(run_json).with_context(|| format!("reading {}", run_json.display()))?;
    let mut run: serde_json::Value = serde_json::from_str(&text).with_context(|| run_json.display().to_string())?;
    let report = match std::fs::read_to_string(report_file) {
        Ok(text) => serde_json::from_str(&text).context("the recorder's report")?,
        Err(e) => serde_json::json!({ "failed": format!("the recorder left no report ({e}): it did not finish") }),
    };
    let object = run.as_object_mut().ok_or_else(|| anyhow!("{} is not an object", run_json.display()))?;
    object.insert("recorder".into(), report);
    crate::output::write_json(run_json, &run)
}
