//! `--baseline PATH`: this build's default variant against another build's, the two
//! executables run alternately on one host in one run, so that the machine's load falls on both
//! alike. Each block flies the mission once with each build, the order alternating from block
//! to block (new-old, old-new, …); each run is a fresh process of its build with `--rti-only`,
//! of which the first variant (RTI, analytic, one thread: the default) is taken. Reported per
//! block: each build's p50, p99 and max and their ratios new / old; over the blocks: the
//! medians of the per-block ratios, and the pooled ratios (medians of the p50s and p99s, the
//! largest max against the largest max).

use std::fs;
use std::path::Path;
use std::process::{Command, Stdio};

use anyhow::{bail, Context};
use eddy_bench::median;
use serde::Serialize;

use crate::{write_json, Args, ModeStats};

/// The figures compared (ms, or a ratio).
#[derive(Clone, Copy, Serialize)]
struct Figures {
    p50: f64,
    p99: f64,
    max: f64,
}

impl Figures {
    fn of(s: &ModeStats) -> Self {
        Self { p50: s.p50_ms, p99: s.p99_ms, max: s.max_ms }
    }

    fn over(&self, b: &Figures) -> Self {
        Self { p50: self.p50 / b.p50, p99: self.p99 / b.p99, max: self.max / b.max }
    }
}

#[derive(Serialize)]
struct Block {
    new: Figures,
    old: Figures,
    ratio: Figures,
    new_rmse_m: f64,
    old_rmse_m: f64,
    new_failures: u64,
    old_failures: u64,
    new_allocations_after_first: u64,
}

#[derive(Serialize)]
struct Report {
    scenario: String,
    baseline_scenario: String,
    controller: String,
    duration_s: f64,
    baseline: String,
    blocks: Vec<Block>,
    median_of_block_ratios: Figures,
    pooled_ratio: Figures,
}

/// One run of the `mpc_cycle` at `exe` on `scenario` with `flag`: its default variant.
fn run_build(exe: &Path, scenario: &str, args: &Args, flag: &str, out: &Path) -> anyhow::Result<ModeStats> {
    let status = Command::new(exe)
        .args(["--scenario", scenario, "--controller", args.controller.name()])
        .args(["--duration", &args.duration.to_string(), flag, "--out"])
        .arg(out)
        .stdout(Stdio::null())
        .status()
        .with_context(|| format!("running {}", exe.display()))?;
    if !status.success() {
        bail!("{} {scenario}: {status}", exe.display());
    }
    let text = fs::read_to_string(out).with_context(|| format!("reading {}", out.display()))?;
    let runs: Vec<ModeStats> = serde_json::from_str(&text).with_context(|| format!("parsing {}", out.display()))?;
    let first = runs.into_iter().next().context("no variant in the output")?;
    if first.mode != "real-time iteration" || first.jacobian != "analytic" || first.linearise_threads != 1 {
        bail!("{}: the first variant is not the default RTI", exe.display());
    }
    Ok(first)
}

pub fn run(args: &Args, baseline: &Path) -> anyhow::Result<()> {
    let new_exe = std::env::current_exe().context("this executable")?;
    let old_scenario = args.baseline_scenario.clone().unwrap_or_else(|| args.scenario.clone());
    let dir = args.out.with_extension("runs");
    fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    println!(
        "{} / {}, {} s: this build on {} against {} on {}, {} blocks",
        args.scenario,
        args.controller,
        args.duration,
        args.scenario,
        baseline.display(),
        old_scenario,
        args.blocks
    );
    println!(
        "{:>5}  {:>23}  {:>23}  {:>20}",
        "block", "new p50 / p99 / max", "old p50 / p99 / max", "ratio p50 / p99 / max"
    );
    let mut blocks = Vec::new();
    for b in 0..args.blocks {
        let fly_new =
            || run_build(&new_exe, &args.scenario, args, "--default-only", &dir.join(format!("new-{b}.json")));
        let fly_old = || run_build(baseline, &old_scenario, args, "--rti-only", &dir.join(format!("old-{b}.json")));
        let (new, old) = if b % 2 == 0 {
            let new = fly_new()?;
            (new, fly_old()?)
        } else {
            let old = fly_old()?;
            (fly_new()?, old)
        };
        let (n, o) = (Figures::of(&new), Figures::of(&old));
        let r = n.over(&o);
        println!(
            "{b:>5}  {:>7.3} {:>7.3} {:>7.3}  {:>7.3} {:>7.3} {:>7.3}  {:>6.2} {:>6.2} {:>6.2}",
            n.p50, n.p99, n.max, o.p50, o.p99, o.max, r.p50, r.p99, r.max
        );
        blocks.push(Block {
            new: n,
            old: o,
            ratio: r,
            new_rmse_m: new.rmse_m,
            old_rmse_m: old.rmse_m,
            new_failures: new.mpc_failures,
            old_failures: old.mpc_failures,
            new_allocations_after_first: new.allocations_after_first,
        });
    }
    let of = |f: fn(&Block) -> f64| blocks.iter().map(f).collect::<Vec<_>>();
    let median_of_block_ratios = Figures {
        p50: median(of(|b| b.ratio.p50)),
        p99: median(of(|b| b.ratio.p99)),
        max: median(of(|b| b.ratio.max)),
    };
    let largest = |f: fn(&Block) -> f64| of(f).into_iter().fold(0.0, f64::max);
    let pooled_ratio = Figures {
        p50: median(of(|b| b.new.p50)) / median(of(|b| b.old.p50)),
        p99: median(of(|b| b.new.p99)) / median(of(|b| b.old.p99)),
        max: largest(|b| b.new.max) / largest(|b| b.old.max),
    };
    let m = &median_of_block_ratios;
    println!("median of the block ratios new / old: p50 {:.2}x, p99 {:.2}x, max {:.2}x", m.p50, m.p99, m.max);
    let p = &pooled_ratio;
    println!(
        "pooled new / old (median p50, median p99, largest max): p50 {:.2}x, p99 {:.2}x, max {:.2}x",
        p.p50, p.p99, p.max
    );
    let (first, last) = (&blocks[0], &blocks[blocks.len() - 1]);
    println!(
        "RMSE new {:.2} m, old {:.2} m; MPC failures new {}, old {}; new allocations after the first step {}",
        first.new_rmse_m, first.old_rmse_m, first.new_failures, first.old_failures, last.new_allocations_after_first
    );
    let report = Report {
        scenario: args.scenario.clone(),
        baseline_scenario: old_scenario,
        controller: args.controller.name().into(),
        duration_s: args.duration,
        baseline: baseline.display().to_string(),
        blocks,
        median_of_block_ratios,
        pooled_ratio,
    };
    write_json(&args.out, &report)
}
