//! The realtime stack under CPU pressure: a realtime `eddy up` next to a CPU hog on every core
//! (busy threads of this process, at the default time-sharing priority), once with the default
//! launch (SCHED_OTHER) and once with the services at SCHED_FIFO with mlockall, alternating
//! `--repeat` times. For each run it prints the deadline misses and failsafe cycles
//! (`run.json`), the full cycle's p99 and max and the MPC's compute max (`latency.json`), the
//! cycles the MPC cut at its time budget (`metrics.json`) and the policy the MPC really ran
//! with (`run.json`'s `realtime`: SCHED_FIFO needs the limits of docs/realtime.md):
//!
//! ```sh
//! cargo build --release -p eddy-cli
//! cargo run --release -p eddy-bench --bin stress_realtime [-- --duration 60 --repeat 1]
//! ```
//!
//! It runs the `eddy` binary next to its own executable (target/release/eddy).

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::{bail, Context};
use clap::Parser;
use eddy_bench::eddy;
use serde_json::Value;

/// A realtime stack beside a CPU hog on every core, with and without SCHED_FIFO.
#[derive(Parser)]
struct Args {
    /// Mission time of each run (s)
    #[arg(long, default_value_t = 60.0)]
    duration: f64,
    /// Pairs of runs (SCHED_OTHER, SCHED_FIFO)
    #[arg(long, default_value_t = 1)]
    repeat: u32,
    /// Scratch directory for the runs' results
    #[arg(long, default_value = "out/bench/stress_realtime")]
    out: PathBuf,
}

/// The variants: name, launch file.
const VARIANTS: [(&str, &str); 2] = [
    ("SCHED_OTHER", ""),
    (
        "SCHED_FIFO",
        "[processes.simulator]\nsched = \"fifo\"\npriority = 70\nmlockall = true\n\
         [processes.observer]\nsched = \"fifo\"\npriority = 60\nmlockall = true\n\
         [processes.mpc]\nsched = \"fifo\"\npriority = 60\nmlockall = true\n",
    ),
];

/// Busy threads, one per core, until dropped.
struct Hog {
    stop: Arc<AtomicBool>,
    threads: Vec<std::thread::JoinHandle<()>>,
}

impl Hog {
    fn start() -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let threads = (0..cores)
            .map(|_| {
                let stop = Arc::clone(&stop);
                std::thread::spawn(move || {
                    let mut x = 1u64;
                    while !stop.load(Ordering::Relaxed) {
                        for _ in 0..10_000 {
                            x = std::hint::black_box(x.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1));
                        }
                    }
                })
            })
            .collect();
        Self { stop, threads }
    }
}

impl Drop for Hog {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

fn json(path: &Path) -> anyhow::Result<Value> {
    let text = fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| path.display().to_string())
}

/// One realtime run beside the hog; returns its line.
fn run(args: &Args, name: &str, launch: &Path, dir: &Path, run: &str) -> anyhow::Result<String> {
    let hog = Hog::start();
    let status = Command::new(eddy()?)
        .args(["up", "--mode", "realtime", "--duration", &args.duration.to_string(), "--run", run, "--force"])
        .arg("--launch")
        .arg(launch)
        .arg("--out")
        .arg(dir)
        .stdout(Stdio::null())
        .status()?;
    drop(hog);
    if !status.success() {
        bail!("eddy up ({name}) failed: {status}");
    }
    let (file, latency, metrics) =
        (json(&dir.join("run.json"))?, json(&dir.join("latency.json"))?, json(&dir.join("metrics.json"))?);
    let cycle = &latency["stages"]["cycle"];
    let applied = &file["realtime"]["mpc"]["applied"];
    Ok(format!(
        "{name}: {} cycles, {} missed deadlines, {} failsafe cycles (latency tool: {} misses, {} lost); \
         cycle p99 {:.2} ms, max {:.2} ms; MPC compute max {:.2} ms, {} cycles cut at its budget; \
         the MPC ran {} priority {}",
        file["steps"],
        file["missed_deadlines"],
        file["failsafe_cycles"],
        latency["misses"],
        latency["lost_samples"],
        cycle["p99_us"].as_f64().unwrap_or(f64::NAN) / 1e3,
        cycle["max_us"].as_f64().unwrap_or(f64::NAN) / 1e3,
        latency["stages"]["mpc_compute"]["max_us"].as_f64().unwrap_or(f64::NAN) / 1e3,
        metrics["mpc_budget_cycles"],
        applied["sched"],
        applied["priority"],
    ))
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    for i in 0..args.repeat {
        for (k, (name, text)) in VARIANTS.iter().enumerate() {
            let launch = args.out.join(format!("launch-{k}.toml"));
            fs::write(&launch, text)?;
            let dir = args.out.join(format!("run-{k}"));
            let name_of_run = format!("stress-{}-{k}-{i}", std::process::id() % 10_000);
            println!("pair {i}, {}", run(&args, name, &launch, &dir, &name_of_run)?);
        }
    }
    Ok(())
}
