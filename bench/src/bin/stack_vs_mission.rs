//! The price of running the controller as separate processes: the same lockstep mission
//! through the stack (`eddy up --mode lockstep`) and in one process (`eddy mission`), timed
//! back to back in one run, reported as ratios, and checked to give byte-identical telemetry.
//! The stack runs twice per pair: with the default blocking waits and with `wait = "spin"` for
//! the three services (the latency tool blocks in both):
//!
//! ```sh
//! cargo build --release -p eddy-cli
//! cargo run --release -p eddy-bench --bin stack_vs_mission [-- --scenario vortex --duration 2500 --repeat 2]
//! ```
//!
//! It runs the `eddy` binary next to its own executable (target/release/eddy).

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use anyhow::{bail, Context};
use clap::Parser;

/// Time a lockstep mission through the stack against the same mission in one process.
#[derive(Parser)]
struct Args {
    #[arg(long, default_value = "vortex")]
    scenario: String,
    #[arg(long, default_value = "fteso-mpc")]
    controller: String,
    /// Mission time limit (s)
    #[arg(long, default_value_t = 2500.0)]
    duration: f64,
    /// Pairs of runs; the best of each kind is compared
    #[arg(long, default_value_t = 2)]
    repeat: u32,
    /// Scratch directory for the runs' results
    #[arg(long, default_value = "out/bench/stack_vs_mission")]
    out: PathBuf,
}

fn eddy() -> anyhow::Result<PathBuf> {
    let exe = std::env::current_exe()?;
    let path = exe.parent().context("no directory")?.join("eddy");
    if !path.exists() {
        bail!("{} not found: build it first with `cargo build --release -p eddy-cli`", path.display());
    }
    Ok(path)
}

/// Runs `eddy <verb> ... --out dir --force` and returns its wall time (s).
fn timed(args: &Args, verb: &[&str], dir: &Path) -> anyhow::Result<f64> {
    let duration = args.duration.to_string();
    let started = Instant::now();
    let status = Command::new(eddy()?)
        .args(verb)
        .args(["--scenario", &args.scenario, "--controller", &args.controller, "--duration", &duration, "--force", "--out"])
        .arg(dir)
        .stdout(std::process::Stdio::null())
        .status()?;
    let wall = started.elapsed().as_secs_f64();
    if !status.success() {
        bail!("eddy {} failed: {status}", verb.join(" "));
    }
    Ok(wall)
}

/// The launch file of the spinning stack.
const SPIN_LAUNCH: &str = "[processes.simulator]\nwait = \"spin\"\n[processes.observer]\nwait = \"spin\"\n[processes.mpc]\nwait = \"spin\"\n";

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let dirs = [args.out.join("mission"), args.out.join("stack"), args.out.join("stack-spin")];
    fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let spin_launch = args.out.join("spin.toml");
    fs::write(&spin_launch, SPIN_LAUNCH)?;
    let spin_launch = spin_launch.to_str().context("non-UTF-8 path")?;
    let mut best = [f64::INFINITY; 3];
    for i in 0..args.repeat {
        let run = |kind: &str| format!("bench-{}-{kind}{i}", std::process::id() % 10_000);
        let walls = [
            timed(&args, &["mission", "--quiet"], &dirs[0])?,
            timed(&args, &["up", "--mode", "lockstep", "--run", &run("b")], &dirs[1])?,
            timed(&args, &["up", "--mode", "lockstep", "--launch", spin_launch, "--run", &run("s")], &dirs[2])?,
        ];
        let [m, b, s] = walls;
        println!("pair {i}: eddy mission {m:.2} s, eddy up {b:.2} s (ratio {:.3}), spinning {s:.2} s (ratio {:.3})", b / m, s / m);
        for (best, wall) in best.iter_mut().zip(walls) {
            *best = best.min(wall);
        }
    }
    let mission = fs::read(dirs[0].join("timeseries.csv"))?;
    let same = |dir: &Path| -> anyhow::Result<&str> {
        Ok(if fs::read(dir.join("timeseries.csv"))? == mission { "byte-identical" } else { "DIFFERENT" })
    };
    let [m, b, s] = best;
    println!("{} / {}, {} s, best of {} (goal <= 1.10):", args.scenario, args.controller, args.duration, args.repeat);
    println!("  eddy mission {m:.2} s");
    println!("  eddy up, blocking waits {b:.2} s: stack / mission = {:.3}; timeseries.csv {}", b / m, same(&dirs[1])?);
    println!("  eddy up, spinning waits {s:.2} s: stack / mission = {:.3}; timeseries.csv {}", s / m, same(&dirs[2])?);
    Ok(())
}
