//! The MPC's wall-clock time per control cycle over a whole mission, in real-time-iteration
//! mode with one thread (the default: the exact analytic Jacobian), linearised on the coarse grid
//! (`linearise_substeps` = 1 instead of the prediction's 2), with the finite-difference
//! Jacobian, and with `--linearise-threads`, and in full SQP (the paper's 50
//! iterations, tolerance 1e-4), measured in one run on the same mission, with the time split by
//! phase (simulate, linearise, condense, QP, other) and the heap allocations counted:
//!
//! ```sh
//! cargo run --release -p eddy-bench --bin mpc_cycle [-- --scenario vortex --duration 2500]
//! cargo run --release -p eddy-bench --bin mpc_cycle -- --scenario current30 --duration 300 --baseline OLD/mpc_cycle
//! ```
//!
//! The thread count changes no plan (the trajectories are bit-identical), only the time; the
//! coarse and the finite-difference Jacobians change the plans slightly (compare the RMSE
//! column). With `--baseline PATH` it flies only the default variant, alternating with the
//! `mpc_cycle` at PATH (another build) in `--blocks` pairs, and reports the ratios
//! ([`alternate`]).
//!
//! The missions run in lockstep in this process (no other work on the cycle), so the figures
//! are the controller's own cost. Prints a table and writes out/bench/mpc_cycle.json.

mod alternate;

use std::fs;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context;
use clap::Parser;
use eddy_mpc::{CountingAllocator, Jacobian, SqpMode};
use eddy_stack::{ControllerKind, Mission, MissionConfig, Scenario};
use serde::{Deserialize, Serialize};

#[global_allocator]
static COUNTING: CountingAllocator = CountingAllocator;

/// Time the MPC per cycle over a whole mission, RTI against full SQP.
#[derive(Parser)]
struct Args {
    /// current30, current120, vortex or a scenario .toml file
    #[arg(long, default_value = "vortex")]
    scenario: String,
    /// mpc, leso-mpc or fteso-mpc
    #[arg(long, default_value = "fteso-mpc")]
    controller: ControllerKind,
    /// Mission time limit (s)
    #[arg(long, default_value_t = 2500.0)]
    duration: f64,
    /// Threads of the multi-threaded RTI run
    #[arg(long, default_value_t = 2)]
    linearise_threads: usize,
    /// Skip the full-SQP run (about ten times as long as the RTI ones)
    #[arg(long)]
    rti_only: bool,
    /// Fly only the default variant (RTI, analytic Jacobian, one thread)
    #[arg(long)]
    default_only: bool,
    /// Another build's mpc_cycle: fly the default variant alternating with it, report the ratios
    #[arg(long, value_name = "PATH")]
    baseline: Option<PathBuf>,
    /// The scenario given to --baseline (default: --scenario)
    #[arg(long, value_name = "S")]
    baseline_scenario: Option<String>,
    /// Pairs of runs with --baseline, each build once per pair, the order alternating
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..))]
    blocks: u32,
    /// Where to write the results as JSON
    #[arg(long, default_value = "out/bench/mpc_cycle.json")]
    out: PathBuf,
}

/// Per-cycle statistics of one mode (ms).
#[derive(Serialize, Deserialize)]
struct ModeStats {
    mode: String,
    jacobian: String,
    linearise_threads: usize,
    linearise_substeps: u32,
    cycles: usize,
    mean_ms: f64,
    p50_ms: f64,
    p99_ms: f64,
    max_ms: f64,
    /// Mean time per phase.
    #[serde(flatten)]
    phases: Phases,
    /// Heap allocations of the mission's steps after the first (plant, observer and MPC), in
    /// all and in the step with the most.
    #[serde(default)]
    allocations_after_first: u64,
    #[serde(default)]
    allocations_max_per_step: u64,
    /// The most work of any cycle: RK4 sub-steps per prediction step, horizon simulations,
    /// linearisations, QPs; and the cycles that did more than one simulation or QP.
    #[serde(default)]
    most_work: [u32; 4],
    #[serde(default)]
    cycles_over_one_simulation_or_qp: usize,
    mpc_failures: u64,
    completed: bool,
    rmse_m: f64,
    /// The slowest cycles, slowest first, with their phase split: where a maximum comes from.
    worst: Vec<CycleTime>,
}

/// One cycle's wall-clock time, its phase split (ms) and its work.
#[derive(Serialize, Deserialize)]
struct CycleTime {
    sim_time_s: f64,
    total_ms: f64,
    #[serde(flatten)]
    phases: Phases,
    sqp_iterations: u32,
    #[serde(default)]
    substeps: u32,
    #[serde(default)]
    simulations: u32,
    #[serde(default)]
    linearisations: u32,
    #[serde(default)]
    qp_solves: u32,
}

/// Time of a cycle's phases (ms): simulate, linearise, condense, QP, other.
#[derive(Serialize, Deserialize)]
struct Phases {
    simulate_ms: f64,
    linearise_ms: f64,
    condense_ms: f64,
    qp_ms: f64,
    #[serde(default)]
    other_ms: f64,
}

impl Phases {
    fn of(t: &eddy_mpc::PhaseTimes) -> Self {
        Self {
            simulate_ms: ms(t.simulate),
            linearise_ms: ms(t.linearise),
            condense_ms: ms(t.condense),
            qp_ms: ms(t.qp),
            other_ms: ms(t.other),
        }
    }
}

/// How many of the slowest cycles the report lists.
const WORST_LISTED: usize = 5;

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// One timed mission: the SQP mode, its name in the report, the Jacobian, the threads and
/// the linearisation's sub-steps (None: the default).
struct Variant {
    mode: SqpMode,
    name: &'static str,
    jacobian: Jacobian,
    threads: usize,
    substeps: Option<u32>,
}

fn jacobian_name(j: Jacobian) -> &'static str {
    match j {
        Jacobian::Analytic => "analytic",
        Jacobian::FiniteDifferences => "finite diff",
    }
}

fn fly(args: &Args, v: &Variant) -> anyhow::Result<ModeStats> {
    let mut scenario = Scenario::load(&args.scenario)?;
    scenario.duration_s = args.duration;
    let mut config = MissionConfig::new(scenario, args.controller);
    config.mpc.mode = v.mode;
    config.mpc.jacobian = v.jacobian;
    config.mpc.linearise_threads = v.threads;
    config.mpc.linearise_substeps = v.substeps.unwrap_or(config.mpc.linearise_substeps);
    let linearise_substeps = config.mpc.linearise_substeps;
    let mut mission = Mission::new(config)?;
    let mut cycles = Vec::with_capacity(mission.max_steps() as usize);
    let (mut allocations, mut allocations_max) = (0, 0);
    loop {
        let before = CountingAllocator::allocations();
        let Some(record) = mission.step() else { break };
        let step_allocations = CountingAllocator::allocations() - before;
        if record.step > 0 {
            allocations += step_allocations;
            allocations_max = allocations_max.max(step_allocations);
        }
        let (t, w) = (&record.times, &record.work);
        cycles.push(CycleTime {
            sim_time_s: record.row.t,
            total_ms: ms(t.total()),
            phases: Phases::of(t),
            sqp_iterations: record.row.sqp_iterations,
            substeps: w.substeps,
            simulations: w.simulations,
            linearisations: w.linearisations,
            qp_solves: w.qp_solves,
        });
    }
    let most = |f: fn(&CycleTime) -> u32| cycles.iter().map(f).max().unwrap_or(0);
    let most_work = [most(|c| c.substeps), most(|c| c.simulations), most(|c| c.linearisations), most(|c| c.qp_solves)];
    let extra_work = cycles.iter().filter(|c| c.simulations > 1 || c.qp_solves > 1).count();
    let n = cycles.len().max(1) as f64;
    let mean_of = |f: fn(&CycleTime) -> f64| cycles.iter().map(f).sum::<f64>() / n;
    let phases = Phases {
        simulate_ms: mean_of(|c| c.phases.simulate_ms),
        linearise_ms: mean_of(|c| c.phases.linearise_ms),
        condense_ms: mean_of(|c| c.phases.condense_ms),
        qp_ms: mean_of(|c| c.phases.qp_ms),
        other_ms: mean_of(|c| c.phases.other_ms),
    };
    let mean_ms = mean_of(|c| c.total_ms);
    // Slowest first: the percentiles read off this order, the report lists its head.
    cycles.sort_by(|a, b| b.total_ms.total_cmp(&a.total_ms));
    let last = cycles.len().saturating_sub(1);
    let at = |q: f64| cycles.get(last - (last as f64 * q).round() as usize).map_or(0.0, |c| c.total_ms);
    Ok(ModeStats {
        mode: v.name.into(),
        jacobian: jacobian_name(v.jacobian).into(),
        linearise_threads: v.threads,
        linearise_substeps,
        cycles: cycles.len(),
        mean_ms,
        p50_ms: at(0.5),
        p99_ms: at(0.99),
        max_ms: at(1.0),
        phases,
        allocations_after_first: allocations,
        allocations_max_per_step: allocations_max,
        most_work,
        cycles_over_one_simulation_or_qp: extra_work,
        mpc_failures: mission.mpc_failures(),
        completed: mission.completed(),
        rmse_m: mission.metrics().rmse_m,
        worst: cycles.into_iter().take(WORST_LISTED).collect(),
    })
}

fn variants(args: &Args) -> Vec<Variant> {
    let rti = |jacobian, threads, substeps| Variant {
        mode: SqpMode::RealTimeIteration,
        name: "real-time iteration",
        jacobian,
        threads,
        substeps,
    };
    let mut variants = vec![rti(Jacobian::Analytic, 1, None)];
    if args.default_only {
        return variants;
    }
    variants.extend([
        rti(Jacobian::Analytic, 1, Some(1)),
        rti(Jacobian::FiniteDifferences, 1, None),
        rti(Jacobian::Analytic, args.linearise_threads, None),
    ]);
    if !args.rti_only {
        variants.push(Variant {
            mode: SqpMode::PAPER,
            name: "full SQP (50 it, 1e-4)",
            jacobian: Jacobian::Analytic,
            threads: 1,
            substeps: None,
        });
    }
    variants
}

fn print_table(args: &Args, runs: &[ModeStats]) {
    println!(
        "MPC time per cycle, {} / {}, {} s mission (paper: 12.4 ms mean, 28.7 ms worst)",
        args.scenario, args.controller, args.duration
    );
    println!(
        "{:<24} {:>11} {:>7} {:>7} {:>7} {:>8} {:>8} {:>8} {:>8}   {:>8} {:>9} {:>8} {:>7} {:>7}  {:>8} {:>6} {:>7}",
        "mode",
        "jacobian",
        "threads",
        "lin sub",
        "cycles",
        "mean",
        "p50",
        "p99",
        "max",
        "simulate",
        "linearise",
        "condense",
        "qp",
        "other",
        "failures",
        "RMSE",
        "allocs"
    );
    for r in runs {
        println!(
            "{:<24} {:>11} {:>7} {:>7} {:>7} {:>8.3} {:>8.3} {:>8.3} {:>8.3}   {:>8.3} {:>9.3} {:>8.3} {:>7.3} {:>7.3}  {:>8} {:>6.2} {:>7}",
            r.mode, r.jacobian, r.linearise_threads, r.linearise_substeps, r.cycles, r.mean_ms, r.p50_ms, r.p99_ms,
            r.max_ms, r.phases.simulate_ms, r.phases.linearise_ms, r.phases.condense_ms, r.phases.qp_ms, r.phases.other_ms, r.mpc_failures, r.rmse_m,
            r.allocations_after_first
        );
    }
    println!("allocs: heap allocations of all mission steps after the first (plant, observer, MPC)");
    for r in runs {
        let [sub, sim, lin, qp] = r.most_work;
        println!(
            "most work in a cycle, {} / {} / {} threads / {} lin sub: {sub} RK4 sub-steps, {sim} simulations, {lin} \
             linearisations, {qp} QPs; {} cycles with more than one simulation or QP",
            r.mode, r.jacobian, r.linearise_threads, r.linearise_substeps, r.cycles_over_one_simulation_or_qp
        );
    }
    let ratio = |what: &str, a: &ModeStats, b: &ModeStats| {
        println!(
            "{what}: median {:.2}x, p99 {:.2}x, max {:.2}x (same mission, same run)",
            a.p50_ms / b.p50_ms,
            a.p99_ms / b.p99_ms,
            a.max_ms / b.max_ms
        );
    };
    if let [default, coarse, finite, threaded, ..] = runs {
        ratio("RTI, default (exact) / coarse Jacobian", default, coarse);
        ratio("RTI, analytic / finite-difference Jacobian", default, finite);
        ratio(&format!("RTI, 1 / {} threads", args.linearise_threads), default, threaded);
    }
    for r in runs {
        println!(
            "slowest cycles, {}, {} Jacobian, {} threads, {} linearisation sub-steps: t (s), total = simulate + \
             linearise + condense + qp + other (ms), SQP iterations, RK4 sub-steps, simulations, linearisations, QPs",
            r.mode, r.jacobian, r.linearise_threads, r.linearise_substeps
        );
        for w in &r.worst {
            println!(
                "  t {:>8.2}  {:>7.3} = {:>6.3} + {:>6.3} + {:>6.3} + {:>6.3} + {:>6.3}  it {}  sub {}  sim {}  lin {}  qp {}",
                w.sim_time_s,
                w.total_ms,
                w.phases.simulate_ms,
                w.phases.linearise_ms,
                w.phases.condense_ms,
                w.phases.qp_ms,
                w.phases.other_ms,
                w.sqp_iterations,
                w.substeps,
                w.simulations,
                w.linearisations,
                w.qp_solves
            );
        }
    }
    if let (Some(full), Some(rti)) = (runs.get(4), runs.first()) {
        ratio("full SQP / RTI", full, rti);
    }
}

fn write_json<T: Serialize>(path: &PathBuf, value: &T) -> anyhow::Result<()> {
    if let Some(dir) = path.parent() {
        fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    fs::write(path, serde_json::to_string_pretty(value)? + "\n")
        .with_context(|| format!("writing {}", path.display()))?;
    println!("wrote {}", path.display());
    Ok(())
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    if let Some(baseline) = &args.baseline {
        return alternate::run(&args, baseline);
    }
    let runs = variants(&args).iter().map(|v| fly(&args, v)).collect::<anyhow::Result<Vec<_>>>()?;
    print_table(&args, &runs);
    write_json(&args.out, &runs)
}
