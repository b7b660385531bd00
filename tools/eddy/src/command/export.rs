use std::fs::File;
use std::io::{BufRead, BufReader, BufWriter};
use std::path::{Path, PathBuf};

use anyhow::{anyhow, Context};
use eddy_flight::export::{Rows, NOTE};
use eddy_flight::{metadata_record, FlightFile, Metadata};
use eddy_stack::{telemetry, TelemetryRow};

use crate::command::latency::GIT_COMMIT;
use crate::exit::{self, Failure};
use crate::flight::FILE;

/// Write flight.mcap for an older run, from its timeseries.csv (Foxglove, PlotJuggler).
///
/// `eddy export DIR --mcap` reads DIR/timeseries.csv (of `eddy mission` or `eddy up`) and
/// writes DIR/flight.mcap with the topics a recorded run has, each with its JSON Schema:
///   /eddy/telemetry   every row, one number per column
///   /eddy/events      the failsafe and fallback periods and the observer generations
///   /eddy/measurement, /eddy/estimate, /eddy/command, /eddy/cycle   one per row, rebuilt
///                     from its columns: the fields a row does not have (stage stamps,
///                     the ESO states, ν_r, solve times) are 0, and the file's `export`
///                     metadata record says so
/// Log and publish times are the simulated time. DIR/run.json and DIR/metrics.json, if
/// there, are the metadata records `run_json` and `metrics`. A row that does not parse is an error naming its line.
#[derive(Debug, clap::Args)]
#[command(verbatim_doc_comment, after_long_help = exit::help())]
pub struct ExportArgs {
    /// The run's output directory (it has timeseries.csv)
    dir: PathBuf,
    /// Write DIR/flight.mcap (the one format there is; say it, so a later one can be chosen)
    #[arg(long, required = true)]
    mcap: bool,
    /// Write the file here instead of DIR/flight.mcap
    #[arg(long, value_name = "FILE.mcap")]
    out: Option<PathBuf>,
    /// Overwrite a flight.mcap already there
    #[arg(long)]
    force: bool,
}

pub fn run(args: &ExportArgs) -> Result<(), Failure> {
    let csv = args.dir.join("timeseries.csv");
    let file = File::open(&csv).map_err(|e| Failure::usage(anyhow!("{}: {e}", csv.display())))?;
    let out = args.out.clone().unwrap_or_else(|| args.dir.join(FILE));
    if out.exists() && !args.force {
        return Err(Failure::output_dir(anyhow!("{} exists; pass --force to overwrite it", out.display())));
    }
    let metadata = metadata(&args.dir);
    let writer = File::create(&out).map_err(|e| Failure::output_dir(anyhow!("{}: {e}", out.display())))?;
    let mut flight =
        FlightFile::new(BufWriter::new(writer), &metadata).map_err(|e| anyhow!("{}: {e}", out.display()))?;
    let (rows, messages) = export(BufReader::new(file), &csv, &mut flight)?;
    flight.finish().map_err(|e| anyhow!("{}: {e}", out.display()))?;
    let bytes = std::fs::metadata(&out).map_or(0, |m| m.len());
    println!(
        "exported {} rows of {} into {}: {messages} messages, {:.2} MB",
        rows,
        csv.display(),
        out.display(),
        bytes as f64 / (1u64 << 20) as f64
    );
    Ok(())
}

/// Every row of `csv` into `flight`; returns the rows and messages written.
fn export<W: std::io::Write + std::io::Seek>(
    csv: impl BufRead,
    path: &Path,
    flight: &mut FlightFile<W>,
) -> Result<(u64, u64), Failure> {
    let mut lines = csv.lines();
    let header = lines.next().transpose().with_context(|| path.display().to_string())?.unwrap_or_default();
    if header.trim_end() != telemetry::header() {
        return Err(Failure::usage(anyhow!(
            "{}: line 1 is not the header of a timeseries.csv of this eddy",
            path.display()
        )));
    }
    let (mut rows, mut messages, mut t) = (Rows::new(), 0, 0.0);
    let mut k = 0;
    for line in lines {
        let line = line.with_context(|| path.display().to_string())?;
        let row = TelemetryRow::parse(&line)
            .map_err(|e| Failure::usage(anyhow!("{} line {}: {e}", path.display(), k + 2)))?;
        t = row.t;
        for (entry, ns) in rows.row(k, &row, &line) {
            flight.write(&entry, ns).map_err(|e| anyhow!("writing row {k}: {e}"))?;
            messages += 1;
        }
        k += 1;
    }
    for (entry, ns) in rows.finish(t) {
        flight.write(&entry, ns).map_err(|e| anyhow!("writing the last events: {e}"))?;
        messages += 1;
    }
    Ok((k, messages))
}

/// What the file says of itself: it was exported, from where, by which eddy, and the run's
/// run.json and metrics.json if they are there.
fn metadata(dir: &Path) -> Metadata {
    let mut records = Metadata::new();
    records.insert(
        "run".into(),
        metadata_record([
            ("verb", "eddy export".to_owned()),
            ("source", dir.display().to_string()),
            ("git_commit", GIT_COMMIT.to_owned()),
            ("eddy_version", env!("CARGO_PKG_VERSION").to_owned()),
        ]),
    );
    records.insert("export".into(), metadata_record([("samples", NOTE.to_owned())]));
    let clock = "simulated time (ns): an export has no stage stamps";
    records
        .insert("clock".into(), metadata_record([("log_time", clock.to_owned()), ("publish_time", clock.to_owned())]));
    for (file, record) in [("run.json", "run_json"), ("metrics.json", "metrics")] {
        if let Ok(text) = std::fs::read_to_string(dir.join(file)) {
            records.insert(record.into(), metadata_record([("json", text)]));
        }
    }
    records
}
