//! `eddy latency`: records the latency of every stage of a running stack, and shows a saved
//! report again. The logic (stages, recorder, report, .hgrm files) is the `eddy-latency` crate;
//! this module only talks to the run, writes the files, prints and plots.

use std::fs;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{anyhow, Context};
use eddy_ipc::{RunName, StackSettings, Transport, Waiter};
use eddy_latency::{hgrm, Provenance, Recorder, Recording, Report, Stage};
use eddy_runtime::{Shutdown, POLL};
use eddy_shared_types::{Command, Cycle, Measurement};

use crate::exit::{self, Failure};
use crate::output;
use crate::plot::{self, Line};

/// The commit this binary was built from.
pub const GIT_COMMIT: &str = env!("EDDY_GIT_COMMIT");

/// Values in the .hgrm files are µs; the histograms hold ns.
const NS_PER_US: f64 = 1e3;

/// Measure the latency of every stage of a running stack.
///
/// `eddy latency --run NAME --out DIR` attaches to run NAME (`eddy up` launches it by
/// default), matches each cycle's samples by sequence number and records, from the
/// CLOCK_MONOTONIC stamps in their headers, into one HdrHistogram per stage (1 µs to 60 s,
/// 3 significant digits):
///   sim_to_observer    measurement published → observer received it
///   observer_compute   observer received → estimate published
///   observer_to_mpc    estimate published → MPC had both inputs of the cycle
///   mpc_compute        MPC had both inputs → command published
///   mpc_to_sim         command published → simulator received it
///   cycle              measurement published → command received by the simulator
/// A cycle over --budget-ms, or one the simulator flagged as missed, is a deadline miss,
/// reported as it happens; lost, duplicated, out-of-order and invalid samples are counted.
/// It records until SIGTERM / SIGINT or until the run's simulator is gone, then writes into
/// DIR: latency.json, latency-<stage>.hgrm (HdrHistogram's percentile-distribution text, for
/// its plotting tools), latency.png (percentile curves with the budget line), and prints a
/// summary table. The simulator must count it among its --subscribers.
///
/// `eddy latency report DIR` prints and plots a saved report again.
#[derive(Debug, clap::Args)]
#[command(verbatim_doc_comment, args_conflicts_with_subcommands = true, subcommand_negates_reqs = true, after_long_help = exit::help())]
pub struct LatencyArgs {
    #[command(subcommand)]
    saved: Option<Saved>,
    /// The run to attach to, [a-z0-9-], at most 20 characters
    #[arg(long, value_name = "NAME", required = true, value_parser = RunName::new)]
    run: Option<RunName>,
    /// Directory for the report (created if missing; usually the run's output directory)
    #[arg(long, value_name = "DIR", required = true)]
    out: Option<PathBuf>,
    /// A cycle longer than this is a deadline miss (ms), > 0
    #[arg(long, value_name = "MS", default_value_t = 50.0, value_parser = crate::parse::positive("ms"))]
    budget_ms: f64,
    /// Hash of the run's configuration, recorded in latency.json [default: none]
    #[arg(long, value_name = "HASH")]
    config_hash: Option<String>,
    /// Pin this process to one CPU core (index) [default: unpinned]
    #[arg(long)]
    cpu: Option<usize>,
}

#[derive(Debug, clap::Subcommand)]
enum Saved {
    /// Print and plot a saved report again (DIR/latency.json and its .hgrm files)
    Report(ReportArgs),
}

#[derive(Debug, clap::Args)]
#[command(after_long_help = exit::help())]
struct ReportArgs {
    /// The directory `eddy latency` wrote its report into
    dir: PathBuf,
    /// Exit with code 1 if the run broke its budget: a missed deadline, or a worst cycle
    /// longer than the budget
    #[arg(long)]
    fail_over_budget: bool,
}

pub fn run(args: &LatencyArgs) -> Result<(), Failure> {
    match (&args.saved, &args.run, &args.out) {
        (Some(Saved::Report(saved)), _, _) => report(saved),
        (None, Some(run), Some(out)) => record(args, run, out),
        _ => unreachable!("clap requires --run and --out without a subcommand"),
    }
}

fn report(args: &ReportArgs) -> Result<(), Failure> {
    let report = show(&args.dir)?;
    if args.fail_over_budget && report.over_budget() {
        let worst = report.worst.as_ref().map_or(0.0, |w| w.us / 1e3);
        return Err(anyhow!(
            "over budget: {} missed deadlines, worst cycle {worst:.3} ms, budget {} ms",
            report.misses,
            report.budget_ms
        )
        .into());
    }
    Ok(())
}

fn record(args: &LatencyArgs, run: &RunName, out: &Path) -> Result<(), Failure> {
    let shutdown = Shutdown::install().map_err(anyhow::Error::from)?;
    eddy_runtime::pin(args.cpu).map_err(|e| Failure::usage(e.into()))?;
    fs::create_dir_all(out)
        .with_context(|| format!("--out {}: cannot create the output directory", out.display()))
        .map_err(Failure::output_dir)?;
    let recording = listen(run, (args.budget_ms * 1e6) as u64, &shutdown)?;
    let provenance =
        Provenance { git_commit: GIT_COMMIT.to_owned(), config_hash: args.config_hash.clone(), run: run.to_string() };
    write(out, &Report::new(&recording, args.budget_ms, provenance), &recording)?;
    show(out)?;
    Ok(())
}

/// The run's samples, until a signal or until its simulator is gone.
fn listen(run: &RunName, budget_ns: u64, shutdown: &Shutdown) -> anyhow::Result<Recording> {
    let transport = Transport::new(run)?;
    let settings = StackSettings::default();
    // The simulator starts once its measurement subscribers are there, so the other inboxes are
    // opened first: they are connected before the first cycle.
    let mut cycles = transport.listener_inbox::<Cycle>(&settings)?;
    let mut commands = transport.listener_inbox::<Command>(&settings)?;
    let mut measurements = transport.listener_inbox::<Measurement>(&settings)?;
    let waiter = Waiter::new()?;
    let mut recorder = Recorder::new(budget_ns);
    let mut live = Live::default();
    let mut simulator_seen = false;
    eprintln!("eddy latency: recording run {run}");
    loop {
        cycles.update_connections()?;
        commands.update_connections()?;
        measurements.update_connections()?;
        // One wake-up per cycle: the simulator sends a cycle's record after its measurement
        // and command, so those are in their buffers by then (4 deep, ample for one cycle).
        if waiter.wait(&[&cycles], POLL)?.is_empty() {
            transport.cleanup_dead_nodes(); // a killed simulator's ports go, so it is seen gone
        }
        // Checked before draining: whatever the simulator sent before it left is drained below.
        let gone = simulator_seen && cycles.publishers() == 0;
        simulator_seen |= cycles.publishers() > 0;
        measurements.drain(|m| recorder.measurement(m))?;
        commands.drain(|c| recorder.command(c))?;
        cycles.drain(|c| recorder.cycle(c))?;
        live.update(&recorder);
        if gone || shutdown.requested() {
            return Ok(recorder.finish());
        }
    }
}

/// Reports new deadline misses on stderr as they happen, at most once a second.
#[derive(Default)]
struct Live {
    shown: u64,
    at: Option<Instant>,
}

impl Live {
    fn update(&mut self, recorder: &Recorder) {
        let misses = recorder.misses();
        if misses > self.shown && self.at.is_none_or(|t| t.elapsed() >= Duration::from_secs(1)) {
            eprintln!("eddy latency: {misses} deadline misses in {} cycles", recorder.cycles());
            self.shown = misses;
            self.at = Some(Instant::now());
        }
    }
}

fn hgrm_path(dir: &Path, stage: Stage) -> PathBuf {
    dir.join(format!("latency-{}.hgrm", stage.name()))
}

/// latency.json and one .hgrm file per stage.
fn write(dir: &Path, report: &Report, recording: &Recording) -> anyhow::Result<()> {
    output::write_json(&dir.join("latency.json"), report)?;
    for (&stage, histogram) in Stage::ALL.iter().zip(&recording.histograms) {
        let path = hgrm_path(dir, stage);
        fs::write(&path, hgrm::write(histogram, NS_PER_US))
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}

/// Reads the report in `dir` back, prints its table and draws latency.png from its files.
fn show(dir: &Path) -> anyhow::Result<Report> {
    let read = |path: PathBuf| fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()));
    let report: Report = serde_json::from_str(&read(dir.join("latency.json"))?).context("latency.json")?;
    let mut lines = Vec::new();
    for stage in Stage::ALL {
        let path = hgrm_path(dir, stage);
        let distribution = hgrm::parse(&read(path.clone())?).with_context(|| path.display().to_string())?;
        let points =
            distribution.rows.iter().filter(|r| r.percentile < 1.0 && r.value > 0.0).map(|r| (r.inverse(), r.value));
        lines.push(Line { label: stage.name(), points: points.collect() });
    }
    print!("{}", report.table());
    let title =
        format!("latency per stage — run {} ({}, {} cycles)", report.provenance.run, report.mode, report.cycles);
    let budget = format!("budget {} ms", report.budget_ms);
    let png = dir.join("latency.png");
    plot::png(&png, (1200, 800), |area| plot::percentiles(area, &title, &lines, (&budget, report.budget_ms * 1e3)))?;
    println!("wrote {}", png.display());
    Ok(report)
}
