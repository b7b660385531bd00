//! The cost of one iceoryx2 hop and of the stack's three-process ring, beside a
//! Unix-domain-socket baseline doing the same exchange of the same samples, pinned and
//! unpinned, all measured in one run:
//!
//! ```sh
//! cargo run --release -p eddy-bench --bin ipc_hops [-- --rounds 20000 --out out/bench/ipc_hops.json]
//! ```
//!
//! Each variant re-runs this binary as its child processes (the role in `EDDY_BENCH_ROLE`),
//! sends `--rounds` laps (after a warm-up) one at a time, prints p50 / p99 / max and the
//! ratios, and writes everything as JSON.

use std::env;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Child, Command};

use anyhow::{anyhow, Context};
use clap::Parser;
use eddy_bench::link::{self, Kind};
use eddy_bench::measure::{self, Laps};
use eddy_bench::topology::{Role, Topology};
use eddy_ipc::{remove_run_files, RunName};
use serde::Serialize;

const ROLE_VAR: &str = "EDDY_BENCH_ROLE";
const TRANSPORT_VAR: &str = "EDDY_BENCH_TRANSPORT";
const TOPOLOGY_VAR: &str = "EDDY_BENCH_TOPOLOGY";
const RUN_VAR: &str = "EDDY_BENCH_RUN";
const DIR_VAR: &str = "EDDY_BENCH_DIR";
const CPU_VAR: &str = "EDDY_BENCH_CPU";

/// Benchmark one iceoryx2 hop and the three-process ring against Unix-domain sockets.
#[derive(Parser)]
struct Args {
    /// Laps recorded per variant, after the warm-up
    #[arg(long, default_value_t = 20_000)]
    rounds: u64,
    /// Where to write the results as JSON
    #[arg(long, default_value = "out/bench/ipc_hops.json")]
    out: PathBuf,
}

#[derive(Clone, Copy, Debug)]
struct Variant {
    kind: Kind,
    topology: Topology,
    pinned: bool,
}

#[derive(Serialize)]
struct Measured {
    transport: &'static str,
    topology: &'static str,
    pinned: bool,
    #[serde(flatten)]
    laps: Laps,
}

/// `a / b` of p50, p99 and max.
#[derive(Serialize)]
struct Ratio {
    of: String,
    p50: f64,
    p99: f64,
    max: f64,
}

impl Ratio {
    fn new(of: String, a: &Laps, b: &Laps) -> Self {
        Self { of, p50: a.p50_us / b.p50_us, p99: a.p99_us / b.p99_us, max: a.max_us / b.max_us }
    }
}

#[derive(Serialize)]
struct Results {
    rounds: u64,
    warmup: u64,
    cores: usize,
    measured: Vec<Measured>,
    /// iceoryx2 / uds per topology and pinning.
    iceoryx2_over_uds: Vec<Ratio>,
    /// pinned / unpinned per transport and topology.
    pinned_over_unpinned: Vec<Ratio>,
}

fn main() -> anyhow::Result<()> {
    if let Ok(role) = env::var(ROLE_VAR) {
        return child(&role);
    }
    let args = Args::parse();
    let cores = std::thread::available_parallelism()?.get();
    let mut measured = Vec::new();
    for (index, variant) in variants().into_iter().enumerate() {
        let laps = run(variant, index, args.rounds, cores).with_context(|| format!("{variant:?}"))?;
        measured.push((variant, laps));
    }
    let results = summarise(&measured, args.rounds, cores);
    print(&results);
    write(&args.out, &results)
}

/// Every combination, the two transports of a pair run back to back.
fn variants() -> Vec<Variant> {
    let mut all = Vec::new();
    for pinned in [false, true] {
        for topology in Topology::ALL {
            all.extend(Kind::ALL.map(|kind| Variant { kind, topology, pinned }));
        }
    }
    all
}

/// The files of one variant's run (iceoryx2's and the sockets'), removed on drop.
struct Place {
    run: RunName,
    dir: PathBuf,
}

impl Drop for Place {
    fn drop(&mut self) {
        let _ = remove_run_files(&self.run);
        let _ = fs::remove_dir_all(&self.dir);
    }
}

/// The children of one variant, killed on drop unless they exited.
struct Children(Vec<Child>);

impl Drop for Children {
    fn drop(&mut self) {
        for child in &mut self.0 {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// Starts the children of `v`, measures its laps on a thread of its own (so that pinning it
/// leaves this one alone) and checks that the children finished cleanly.
fn run(v: Variant, index: usize, rounds: u64, cores: usize) -> anyhow::Result<Laps> {
    let run = RunName::new(&format!("bench-{}-{index}", std::process::id()))?;
    let place = Place { dir: env::temp_dir().join(format!("eddy-{run}")), run };
    remove_run_files(&place.run)?;
    fs::create_dir_all(&place.dir)?;
    let cpu = |i: usize| v.pinned.then_some(i % cores);
    let mut children = Children(Vec::new());
    for (i, role) in v.topology.roles().iter().enumerate().skip(1) {
        let mut command = Command::new(env::current_exe()?);
        command.env(ROLE_VAR, role.name()).env(TRANSPORT_VAR, v.kind.name()).env(TOPOLOGY_VAR, v.topology.name());
        command.env(RUN_VAR, place.run.as_str()).env(DIR_VAR, &place.dir);
        if let Some(cpu) = cpu(i) {
            command.env(CPU_VAR, cpu.to_string());
        }
        children.0.push(command.spawn()?);
    }
    let laps = std::thread::scope(|s| {
        s.spawn(|| {
            eddy_runtime::pin(cpu(0)).map_err(|e| anyhow!("{e}"))?;
            let mut link = link::open(v.kind, Role::Simulator, v.topology, &place.run, &place.dir)?;
            measure::laps(&mut *link, v.topology, rounds)
        })
        .join()
        .map_err(|_| anyhow!("the measuring thread panicked"))?
    })?;
    for child in &mut children.0 {
        let status = child.wait()?;
        anyhow::ensure!(status.success(), "a child failed: {status}");
    }
    Ok(laps)
}

/// A child process: its role's link, passing samples on until the stop sample.
fn child(role: &str) -> anyhow::Result<()> {
    let var = |name: &str| env::var(name).with_context(|| format!("{name} not set"));
    let role = Role::child(role).ok_or_else(|| anyhow!("unknown role {role:?}"))?;
    let kind = Kind::parse(&var(TRANSPORT_VAR)?).ok_or_else(|| anyhow!("unknown transport"))?;
    let topology = Topology::parse(&var(TOPOLOGY_VAR)?).ok_or_else(|| anyhow!("unknown topology"))?;
    let run = RunName::new(&var(RUN_VAR)?)?;
    let cpu = env::var(CPU_VAR).ok().map(|c| c.parse()).transpose()?;
    eddy_runtime::pin(cpu).map_err(|e| anyhow!("{e}"))?;
    let mut link = link::open(kind, role, topology, &run, Path::new(&var(DIR_VAR)?))?;
    measure::pass_on(&mut *link, role)
}

fn summarise(measured: &[(Variant, Laps)], rounds: u64, cores: usize) -> Results {
    let find = |kind: Kind, topology: Topology, pinned: bool| {
        let (_, laps) = measured
            .iter()
            .find(|(v, _)| (v.kind, v.topology, v.pinned) == (kind, topology, pinned))
            .expect("every variant ran");
        laps
    };
    let pinning = |pinned: bool| if pinned { "pinned" } else { "unpinned" };
    let mut iceoryx2_over_uds = Vec::new();
    let mut pinned_over_unpinned = Vec::new();
    for topology in Topology::ALL {
        for pinned in [false, true] {
            let of = format!("{} {}", topology.name(), pinning(pinned));
            iceoryx2_over_uds.push(Ratio::new(
                of,
                find(Kind::Iceoryx2, topology, pinned),
                find(Kind::Uds, topology, pinned),
            ));
        }
        for kind in Kind::ALL {
            let of = format!("{} {}", kind.name(), topology.name());
            pinned_over_unpinned.push(Ratio::new(of, find(kind, topology, true), find(kind, topology, false)));
        }
    }
    Results {
        rounds,
        warmup: measure::WARMUP,
        cores,
        measured: measured
            .iter()
            .map(|&(v, laps)| Measured {
                transport: v.kind.name(),
                topology: v.topology.name(),
                pinned: v.pinned,
                laps,
            })
            .collect(),
        iceoryx2_over_uds,
        pinned_over_unpinned,
    }
}

fn print(r: &Results) {
    println!("ipc_hops: {} laps per variant after {} warm-up laps, {} cores", r.rounds, r.warmup, r.cores);
    println!(
        "hop = measurement published → received one process further; ring = simulator → observer → MPC → simulator\n"
    );
    println!(
        "{:<10}{:<6}{:<10}{:>10}{:>10}{:>10}{:>6}",
        "transport", "laps", "pinning", "p50 µs", "p99 µs", "max µs", "lost"
    );
    for m in &r.measured {
        let pinning = if m.pinned { "pinned" } else { "unpinned" };
        let l = &m.laps;
        println!(
            "{:<10}{:<6}{:<10}{:>10.1}{:>10.1}{:>10.1}{:>6}",
            m.transport, m.topology, pinning, l.p50_us, l.p99_us, l.max_us, l.lost
        );
    }
    for (title, ratios) in [("iceoryx2 / uds", &r.iceoryx2_over_uds), ("pinned / unpinned", &r.pinned_over_unpinned)] {
        println!("\n{:<26}{:>8}{:>8}{:>8}", title, "p50", "p99", "max");
        for ratio in ratios {
            println!("{:<26}{:>8.2}{:>8.2}{:>8.2}", ratio.of, ratio.p50, ratio.p99, ratio.max);
        }
    }
}

fn write(path: &Path, results: &Results) -> anyhow::Result<()> {
    if let Some(dir) = path.parent() {
        fs::create_dir_all(dir)?;
    }
    fs::write(path, serde_json::to_string_pretty(results)? + "\n")
        .with_context(|| format!("cannot write {}", path.display()))?;
    println!("\nwrote {}", path.display());
    Ok(())
}
