//! The cost of the flight recorder (issue 20): the same `eddy up` run with the recorder
//! (`--record mcap`) and without (`--record none`), alternating in one run on one host:
//! realtime runs compared by missed deadlines and the cycle's p99 (latency.json), lockstep runs
//! by wall time; and the size of flight.mcap per hour of flight.
//!
//! ```sh
//! cargo build --release -p eddy-cli
//! cargo run --release -p eddy-bench --bin recorder_cost [-- --realtime-s 60 --lockstep-s 300 --repeat 2]
//! ```
//!
//! It runs the `eddy` binary next to its own executable (target/release/eddy). Each ratio is
//! the median over the pairs of (with recorder) / (without).

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

use anyhow::{bail, Context};
use clap::Parser;
use eddy_bench::{eddy, median};
use serde_json::Value;

/// Time `eddy up` with and without the flight recorder, alternating.
#[derive(Parser)]
struct Args {
    #[arg(long, default_value = "vortex")]
    scenario: String,
    /// Simulated time of each realtime run (s); 0 skips them
    #[arg(long, default_value_t = 60.0)]
    realtime_s: f64,
    /// Simulated time of each lockstep run (s); 0 skips them
    #[arg(long, default_value_t = 300.0)]
    lockstep_s: f64,
    /// Pairs of runs of each mode
    #[arg(long, default_value_t = 2)]
    repeat: u32,
    /// Scratch directory for the runs' results
    #[arg(long, default_value = "out/bench/recorder_cost")]
    out: PathBuf,
}

/// One run's figures.
struct Figures {
    wall_s: f64,
    misses: u64,
    cycle_p99_us: f64,
    mcap_bytes: u64,
}

fn up(args: &Args, mode: &str, seconds: f64, record: &str, dir: &Path) -> anyhow::Result<Figures> {
    let started = Instant::now();
    let status = Command::new(eddy()?)
        .args(["up", "--quiet", "--force", "--scenario", &args.scenario, "--mode", mode, "--record", record])
        .args(["--duration", &seconds.to_string(), "--out"])
        .arg(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()?;
    let wall_s = started.elapsed().as_secs_f64();
    if !status.success() {
        bail!("eddy up --mode {mode} --record {record} failed: {status}");
    }
    let latency: Value = serde_json::from_str(&fs::read_to_string(dir.join("latency.json"))?)?;
    Ok(Figures {
        wall_s,
        misses: latency["misses"].as_u64().unwrap_or(u64::MAX),
        cycle_p99_us: latency["stages"]["cycle"]["p99_us"].as_f64().unwrap_or(f64::NAN),
        mcap_bytes: fs::metadata(dir.join("flight.mcap")).map_or(0, |m| m.len()),
    })
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    for (mode, seconds) in [("realtime", args.realtime_s), ("lockstep", args.lockstep_s)] {
        if seconds <= 0.0 {
            continue;
        }
        let (mut p99, mut wall) = (Vec::new(), Vec::new());
        for pair in 0..args.repeat {
            // Alternate which goes first, so neither always has the warmer caches.
            let order = if pair % 2 == 0 { ["mcap", "none"] } else { ["none", "mcap"] };
            let mut figures = Vec::new();
            for record in order {
                let f = up(&args, mode, seconds, record, &args.out.join(format!("{mode}-{record}-{pair}")))?;
                println!(
                    "{mode} {seconds} s, record {record}: wall {:.2} s, {} misses, cycle p99 {:.0} us, flight.mcap {} bytes ({:.1} MB per hour of flight)",
                    f.wall_s,
                    f.misses,
                    f.cycle_p99_us,
                    f.mcap_bytes,
                    f.mcap_bytes as f64 / seconds * 3600.0 / 1e6
                );
                figures.push((record, f));
            }
            let (with, without) =
                if order[0] == "mcap" { (&figures[0].1, &figures[1].1) } else { (&figures[1].1, &figures[0].1) };
            p99.push(with.cycle_p99_us / without.cycle_p99_us);
            wall.push(with.wall_s / without.wall_s);
        }
        println!(
            "{mode}: with / without the recorder, median of {} pairs: cycle p99 {:.3}x, wall {:.3}x",
            args.repeat,
            median(p99),
            median(wall)
        );
    }
    Ok(())
}
