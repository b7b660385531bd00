use std::fmt::Write as _;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use anyhow::anyhow;
use eddy_flight::replay::{self, Replay, Service};
use eddy_flight::{metadata_record, Entry, Flight, FlightFile, Metadata};
use eddy_stack::{ControllerKind, MissionConfig, Scenario};

use crate::exit::{self, Failure};
use crate::output;
use crate::plot::{self, Line, Panel};

/// Fly one stage again on a recorded flight: "what would this controller have done on it".
///
/// `eddy replay FILE.mcap --service observer|mpc` reads flight.mcap (of `eddy up` or `eddy
/// mission`) and feeds the recorded inputs of that service to its stage in this one process,
/// in the recorded order, with the recorded sequence numbers, simulated times and observer
/// generations: the observer gets every measurement; the MPC every measurement with the
/// estimate its recorded command was computed from (the fallback estimate where the command
/// says it had none). The settings are the recording's own (its `settings` metadata).
///
/// Without --scenario it reports whether every output equals the recorded one bit for bit
/// (stage stamps and solve times, which are wall-clock, aside), or the first one that differs
/// and in which field; exit code 1 if they differ. With --scenario S.toml (keys laid over
/// the recorded settings, e.g. an MPC weight) it writes into --out:
///   replay.csv    per cycle: seq, t, the recorded and the replayed outputs (the MPC's
///                 command, or the observer's d̂)
///   replay.mcap   the recorded inputs with the replayed outputs on their topic, for Foxglove
///   replay.png    the recorded and the replayed outputs against time
/// The replay is open loop: the vehicle flew the recorded commands, so it shows what the
/// stage would have put out on that flight, not where the vehicle would then have gone.
#[derive(Debug, clap::Args)]
#[command(verbatim_doc_comment, after_long_help = exit::help())]
pub struct ReplayArgs {
    /// The recording (flight.mcap)
    file: PathBuf,
    /// The stage to fly again
    #[arg(long, value_enum)]
    service: ServiceArg,
    /// New settings: a scenario file's keys laid over the recorded settings, e.g. only
    /// `[mpc.weights]` with `r0 = [300.0, 300.0, 300.0]` [default: the recording's]
    #[arg(long, value_name = "S.toml")]
    scenario: Option<String>,
    /// Output directory of replay.csv, replay.mcap and replay.png [default: replay-<service>
    /// beside FILE]
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Overwrite a replay already in --out
    #[arg(long)]
    force: bool,
}

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum ServiceArg {
    Observer,
    Mpc,
}

pub fn run(args: &ReplayArgs) -> Result<(), Failure> {
    let flight = Flight::read(&args.file).map_err(|e| Failure::usage(anyhow!("{e}")))?;
    if let Some(why) = &flight.truncated {
        eprintln!("eddy replay: warning: {} is cut short ({why}); replaying what it holds", args.file.display());
    }
    let controller: ControllerKind = flight
        .meta("run", "controller")
        .ok_or_else(|| Failure::usage(anyhow!("{}: no run.controller metadata", args.file.display())))?
        .parse()
        .map_err(|e: String| Failure::usage(anyhow!("{}: run.controller: {e}", args.file.display())))?;
    let recorded = recorded_scenario(&flight, &args.file)?;
    let scenario = match &args.scenario {
        Some(path) => {
            let text = std::fs::read_to_string(path).map_err(|e| Failure::usage(anyhow!("--scenario {path}: {e}")))?;
            recorded.overlaid(&text).map_err(|e| Failure::usage(anyhow!("--scenario {path}: {e}")))?
        }
        None => recorded,
    };
    let config = MissionConfig::new(scenario, controller);
    let service = match args.service {
        ServiceArg::Observer => Service::Observer,
        ServiceArg::Mpc => Service::Mpc,
    };
    let replay = match service {
        Service::Observer => replay::observer(&flight, &config),
        Service::Mpc => replay::mpc(&flight, &config),
    }
    .map_err(|e| Failure::usage(anyhow!("{}: {e}", args.file.display())))?;
    println!("{}", summary(service, &replay));
    if args.scenario.is_none() {
        return if replay.bit_identical() {
            Ok(())
        } else {
            Err(anyhow!("the replayed {} differs from the recording", service.name()).into())
        };
    }
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| args.file.parent().unwrap_or(Path::new(".")).join(format!("replay-{}", service.name())));
    output::prepare_dir(&dir, "replay.csv", args.force)?;
    write_csv(&dir.join("replay.csv"), &replay)?;
    write_mcap(&dir.join("replay.mcap"), &flight, service, &replay, &args.file, &config)?;
    figure(&dir.join("replay.png"), service, &replay)?;
    println!("replay.csv, replay.mcap and replay.png in {}", dir.display());
    Ok(())
}

/// The settings the flight was flown with: its `settings` metadata, a scenario file.
fn recorded_scenario(flight: &Flight, file: &Path) -> Result<Scenario, Failure> {
    let text = flight
        .meta("settings", "toml")
        .ok_or_else(|| Failure::usage(anyhow!("{}: no settings metadata to replay with", file.display())))?;
    Scenario::from_toml(text).map_err(|e| Failure::usage(anyhow!("{}: the recorded settings: {e}", file.display())))
}

/// `replayed the mpc on 6000 cycles: bit-identical` or the first difference.
fn summary(service: Service, replay: &Replay) -> String {
    let mut line = format!("replayed the {} on {} recorded cycles", service.name(), replay.compared);
    if !replay.resumed.is_empty() {
        let _ = write!(line, " (resumed a new generation at cycles {:?})", replay.resumed);
    }
    if replay.missing > 0 {
        let _ = write!(line, "; {} cycles lack a recorded input or output", replay.missing);
    }
    match &replay.first_difference {
        None if replay.bit_identical() => line += ": bit-identical to the recording",
        None => line += ": equal where compared",
        Some(d) => {
            let _ = write!(
                line,
                ": {} of {} equal; the first difference at cycle {} (t = {} s): {} recorded {:e}, replayed {:e}",
                replay.identical, replay.compared, d.seq, d.t, d.field, d.recorded, d.replayed
            );
        }
    }
    line
}

fn write_csv(path: &Path, replay: &Replay) -> anyhow::Result<()> {
    let mut text = String::from("seq,t");
    for prefix in ["recorded", "replayed"] {
        for c in &replay.columns {
            let _ = write!(text, ",{prefix}_{c}");
        }
    }
    text.push('\n');
    for (seq, t, recorded, replayed) in &replay.rows {
        let _ = write!(text, "{seq},{t}");
        for v in recorded.iter().chain(replayed) {
            let _ = write!(text, ",{v}");
        }
        text.push('\n');
    }
    std::fs::write(path, text).map_err(|e| anyhow!("cannot write {}: {e}", path.display()))
}

/// The recorded inputs with the replayed outputs in place of the recorded ones.
fn write_mcap(
    path: &Path,
    flight: &Flight,
    service: Service,
    replay: &Replay,
    source: &Path,
    config: &MissionConfig,
) -> anyhow::Result<()> {
    let mut metadata = Metadata::new();
    for name in ["run", "clock"] {
        if let Some(record) = flight.metadata.get(name) {
            metadata.insert(name.into(), record.clone());
        }
    }
    let settings = eddy_stack::settings::to_toml(
        &eddy_stack::settings::effective(&config.scenario, config.controller),
        &[format!("eddy replay --service {}", service.name())],
    );
    metadata.insert("settings".into(), metadata_record([("toml", settings)]));
    metadata.insert(
        "replay".into(),
        metadata_record([("service", service.name().to_owned()), ("source", source.display().to_string())]),
    );
    let file = File::create(path).map_err(|e| anyhow!("{}: {e}", path.display()))?;
    let mut out = FlightFile::new(BufWriter::new(file), &metadata).map_err(|e| anyhow!("{}: {e}", path.display()))?;
    let ns = |t: f64| (t.max(0.0) * 1e9).round() as u64;
    let mut entries: Vec<Entry> = flight.measurements.iter().map(|m| Entry::Measurement(*m)).collect();
    match service {
        Service::Observer => {
            entries.extend(replay.estimates.iter().map(|e| Entry::Estimate(*e)));
            entries.extend(flight.commands.iter().map(|c| Entry::Command(*c)));
        }
        Service::Mpc => {
            entries.extend(flight.estimates.iter().map(|e| Entry::Estimate(*e)));
            entries.extend(replay.commands.iter().map(|c| Entry::Command(*c)));
        }
    }
    entries.sort_by(|a, b| sim_time(a).total_cmp(&sim_time(b)));
    for entry in &entries {
        out.write(entry, ns(sim_time(entry))).map_err(|e| anyhow!("{}: {e}", path.display()))?;
    }
    out.finish().map_err(|e| anyhow!("{}: {e}", path.display()))?;
    Ok(())
}

fn sim_time(entry: &Entry) -> f64 {
    match entry {
        Entry::Measurement(m) => m.header.sim_time_s,
        Entry::Estimate(e) => e.header.sim_time_s,
        Entry::Command(c) => c.header.sim_time_s,
        Entry::Cycle(c) => c.header.sim_time_s,
        Entry::Telemetry { t, .. } => *t,
        Entry::Event(e) => e.t,
    }
}

/// One panel per output value: recorded and replayed against time.
fn figure(path: &Path, service: Service, replay: &Replay) -> anyhow::Result<()> {
    const COMMAND: [(&str, &str); 3] = [("thrust", "N"), ("stern plane δ_s", "rad"), ("rudder δ_r", "rad")];
    const DOF: [&str; 6] = ["d̂ x", "d̂ y", "d̂ z", "d̂ φ", "d̂ θ", "d̂ ψ"];
    let titles: Vec<(String, &str)> = match service {
        Service::Mpc => COMMAND.iter().map(|(t, u)| (format!("command: {t}"), *u)).collect(),
        Service::Observer => {
            DOF.iter().enumerate().map(|(j, t)| (t.to_string(), if j < 3 { "m/s²" } else { "rad/s²" })).collect()
        }
    };
    let series = |j: usize, replayed: bool| -> Vec<(f64, f64)> {
        replay.rows.iter().map(|(_, t, a, b)| (*t, if replayed { b[j] } else { a[j] })).collect()
    };
    let panels: Vec<Panel> = titles
        .iter()
        .enumerate()
        .map(|(j, (title, unit))| Panel {
            title,
            y_label: unit,
            lines: vec![
                Line { label: "recorded", points: series(j, false) },
                Line { label: "replayed (new settings)", points: series(j, true) },
            ],
        })
        .collect();
    let (cols, size) = match service {
        Service::Mpc => (1, (1400, 1100)),
        Service::Observer => (2, (1600, 1200)),
    };
    plot::png(path, size, |area| plot::panels(area, &panels, cols))
}
