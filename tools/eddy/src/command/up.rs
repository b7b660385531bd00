use std::path::{Path, PathBuf};
use std::time::{Instant, SystemTime, UNIX_EPOCH};

use anyhow::{anyhow, Context};
use eddy_ipc::RunName;
use eddy_runtime::ClockMode;
use eddy_stack::swap::{SwapAt, SwapPlan};
use eddy_stack::{ControllerKind, MissionConfig};

use crate::command::mission::load_scenario;
use crate::command::record;
use crate::exit::{self, Failure};
use crate::flight::{self, Record};
use crate::output;
use crate::report::{MissionLog, RunFile};
use crate::supervisor::launch::{self, Launch, Role};
use crate::supervisor::{self, registry, Ending, Outcome, Plan, RECORDER_METADATA, RECORDER_REPORT};

/// Run the stack: simulator, observer and MPC as processes of their own, supervised.
///
/// Starts `eddy node observer`, `eddy node mpc` and `eddy node simulator` (the simulator
/// waits for the others, then flies) over iceoryx2 services of the run's own, restarts an
/// observer or MPC that dies as the launch file says, and stops everything in order when the
/// mission ends, on Ctrl-C / SIGTERM, or on `eddy down`: the simulator first (it flushes its
/// files), every process within 1 s. Whatever an earlier run of the same name left behind
/// (its processes killed, even by SIGKILL) is removed before the start, and nothing of the
/// run is left in /dev/shm or /tmp/iceoryx2 after it. `eddy status` and `eddy down` find the
/// run by its name while it runs.
///
/// --swap-at (or the launch file's [swap]) swaps the observer at a simulated time, and
/// `eddy swap-observer` at once: the new observer resumes from the latest estimate, runs in
/// shadow, then takes over and the old one exits; a failed swap leaves the old one in
/// charge. In lockstep a run with swaps equals `eddy mission --swap-at` with the same swaps.
///
/// The built-in launch file flies the paper's vortex scenario with FTESO-MPC in lockstep to
/// the end of the mission; the README shows it with every key. The flags below override its
/// [run] table. In lockstep the results equal those of `eddy mission` with the same
/// arguments (timeseries.csv byte for byte); in realtime the simulator steps every 50 ms.
///
/// Writes into --out:
///   timeseries.csv   as `eddy mission` (written by the simulator as it flies, so a stopped
///                    run leaves complete rows)
///   timing.csv       per cycle: step, the MPC's solve_us, cycle_us (measurement published
///                    to command received)
///   run.json         completed, steps, mode, failsafe / missed-deadline / fallback /
///                    rejected / stale counts, MPC failures, metrics; after a simulator
///                    failure (it is never restarted) the supervisor writes it instead:
///                    completed = false, ended_by, steps and the counts read off the
///                    rows kept, restarts; the CSVs are cut to complete rows, exit code 5
///   metrics.json and the figures, as `eddy mission`
///   flight.mcap      unless --record none: written by the recorder process (`eddy record
///                    --help`): every sample, the telemetry rows and the events, with the
///                    run, its settings, the launch file and the commit as metadata; its
///                    counts (lost, dropped, failed writes, lag) are run.json's "recorder"
#[derive(Debug, clap::Args)]
#[command(verbatim_doc_comment, after_long_help = exit::help())]
pub struct UpArgs {
    /// Launch file (TOML) [default: the built-in one]
    #[arg(long, value_name = "FILE.toml")]
    launch: Option<PathBuf>,
    /// current30, current120, vortex, or a scenario .toml file [default: the launch file's]
    #[arg(long)]
    scenario: Option<String>,
    /// mpc (no observer), leso-mpc or fteso-mpc [default: the launch file's]
    #[arg(long)]
    controller: Option<ControllerKind>,
    /// lockstep or realtime [default: the launch file's]
    #[arg(long, value_enum)]
    mode: Option<ClockMode>,
    /// Mission time limit (s), > 0 [default: the launch file's, else the scenario's]
    #[arg(long, value_name = "S", value_parser = crate::parse::positive("s"))]
    duration: Option<f64>,
    /// Name of the run, [a-z0-9-], at most 20 characters [default: up-<hhmmss>-<n>, printed]
    #[arg(long, value_name = "NAME", value_parser = run_name)]
    run: Option<RunName>,
    /// Output directory [default: out/up-<run>; out/<run> if the name starts with up-]
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Swap the observer at simulated time SECONDS to KIND (fteso, leso, none), e.g. 20:leso;
    /// repeatable, replaces the launch file's [swap] at [default: the launch file's]
    #[arg(long, value_name = "SECONDS:KIND")]
    swap_at: Vec<SwapAt>,
    /// What to record beside the CSV files [default: the launch file's]
    #[arg(long, value_enum)]
    record: Option<Record>,
    /// Overwrite results already in --out
    #[arg(long)]
    force: bool,
    /// No progress line (it is drawn only when stderr is a terminal: simulated time against
    /// the limit, cycles per second, time left)
    #[arg(long)]
    quiet: bool,
}

fn run_name(s: &str) -> Result<RunName, String> {
    RunName::new(s).map_err(|e| e.to_string())
}

pub fn run(args: &UpArgs) -> Result<(), Failure> {
    let started = Instant::now();
    let plan = plan(args)?;
    require_rt(&plan.launch)?;
    output::prepare_dir(&plan.out, "timeseries.csv", args.force)?;
    let recording = plan.launch.runs(Role::Recorder);
    if recording {
        flight::check_room(&plan.out, plan.mission.max_steps())?;
        check_writable(&plan.out)?;
    }
    // Whatever dead runs left, of any name; failing to is no reason not to fly.
    if let Err(e) = registry::reclaim(true) {
        eprintln!("eddy up: warning: reclaiming dead runs: {e:#}");
    }
    let entry = registry::claim(&plan.run)?;
    let run = &plan.run;
    if recording {
        let metadata = metadata(&plan);
        output::write_json(&plan.registry_file(RECORDER_METADATA), &metadata)?;
    }
    println!(
        "eddy up: run {run}: {} / {}, {}; `eddy status --run {run}`, `eddy down --run {run}`",
        plan.mission.scenario.name,
        plan.mission.controller,
        plan.mode.name()
    );
    let outcome = supervisor::run(&plan, &entry)?;
    if let Ending::Failed(why) = &outcome.ending {
        if !plan.out.join("run.json").exists() {
            // The simulator died without writing run.json (SIGKILL, a crash): the run is not
            // restarted but ended here, with what it recorded kept.
            drop(entry);
            let kept = salvage(&plan, &outcome, why)
                .with_context(|| format!("run {run}: keeping the results in {}", plan.out.display()))?;
            eprintln!(
                "eddy up: run {run} was ended by a simulator failure ({why}): {kept} complete cycles kept in {}; \
                 run.json marks it (\"ended_by\"); no metrics or figures",
                plan.out.display()
            );
            return Err(Failure::process(anyhow!("run {run}: {why}")));
        }
    }
    if let Err(e) = record_realtime(&plan, &outcome) {
        eprintln!("eddy up: warning: recording the real-time options in run.json: {e:#}");
    }
    if recording {
        if let Err(e) = record::merge_report(&plan.out.join("run.json"), &plan.registry_file(RECORDER_REPORT)) {
            eprintln!("eddy up: warning: the recorder's counts are not in run.json: {e:#}");
        }
    }
    let results = MissionLog::read_stack(&plan.out, &plan.mission.scenario, plan.mission.controller.name())
        .and_then(|(log, file)| log.write_derived(&plan.out).map(|()| (log, file)));
    drop(entry);
    let failure = match &outcome.ending {
        Ending::Failed(why) => Some(anyhow!("run {run}: {why}")),
        _ => None,
    };
    match results {
        Ok((log, file)) => println!("{}", summary(&plan, &outcome, &log, &file, started)),
        Err(e) if failure.is_some() => eprintln!("eddy up: no results: {e:#}"),
        Err(e) => return Err(e.context(format!("run {run}: reading the results in {}", plan.out.display())).into()),
    }
    failure.map_or(Ok(()), |e| Err(Failure::process(e)))
}

/// Refuses to start (exit code 1) when a process with `require_rt = true` would not be
/// permitted its real-time options (the children inherit this process's limits).
fn require_rt(launch: &Launch) -> Result<(), Failure> {
    for role in Role::ALL.into_iter().filter(|r| launch.spec(*r).enabled && launch.spec(*r).require_rt) {
        let refused = launch.spec(role).rt().not_permitted();
        if !refused.is_empty() {
            return Err(anyhow!(
                "processes.{}: real-time options not permitted (require_rt = true): {}; nothing was started \
                 (docs/realtime.md says how to set the limits)",
                role.name(),
                refused.join("; ")
            )
            .into());
        }
    }
    Ok(())
}

/// Adds `realtime` (per process: the options asked for and what it ran with) and `cpu` (per
/// process: the CPU it used) to `run.json`.
fn record_realtime(plan: &Plan, outcome: &Outcome) -> anyhow::Result<()> {
    let path = plan.out.join("run.json");
    let Ok(text) = std::fs::read_to_string(&path) else { return Ok(()) };
    let mut file: serde_json::Value = serde_json::from_str(&text).context("run.json")?;
    if let Some(object) = file.as_object_mut() {
        object.insert("realtime".to_owned(), outcome.realtime.clone());
        object.insert("cpu".to_owned(), outcome.cpu.clone());
    }
    output::write_json(&path, &file)
}

/// After a simulator failure: cuts `timeseries.csv` and `timing.csv` back to their complete
/// rows and writes a `run.json` that says the run was ended by the failure, with the counts
/// read off the rows (no metrics: the simulator computes those). Returns the rows kept.
fn salvage(plan: &Plan, outcome: &Outcome, why: &str) -> anyhow::Result<usize> {
    use eddy_stack::TelemetryRow;
    let mut rows = Vec::new();
    for name in ["timeseries.csv", "timing.csv"] {
        let path = plan.out.join(name);
        let Ok(text) = std::fs::read_to_string(&path) else { continue };
        let complete = text.rfind('\n').map_or("", |end| &text[..=end]);
        let mut lines: Vec<&str> = complete.lines().collect();
        if name == "timeseries.csv" {
            // A row is complete when it parses (a line cut short by the kill does not).
            while lines.len() > 1 && TelemetryRow::parse(lines[lines.len() - 1]).is_err() {
                lines.pop();
            }
            rows = lines.iter().skip(1).filter_map(|l| TelemetryRow::parse(l).ok()).collect();
        }
        let mut kept = lines.join("\n");
        kept.push('\n');
        std::fs::write(&path, kept).with_context(|| format!("rewriting {}", path.display()))?;
    }
    let count = |flag: u32| rows.iter().filter(|r| r.flags & flag != 0).count();
    let file = serde_json::json!({
        "completed": false,
        "ended_by": format!("simulator failure: {why}"),
        "steps": rows.len(),
        "mission_time_s": rows.last().map_or(0.0, |r| r.t),
        "mode": plan.mode.name(),
        "failsafe_cycles": count(1),
        "fallback_cycles": count(2),
        "restarts": outcome.restarts,
        "realtime": outcome.realtime,
        "cpu": outcome.cpu,
    });
    output::write_json(&plan.out.join("run.json"), &file)?;
    Ok(rows.len())
}

/// The launch file with the flags applied.
fn plan(args: &UpArgs) -> Result<Plan, Failure> {
    let mut launch = read_launch(args.launch.as_deref())?;
    launch.run.record = args.record.unwrap_or(launch.run.record);
    let scenario_arg = args.scenario.clone().unwrap_or_else(|| launch.run.scenario.clone());
    let duration = args.duration.or(launch.run.duration_s);
    let scenario = load_scenario(&scenario_arg, duration)?;
    let controller = args.controller.unwrap_or(launch.run.controller);
    let mode = args.mode.unwrap_or(launch.run.mode);
    let run = args.run.clone().unwrap_or_else(generated_name);
    let out = args.out.clone().unwrap_or_else(|| default_out(&run));
    let exe = std::env::current_exe().context("locating the eddy binary")?;
    let at = if args.swap_at.is_empty() { launch.swap.at.clone() } else { args.swap_at.clone() };
    let swaps = SwapPlan { at, ..launch.swap.clone() };
    let mission = MissionConfig::new(scenario, controller);
    swaps.check(mission.plant.ts).map_err(|e| Failure::usage(anyhow!("--swap-at / [swap]: {e}")))?;
    let launch_path = args.launch.clone();
    let progress = !args.quiet;
    Ok(Plan { run, exe, launch, launch_path, scenario_arg, mission, mode, duration, out, swaps, progress })
}

fn read_launch(path: Option<&Path>) -> Result<Launch, Failure> {
    let (text, name) = launch_text(path)?;
    Launch::parse(&text).map_err(|e| Failure::usage(anyhow!("{name}: {e}")))
}

/// The launch file's text, and how to name it.
fn launch_text(path: Option<&Path>) -> Result<(String, String), Failure> {
    let Some(path) = path else { return Ok((launch::DEFAULT.to_owned(), "the built-in launch file".to_owned())) };
    let name = format!("--launch {}", path.display());
    let text = std::fs::read_to_string(path).map_err(|e| Failure::usage(anyhow!("{name}: {e}")))?;
    Ok((text, name))
}

/// The recording's metadata: the run, its settings, the launch file and the command line.
fn metadata(plan: &Plan) -> eddy_flight::Metadata {
    let launch = launch_text(plan.launch_path.as_deref()).map_or_else(|e| e.to_string(), |(text, _)| text);
    let about = flight::About {
        verb: "eddy up",
        run: plan.run.as_str(),
        scenario_arg: &plan.scenario_arg,
        mission: &plan.mission,
        mode: plan.mode.name(),
        launch: Some(&launch),
    };
    let mut records = flight::metadata(&about);
    let command: Vec<String> = std::env::args().collect();
    records.entry("run".into()).or_default().insert("command".into(), command.join(" "));
    records
}

/// Refuses an output directory this user cannot write into (the recorder would fail at its
/// start, after the stack is up).
fn check_writable(dir: &Path) -> Result<(), Failure> {
    let probe = dir.join(".eddy-write-probe");
    std::fs::write(&probe, b"")
        .and_then(|()| std::fs::remove_file(&probe))
        .map_err(|e| Failure::output_dir(anyhow!("--out {}: cannot write into it: {e}", dir.display())))
}

/// `out/up-<run>`, or `out/<run>` for a name that starts with `up-` already (a generated one).
fn default_out(run: &RunName) -> PathBuf {
    let name = run.as_str();
    Path::new("out").join(if name.starts_with("up-") { name.to_owned() } else { format!("up-{name}") })
}

/// `up-<hhmmss UTC>-<pid mod 1000>`.
fn generated_name() -> RunName {
    let day_s = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs() % 86_400);
    let name = format!("up-{:02}{:02}{:02}-{}", day_s / 3600, day_s / 60 % 60, day_s % 60, std::process::id() % 1000);
    RunName::new(&name).expect("generated run names are valid")
}

fn summary(plan: &Plan, outcome: &Outcome, log: &MissionLog, file: &RunFile, started: Instant) -> String {
    let how = match outcome.ending {
        Ending::Finished if file.completed => "completed the mission".to_owned(),
        Ending::Finished => "reached the time limit".to_owned(),
        Ending::Stopped(by) => format!("was stopped {by}"),
        Ending::Failed(_) => "failed".to_owned(),
    };
    let m = log.metrics_file();
    format!(
        "run {} ({} / {}, {}) {how} after {} cycles (t = {:.1} s): cross-track RMSE {:.2} m, \
         E_total {:.3e} J; {} missed deadlines, {} failsafe, {} fallback cycles, {} MPC failures, \
         {} MPC cold starts, {} cut by the MPC's time budget; {} restarts; wall time {:.1} s; results in {}",
        plan.run,
        m.scenario,
        m.controller,
        file.mode,
        file.steps,
        m.mission_time_s,
        m.metrics.rmse_m,
        m.metrics.e_total_j,
        file.missed_deadlines,
        file.failsafe_cycles,
        file.fallback_cycles,
        m.mpc_failures,
        m.mpc_cold_starts,
        m.mpc_budget_cycles,
        outcome.restarts,
        started.elapsed().as_secs_f64(),
        plan.out.display()
    )
}
