//! The price of running the controller as separate processes: the same lockstep mission
//! through the stack (`eddy up --mode lockstep`) and in one process (`eddy mission`), timed
//! back to back in one run, reported as a ratio, and checked to give byte-identical telemetry:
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

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let (mission_dir, stack_dir) = (args.out.join("mission"), args.out.join("stack"));
    let (mut best_mission, mut best_stack) = (f64::INFINITY, f64::INFINITY);
    for i in 0..args.repeat {
        let m = timed(&args, &["mission", "--quiet"], &mission_dir)?;
        let s = timed(&args, &["up", "--mode", "lockstep", "--run", &format!("bench-{}-{i}", std::process::id() % 10_000)], &stack_dir)?;
        println!("pair {i}: eddy mission {m:.2} s, eddy up --mode lockstep {s:.2} s, ratio {:.3}", s / m);
        best_mission = best_mission.min(m);
        best_stack = best_stack.min(s);
    }
    let same = fs::read(mission_dir.join("timeseries.csv"))? == fs::read(stack_dir.join("timeseries.csv"))?;
    println!(
        "{} / {}, {} s: best eddy mission {best_mission:.2} s, best eddy up {best_stack:.2} s, stack / mission = {:.3} (goal <= 1.10); timeseries.csv {}",
        args.scenario,
        args.controller,
        args.duration,
        best_stack / best_mission,
        if same { "byte-identical" } else { "DIFFERENT" }
    );
    Ok(())
}
