//! What `eddy mission` and `eddy up` record beside their CSV files: `flight.mcap` (the
//! `eddy-flight` crate), its metadata (the run, its settings as a scenario file, the launch
//! file, the commit), and the check that the output directory can take it.

use std::path::Path;

use anyhow::anyhow;
use eddy_flight::{metadata_record, Entry, Event, Events, Metadata, Recorder, Report};
use eddy_shared_types::{monotonic_ns, Cycle};
use eddy_stack::swap::SwapEvent;
use eddy_stack::{settings, CycleRecord, MissionConfig, TelemetryRow};

use crate::command::latency::GIT_COMMIT;
use crate::exit::Failure;

/// The recording's file name in the output directory.
pub const FILE: &str = "flight.mcap";

/// Bytes of `flight.mcap` per control cycle, an upper bound with a margin (docs/results.md
/// has the measured size per hour of flight).
const BYTES_PER_CYCLE: u64 = 2_048;
/// Room a run needs beyond its recording (the CSV files, the figures).
const BYTES_BESIDE: u64 = 64 << 20;

/// What a run records beside its CSV files (`--record`, the launch file's `[run] record`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Record {
    /// flight.mcap: every sample on its topic, the telemetry and the events (Foxglove reads it)
    #[default]
    Mcap,
    /// Nothing beyond the CSV files
    None,
}

/// Who recorded what: the run's identity and its settings.
pub struct About<'a> {
    /// `eddy mission` or `eddy up`.
    pub verb: &'a str,
    pub run: &'a str,
    /// `--scenario` as given: a built-in name or a file.
    pub scenario_arg: &'a str,
    pub mission: &'a MissionConfig,
    pub mode: &'a str,
    /// The launch file's text (`eddy up`).
    pub launch: Option<&'a str>,
}

/// The metadata records: `run`, `settings` (the effective settings as a scenario file, which
/// `eddy replay` flies again), `scenario` (the file given, if one was) and `launch`.
pub fn metadata(about: &About) -> Metadata {
    let m = about.mission;
    let scenario = &m.scenario;
    let mut records = Metadata::new();
    records.insert(
        "run".into(),
        metadata_record([
            ("verb", about.verb.to_owned()),
            ("run", about.run.to_owned()),
            ("scenario", scenario.name.clone()),
            ("controller", m.controller.name().to_owned()),
            ("mode", about.mode.to_owned()),
            ("duration_s", scenario.duration_s.to_string()),
            ("control_period_s", m.plant.ts.to_string()),
            ("git_commit", GIT_COMMIT.to_owned()),
            ("eddy_version", env!("CARGO_PKG_VERSION").to_owned()),
        ]),
    );
    let header = [format!("{} --scenario {} --controller {}", about.verb, about.scenario_arg, m.controller)];
    let toml = settings::to_toml(&settings::effective(scenario, m.controller), &header);
    records.insert("settings".into(), metadata_record([("toml", toml)]));
    if let Some(text) =
        about.scenario_arg.ends_with(".toml").then(|| std::fs::read_to_string(about.scenario_arg).ok()).flatten()
    {
        records.insert("scenario".into(), metadata_record([("path", about.scenario_arg.to_owned()), ("toml", text)]));
    }
    if let Some(launch) = about.launch {
        records.insert("launch".into(), metadata_record([("toml", launch.to_owned())]));
    }
    records
}

/// Refuses a directory without room for `cycles` cycles of recording (a full disk is an error
/// before the run, not in the middle of it).
pub fn check_room(dir: &Path, cycles: u64) -> Result<(), Failure> {
    let need = cycles * BYTES_PER_CYCLE + BYTES_BESIDE;
    let free = free_bytes(dir).map_err(|e| Failure::output_dir(anyhow!("--out {}: {e}", dir.display())))?;
    if free < need {
        return Err(Failure::output_dir(anyhow!(
            "--out {}: {} MB free, the run needs about {} MB ({} cycles of {FILE} and the results); \
             free some space or pass --record none",
            dir.display(),
            free >> 20,
            need >> 20,
            cycles
        )));
    }
    Ok(())
}

/// Bytes free for an unprivileged writer on the file system of `dir`.
fn free_bytes(dir: &Path) -> std::io::Result<u64> {
    use std::os::unix::ffi::OsStrExt;
    let path = std::ffi::CString::new(dir.as_os_str().as_bytes()).map_err(std::io::Error::other)?;
    let mut stat: libc::statvfs = unsafe { std::mem::zeroed() };
    // SAFETY: a valid C string and a writable statvfs for the duration of the call.
    if unsafe { libc::statvfs(path.as_ptr(), &mut stat) } != 0 {
        return Err(std::io::Error::last_os_error());
    }
    Ok(stat.f_bavail as u64 * stat.f_frsize as u64)
}

/// Starts `dir/flight.mcap`; an unwritable directory is an output-directory error.
pub fn start(dir: &Path, metadata: &Metadata) -> Result<Recorder, Failure> {
    Recorder::create(&dir.join(FILE), metadata).map_err(|e| Failure::output_dir(anyhow!("cannot record: {e}")))
}

/// An in-process mission's recording: its samples as the stack's processes would publish them
/// (the cycle record being the applied command's header), its rows and their events.
pub struct MissionRecorder {
    recorder: Recorder,
    events: Events,
    found: Vec<Event>,
    line: String,
}

impl MissionRecorder {
    pub fn new(recorder: Recorder) -> Self {
        Self { recorder, events: Events::default(), found: Vec::new(), line: String::new() }
    }

    /// Records one cycle; the log times are when it was recorded (nothing is stamped in process).
    pub fn cycle(&mut self, record: &CycleRecord) {
        let now = monotonic_ns();
        let cycle = Cycle { header: record.command.header, flags: 0, reserved: 0 };
        for entry in [
            Entry::Measurement(record.measurement),
            Entry::Estimate(record.estimate),
            Entry::Command(record.command),
            Entry::Cycle(cycle),
        ] {
            self.recorder.record(entry, now);
        }
        self.events.command(&record.command, &mut self.found);
        self.row(record.step, &record.row, now);
    }

    fn row(&mut self, step: u64, row: &TelemetryRow, now: u64) {
        self.line.clear();
        row.write(&mut self.line);
        self.recorder.record(Entry::Telemetry { t: row.t, line: self.line.clone() }, now);
        self.events.row(step, row, &mut self.found);
        for event in self.found.drain(..) {
            self.recorder.record(Entry::Event(event), now);
        }
    }

    /// Closes the file, with the swaps that were abandoned among the events.
    pub fn finish(mut self, swaps: &[SwapEvent], ts: f64) -> Report {
        for swap in swaps {
            self.events.swap(swap, ts, &mut self.found);
        }
        self.events.finish(&mut self.found);
        let now = monotonic_ns();
        for event in self.found.drain(..) {
            self.recorder.record(Entry::Event(event), now);
        }
        self.recorder.finish()
    }
}

/// One line on what was recorded: `recorded flight.mcap: N messages, X MB[; problems]`.
pub fn summary(report: &Report) -> String {
    let messages: u64 = report.messages.values().sum();
    let mut line = format!(
        "recorded {}: {messages} messages, {:.2} MB",
        report.path.display(),
        report.bytes as f64 / (1u64 << 20) as f64
    );
    if report.lost + report.dropped + report.write_failures > 0 {
        line += &format!(
            "; {} samples lost, {} dropped, {} failed writes{}",
            report.lost,
            report.dropped,
            report.write_failures,
            report.first_failure.as_ref().map_or(String::new(), |e| format!(" (first: {e})"))
        );
    }
    if report.out_of_sequence > 0 {
        line += &format!("; {} samples out of sequence (recorded, not followed)", report.out_of_sequence);
    }
    line
}
