use std::path::PathBuf;
use std::time::Instant;

use eddy_stack::swap::{SwapAt, SwapEvent, SwapPlan, DEFAULT_SHADOW_CYCLES};
use eddy_stack::{ControllerKind, Mission, MissionConfig, Scenario};
use indicatif::{ProgressBar, ProgressStyle};

use crate::exit::{self, Failure};
use crate::flight::{self, MissionRecorder, Record};
use crate::output;
use crate::report::{self, MissionLog};

/// Fly one of the paper's missions closed loop, in one process, deterministically.
///
/// The simulator, the observer (none, LESO or FTESO) and the adaptive MPC run in lockstep,
/// one control period of 0.05 s at a time, until the vehicle passes the last waypoint or the
/// duration limit is reached. The same command twice writes byte-identical timeseries.csv
/// and metrics.json (apart from its solve_ms wall-clock figures).
///
/// --swap-at switches the observer at a simulated time as `eddy up --swap-at` does, with the
/// same hand-over: the new observer resumes from the last estimate, runs in shadow for
/// --shadow-cycles cycles, then takes over (re-aligned with the old one's last estimate).
///
/// Scenarios: current30, current120 (2 m/s toward 30° / 120°), vortex (Eq. 20), or a TOML
/// file (see the README) that sets waypoints, depth, start pose, current, duration, sensor
/// noise and the controller's settings ([mpc], [observer], [estimator]: `eddy config show`
/// prints them all).
///
/// Writes into --out:
///   timeseries.csv   one row per control period: the `eddy maneuver` columns, then
///                    cross_track_m, segment, d_true_1..6, d_hat_1..6, q_v_1..6,
///                    r_weight_1..3, the command, MPC status and SQP iterations, flags,
///                    observer generation, cumulative e_total_j and e_steer_rad2s
///   timing.csv       the MPC's wall-clock time per cycle and phase (µs)
///   metrics.json     RMSE, IAE, max cross-track, depth RMSE, energy (Eqs. 17–19) with the
///                    η_prop and k_s used, solve-time statistics, SQP iterations, failures
///   track.png, track3d.png, cross_track.png, disturbance.png (d̂ against d), states.png,
///   energy.png, weights.png
///   flight.mcap      (unless --record none) every cycle's measurement, estimate, command
///                    and cycle record, the telemetry rows and the events, as JSON with JSON
///                    Schemas: open it in Foxglove; `eddy replay` flies a stage again on it
#[derive(Debug, clap::Args)]
#[command(verbatim_doc_comment, after_long_help = exit::help())]
pub struct MissionArgs {
    /// current30, current120, vortex, or a scenario .toml file
    #[arg(long, default_value = "vortex")]
    scenario: String,
    /// mpc (no observer), leso-mpc or fteso-mpc
    #[arg(long, default_value = "fteso-mpc")]
    controller: ControllerKind,
    /// Mission time limit (s), overriding the scenario's; > 0
    #[arg(long, value_name = "S", value_parser = crate::parse::positive("s"))]
    duration: Option<f64>,
    /// Output directory [default: out/mission-<scenario>-<controller>]
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Overwrite results already in --out
    #[arg(long)]
    force: bool,
    /// No progress bar
    #[arg(long)]
    quiet: bool,
    /// Swap the observer at simulated time SECONDS to KIND (fteso, leso, none), e.g. 20:leso;
    /// repeatable
    #[arg(long, value_name = "SECONDS:KIND")]
    swap_at: Vec<SwapAt>,
    /// Cycles each swap's new observer runs in shadow before it takes over, 1 … 100
    #[arg(long, value_name = "N", default_value_t = DEFAULT_SHADOW_CYCLES)]
    shadow_cycles: u64,
    /// What to record beside the CSV files
    #[arg(long, value_enum, default_value_t = Record::Mcap)]
    record: Record,
}

/// Loads a built-in scenario by name or a scenario file by path, with `duration` applied.
pub fn load_scenario(name: &str, duration: Option<f64>) -> Result<Scenario, Failure> {
    let mut scenario = Scenario::load(name).map_err(|e| Failure::usage(anyhow::anyhow!("--scenario {name}: {e}")))?;
    if let Some(d) = duration {
        scenario.duration_s = d;
        scenario.validate().map_err(|e| Failure::usage(anyhow::anyhow!("--duration: {e}")))?;
    }
    Ok(scenario)
}

/// Flies `config` with the observer swaps of `swaps` to the end, reporting progress to `bar`.
pub fn fly(config: MissionConfig, swaps: &SwapPlan, bar: &ProgressBar) -> Result<MissionLog, Failure> {
    fly_recorded(config, swaps, bar, None).map(|(log, _)| log)
}

/// [`fly`], recording every cycle into `recorder` if given; returns its report too.
pub fn fly_recorded(
    config: MissionConfig,
    swaps: &SwapPlan,
    bar: &ProgressBar,
    mut recorder: Option<MissionRecorder>,
) -> Result<(MissionLog, Option<eddy_flight::Report>), Failure> {
    let waypoints_en = config.scenario.waypoints_en.clone();
    let depth = config.scenario.depth_m;
    let (scenario, controller) = (config.scenario.name.clone(), config.controller.to_string());
    swaps.check(config.plant.ts).map_err(|e| Failure::usage(anyhow::anyhow!("--swap-at: {e}")))?;
    let mut mission = Mission::new(config).map_err(|e| Failure::usage(e.into()))?;
    mission.schedule_swaps(swaps);
    bar.set_length(mission.max_steps());
    let (mut rows, mut timing) = (Vec::new(), Vec::new());
    while let Some(record) = mission.step() {
        if !record.row.eta.iter().chain(&record.row.nu).all(|v| v.is_finite()) {
            return Err(anyhow::anyhow!("the simulation diverged at t = {} s", record.row.t).into());
        }
        if let Some(r) = recorder.as_mut() {
            r.cycle(&record);
        }
        timing.push(record.times);
        rows.push(record.row);
        if record.step % 200 == 0 {
            bar.set_position(record.step);
        }
    }
    bar.finish_and_clear();
    for event in mission.swap_events() {
        match event {
            SwapEvent::TookOver { seq, generation, kind } => {
                eprintln!("eddy mission: swap to {kind}: generation {generation} took over at cycle {seq}")
            }
            SwapEvent::Abandoned { seq, kind, why } => {
                eprintln!("eddy mission: swap to {kind} at cycle {seq} abandoned: {why}")
            }
        }
    }
    let report = recorder.map(|r| r.finish(mission.swap_events(), mission.config().plant.ts));
    let log = MissionLog {
        scenario,
        controller,
        completed: mission.completed(),
        rows,
        solve_ms: timing.iter().map(report::total_ms).collect(),
        phases: timing,
        metrics: mission.metrics(),
        mpc_failures: mission.mpc_failures(),
        mpc_cold_starts: mission.mpc_cold_starts(),
        waypoints_en,
        depth,
    };
    Ok((log, report))
}

/// A progress bar on stderr (hidden when `quiet` or when stderr is not a terminal).
pub fn progress_bar(label: &str, quiet: bool) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template(
            "{prefix:>22} [{bar:40}] {percent:>3}% sim {pos}/{len} steps, {elapsed} ({eta} left)",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    bar.set_prefix(label.to_owned());
    bar
}

pub fn run(args: &MissionArgs) -> Result<(), Failure> {
    let scenario = load_scenario(&args.scenario, args.duration)?;
    let dir =
        args.out.clone().unwrap_or_else(|| PathBuf::from(format!("out/mission-{}-{}", scenario.name, args.controller)));
    output::prepare_dir(&dir, "timeseries.csv", args.force)?;
    let started = Instant::now();
    let label = format!("{} {}", scenario.name, args.controller);
    let swaps = SwapPlan { at: args.swap_at.clone(), shadow_cycles: args.shadow_cycles };
    let config = MissionConfig::new(scenario, args.controller);
    let recorder = match args.record {
        Record::Mcap => {
            flight::check_room(&dir, config.max_steps())?;
            let run = dir.display().to_string();
            let about = flight::About {
                verb: "eddy mission",
                run: &run,
                scenario_arg: &args.scenario,
                mission: &config,
                mode: "lockstep",
                launch: None,
            };
            Some(MissionRecorder::new(flight::start(&dir, &flight::metadata(&about))?))
        }
        Record::None => None,
    };
    let (log, report) = fly_recorded(config, &swaps, &progress_bar(&label, args.quiet), recorder)?;
    log.write(&dir)?;
    print_summary(&log, &dir, started.elapsed().as_secs_f64());
    if let Some(report) = report {
        println!("{}", flight::summary(&report));
    }
    Ok(())
}

fn print_summary(log: &MissionLog, dir: &std::path::Path, wall_s: f64) {
    let m = log.metrics_file();
    println!(
        "{} / {}: {} after {:.1} s ({} steps); cross-track RMSE {:.2} m, max {:.2} m, IAE {:.0} m·s; \
         depth RMSE {:.2} m; E_total {:.3e} J (η_prop {}, k_s {}); MPC {:.2} ms median, {:.2} ms max, {} failures, {} cold starts; \
         wall time {:.1} s; results in {}",
        m.scenario,
        m.controller,
        if m.completed { "completed" } else { "NOT completed" },
        m.mission_time_s,
        m.metrics.steps,
        m.metrics.rmse_m,
        m.metrics.max_cross_track_m,
        m.metrics.iae_ms,
        m.metrics.depth_rmse_m,
        m.metrics.e_total_j,
        m.metrics.eta_prop,
        m.metrics.k_s,
        m.solve_ms.p50,
        m.solve_ms.max,
        m.mpc_failures,
        m.mpc_cold_starts,
        wall_s,
        dir.display()
    );
}
