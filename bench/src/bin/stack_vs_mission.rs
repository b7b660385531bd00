//! The price of running the controller as separate processes: the same lockstep mission
//! through the stack (`eddy up --mode lockstep`) and in one process (`eddy mission`), timed
//! back to back in one run, reported as ratios, and checked to give byte-identical telemetry.
//! The stack runs five times per pair: with the default launch (deadline-aware waits, unpinned),
//! with `wait = "block"` for the three services, with `wait = "spin"`, spinning with the
//! simulator and the observer on core 0 and the MPC alone on core 1 (the MPC, the only long
//! stage, never shares its core with a spinner), and with the three services pinned to core 0
//! (blocking: each wake-up then hands the core over instead of waking an idle one). The latency
//! tool blocks and is unpinned in all. Each line gives the best and the median of the pairs'
//! ratios (each stack run over the mission run of its own pair). Then, as many times, a
//! realtime run of the default launch (`--realtime-s`, 0 skips it): its full cycle p99 against
//! the MPC's compute p99, and each service's CPU over its life (`run.json`'s `cpu`, from
//! `/proc`: what waiting costs, compute included):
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
use eddy_bench::eddy;

/// Time a lockstep mission through the stack against the same mission in one process.
#[derive(Parser, Clone)]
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
    /// Mission time of each realtime run (s); 0 skips them
    #[arg(long, default_value_t = 60.0)]
    realtime_s: f64,
    /// Scratch directory for the runs' results
    #[arg(long, default_value = "out/bench/stack_vs_mission")]
    out: PathBuf,
}

/// Runs `eddy <verb> ... --out dir --force` and returns its wall time (s).
fn timed(args: &Args, verb: &[&str], dir: &Path) -> anyhow::Result<f64> {
    let duration = args.duration.to_string();
    let started = Instant::now();
    let status = Command::new(eddy()?)
        .args(verb)
        .args([
            "--scenario",
            &args.scenario,
            "--controller",
            &args.controller,
            "--duration",
            &duration,
            "--force",
            "--out",
        ])
        .arg(dir)
        .stdout(std::process::Stdio::null())
        .status()?;
    let wall = started.elapsed().as_secs_f64();
    if !status.success() {
        bail!("eddy {} failed: {status}", verb.join(" "));
    }
    Ok(wall)
}

/// The stack's variants: name, launch file (None: the default).
const VARIANTS: [(&str, Option<&str>); 5] = [
    ("deadline waits (default)", None),
    ("blocking waits", Some("[processes.simulator]\nwait = \"block\"\n[processes.observer]\nwait = \"block\"\n[processes.mpc]\nwait = \"block\"\n")),
    ("spinning waits", Some("[processes.simulator]\nwait = \"spin\"\n[processes.observer]\nwait = \"spin\"\n[processes.mpc]\nwait = \"spin\"\n")),
    ("spinning, MPC on core 1", Some("[processes.simulator]\nwait = \"spin\"\ncpu = 0\n[processes.observer]\nwait = \"spin\"\ncpu = 0\n[processes.mpc]\nwait = \"spin\"\ncpu = 1\n")),
    ("one core, blocking", Some("[processes.simulator]\ncpu = 0\nwait = \"block\"\n[processes.observer]\ncpu = 0\nwait = \"block\"\n[processes.mpc]\ncpu = 0\nwait = \"block\"\n")),
];

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let mission_dir = args.out.join("mission");
    let mut stacks = Vec::new();
    for (k, (name, launch)) in VARIANTS.iter().enumerate() {
        let mut verb = vec!["up".to_string(), "--mode".into(), "lockstep".into()];
        if let Some(text) = launch {
            let file = args.out.join(format!("launch-{k}.toml"));
            fs::write(&file, text)?;
            verb.extend(["--launch".into(), file.to_str().context("non-UTF-8 path")?.to_string()]);
        }
        stacks.push((*name, verb, args.out.join(format!("stack-{k}"))));
    }
    let mut best_mission = f64::INFINITY;
    let mut best = vec![f64::INFINITY; stacks.len()];
    let mut ratios = vec![Vec::new(); stacks.len()];
    for i in 0..args.repeat {
        let mission = timed(&args, &["mission", "--quiet"], &mission_dir)?;
        best_mission = best_mission.min(mission);
        let mut line = format!("pair {i}: eddy mission {mission:.2} s");
        for (k, (name, verb, dir)) in stacks.iter().enumerate() {
            let run = format!("bench-{}-{k}-{i}", std::process::id() % 10_000);
            let mut verb: Vec<&str> = verb.iter().map(String::as_str).collect();
            verb.extend(["--run", &run]);
            let wall = timed(&args, &verb, dir)?;
            best[k] = best[k].min(wall);
            ratios[k].push(wall / mission);
            line += &format!(", {name} {wall:.2} s ({:.3})", wall / mission);
        }
        println!("{line}");
    }
    let mission = fs::read(mission_dir.join("timeseries.csv"))?;
    println!("{} / {}, {} s, best of {} (goal <= 1.05):", args.scenario, args.controller, args.duration, args.repeat);
    println!("  eddy mission {best_mission:.2} s");
    for (((name, _, dir), wall), ratios) in stacks.iter().zip(&best).zip(&mut ratios) {
        let same = if fs::read(dir.join("timeseries.csv"))? == mission { "byte-identical" } else { "DIFFERENT" };
        ratios.sort_by(f64::total_cmp);
        let median = ratios[ratios.len() / 2];
        println!(
            "  eddy up, {name} {wall:.2} s: stack / mission = {:.3} best, {median:.3} median of pairs; \
             timeseries.csv {same}",
            wall / best_mission
        );
    }
    if args.realtime_s > 0.0 {
        realtime(&args)?;
    }
    Ok(())
}

/// `--repeat` realtime runs of the default launch: the full cycle's p99 over the MPC's, and
/// the services' CPU.
fn realtime(args: &Args) -> anyhow::Result<()> {
    println!(
        "realtime, {} s, default launch (goal: cycle p99 <= MPC compute p99 + 0.3 ms; CPU <= 5 %):",
        args.realtime_s
    );
    for i in 0..args.repeat {
        let dir = args.out.join(format!("realtime-{i}"));
        let run = format!("bench-rt-{}-{i}", std::process::id() % 10_000);
        let realtime = ["up", "--mode", "realtime", "--run", &run];
        let wall = timed(&Args { duration: args.realtime_s, ..args.clone() }, &realtime, &dir)?;
        let read = |name: &str| -> anyhow::Result<serde_json::Value> {
            Ok(serde_json::from_str(&fs::read_to_string(dir.join(name)).with_context(|| name.to_string())?)?)
        };
        let (latency, run) = (read("latency.json")?, read("run.json")?);
        let p99 = |stage: &str| latency["stages"][stage]["p99_us"].as_f64().unwrap_or(f64::NAN);
        let (cycle, mpc) = (p99("cycle"), p99("mpc_compute"));
        let cpu = ["simulator", "observer", "mpc"].map(|role| {
            let share = run["cpu"][role]["core_percent"].as_f64().unwrap_or(f64::NAN);
            format!("{role} {share:.2} %")
        });
        println!(
            "  run {i} ({wall:.1} s): {} misses; cycle p99 {cycle:.0} us, MPC compute p99 {mpc:.0} us, \
             excess {:.0} us; CPU {}",
            latency["misses"],
            cycle - mpc,
            cpu.join(", ")
        );
    }
    Ok(())
}
