//! `flight.mcap`: one channel per topic, each with its JSON Schema, zstd chunks, the run's
//! metadata; written on a thread of its own (at a lower priority) behind a bounded queue, so
//! that neither encoding nor a slow disk holds up whoever records. A write that fails is
//! counted, never fatal.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{self, BufWriter, Seek, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};
use std::thread::JoinHandle;

use eddy_shared_types::{monotonic_ns, Command, Cycle, Estimate, Measurement};
use mcap::records::{MessageHeader, Metadata as McapMetadata};
use serde::Serialize;

use crate::events::Event;
use crate::json;

/// Entries the queue holds before new ones are dropped (and counted): minutes of a realtime
/// flight, seconds of a lockstep one.
pub const QUEUE: usize = 65_536;
/// The writer thread's nice value: it yields the cores to the stack's cycle.
const NICE: libc::c_int = 10;

/// The topics of `flight.mcap`, in channel order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Topic {
    Measurement,
    Estimate,
    Command,
    Cycle,
    Telemetry,
    Events,
}

impl Topic {
    pub const ALL: [Topic; 6] =
        [Self::Measurement, Self::Estimate, Self::Command, Self::Cycle, Self::Telemetry, Self::Events];

    pub fn name(self) -> &'static str {
        match self {
            Self::Measurement => "/eddy/measurement",
            Self::Estimate => "/eddy/estimate",
            Self::Command => "/eddy/command",
            Self::Cycle => "/eddy/cycle",
            Self::Telemetry => "/eddy/telemetry",
            Self::Events => "/eddy/events",
        }
    }

    /// The schema's name and its JSON Schema document.
    fn schema(self) -> (&'static str, Vec<u8>) {
        let columns = eddy_stack::telemetry::header();
        let columns: Vec<&str> = columns.split(',').collect();
        match self {
            Self::Measurement => ("eddy.Measurement", json::schema::<Measurement>("the simulator's measurement")),
            Self::Estimate => ("eddy.Estimate", json::schema::<Estimate>("the observer's estimate")),
            Self::Command => ("eddy.Command", json::schema::<Command>("the MPC's command")),
            Self::Cycle => ("eddy.Cycle", json::schema::<Cycle>("the simulator's record of a closed cycle")),
            Self::Telemetry => ("eddy.Telemetry", json::telemetry_schema(&columns)),
            Self::Events => ("foxglove.Log", Event::schema()),
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// One message for the file.
#[derive(Clone, Debug)]
pub enum Entry {
    Measurement(Measurement),
    Estimate(Estimate),
    Command(Command),
    Cycle(Cycle),
    /// A `timeseries.csv` row (without its newline) and its simulated time.
    Telemetry {
        t: f64,
        line: String,
    },
    Event(Event),
}

impl Entry {
    fn topic(&self) -> Topic {
        match self {
            Self::Measurement(_) => Topic::Measurement,
            Self::Estimate(_) => Topic::Estimate,
            Self::Command(_) => Topic::Command,
            Self::Cycle(_) => Topic::Cycle,
            Self::Telemetry { .. } => Topic::Telemetry,
            Self::Event(_) => Topic::Events,
        }
    }

    /// The stamp of the stage that published the sample (CLOCK_MONOTONIC ns), 0 if none.
    fn stamp(&self) -> u64 {
        match self {
            Self::Measurement(m) => m.header.stamps.measurement_published_ns,
            Self::Estimate(e) => e.header.stamps.estimate_published_ns,
            Self::Command(c) => c.header.stamps.command_published_ns,
            Self::Cycle(c) => match c.header.stamps.command_received_ns {
                0 => c.header.stamps.measurement_published_ns,
                ns => ns,
            },
            Self::Telemetry { .. } | Self::Event(_) => 0,
        }
    }

    /// Simulated time (s).
    fn sim_time(&self) -> f64 {
        match self {
            Self::Measurement(m) => m.header.sim_time_s,
            Self::Estimate(e) => e.header.sim_time_s,
            Self::Command(c) => c.header.sim_time_s,
            Self::Cycle(c) => c.header.sim_time_s,
            Self::Telemetry { t, .. } => *t,
            Self::Event(e) => e.t,
        }
    }

    fn encode(&self, columns: &[&str]) -> Vec<u8> {
        match self {
            Self::Measurement(m) => json::encode(m),
            Self::Estimate(e) => json::encode(e),
            Self::Command(c) => json::encode(c),
            Self::Cycle(c) => json::encode(c),
            // A row that does not fit the header is recorded as what it is: text.
            Self::Telemetry { line, .. } => json::telemetry(columns, line)
                .unwrap_or_else(|e| serde_json::to_vec(&serde_json::json!({ "invalid_row": line, "why": e })).unwrap()),
            Self::Event(e) => e.encode(),
        }
    }
}

/// The MCAP metadata records: name → key → value.
pub type Metadata = BTreeMap<String, BTreeMap<String, String>>;

/// One metadata record from its key-value pairs.
pub fn metadata_record<const N: usize>(pairs: [(&str, String); N]) -> BTreeMap<String, String> {
    pairs.into_iter().map(|(k, v)| (k.to_owned(), v)).collect()
}

/// An open `flight.mcap` on any seekable writer.
pub struct FlightFile<W: Write + Seek> {
    mcap: mcap::Writer<W>,
    channels: [u16; 6],
    sequence: u32,
    columns: String,
}

impl<W: Write + Seek> FlightFile<W> {
    /// Starts the file: header, schemas, channels, then `metadata` (and, unless it has one, a
    /// `clock` record that says what the two timestamps are: the stages' monotonic stamps and the
    /// simulated time).
    pub fn new(w: W, metadata: &Metadata) -> mcap::McapResult<Self> {
        let options = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(1) // the fastest level: the recorder shares the cores with the cycle
            .compression_threads(0) // on this thread only: the cores are the cycle's
            .profile("")
            .library(concat!("eddy ", env!("CARGO_PKG_VERSION")));
        let mut mcap = options.create(w)?;
        let mut channels = [0; 6];
        for topic in Topic::ALL {
            let (name, schema) = topic.schema();
            let schema_id = mcap.add_schema(name, "jsonschema", &schema)?;
            channels[topic.index()] = mcap.add_channel(schema_id, topic.name(), "json", &BTreeMap::new())?;
        }
        let mut records = metadata.clone();
        records.entry("clock".into()).or_insert_with(clock);
        for (name, metadata) in records {
            mcap.write_metadata(&McapMetadata { name, metadata })?;
        }
        Ok(Self { mcap, channels, sequence: 0, columns: eddy_stack::telemetry::header() })
    }

    /// Writes `entry` with log time `log_ns` (its stage's stamp if it has one).
    pub fn write(&mut self, entry: &Entry, log_ns: u64) -> mcap::McapResult<()> {
        let columns: Vec<&str> = self.columns.split(',').collect();
        let data = entry.encode(&columns);
        self.sequence = self.sequence.wrapping_add(1);
        let header = MessageHeader {
            channel_id: self.channels[entry.topic().index()],
            sequence: self.sequence,
            log_time: log_time(entry, log_ns),
            publish_time: (entry.sim_time().max(0.0) * 1e9).round() as u64,
        };
        self.mcap.write_to_known_channel(&header, &data)
    }

    /// Ends the current chunk and flushes it to the writer: what is written so far is readable.
    pub fn flush(&mut self) -> mcap::McapResult<()> {
        self.mcap.flush()
    }

    /// Writes the summary and the footer.
    pub fn finish(mut self) -> mcap::McapResult<W> {
        self.mcap.finish()?;
        Ok(self.mcap.into_inner())
    }
}

/// The log time: the stage's stamp if the sample has one, else `fallback` (when it was
/// received or made).
fn log_time(entry: &Entry, fallback: u64) -> u64 {
    match entry.stamp() {
        0 => fallback,
        ns => ns,
    }
}

/// What the timestamps are, and the wall-clock time of the monotonic clock's zero.
fn clock() -> BTreeMap<String, String> {
    let unix_ns = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos());
    let epoch = unix_ns.saturating_sub(u128::from(monotonic_ns()));
    BTreeMap::from([
        ("log_time".into(), "CLOCK_MONOTONIC ns of the stage that published the sample".into()),
        ("publish_time".into(), "simulated time (ns)".into()),
        ("monotonic_zero_unix_ns".into(), epoch.to_string()),
    ])
}

/// How late the writer was: publication (log time) to written, ms.
#[derive(Serialize, Clone, Copy, Debug, Default, PartialEq)]
pub struct Lag {
    pub p50: f64,
    pub p99: f64,
    pub max: f64,
}

/// What the recorder did, for `run.json`.
#[derive(Serialize, Clone, Debug, Default, PartialEq)]
pub struct Report {
    pub path: PathBuf,
    /// Messages written, per topic.
    pub messages: BTreeMap<&'static str, u64>,
    /// Samples never received: gaps in the measurements' and cycles' sequence numbers (set by
    /// whoever receives them).
    pub lost: u64,
    /// Measurements and cycle records out of sequence: old, or more than `MAX_LEAD` cycles
    /// ahead of the last one followed (recorded, but no gap counted for them).
    pub out_of_sequence: u64,
    /// Times a sequence was taken up again after a jump (a run of samples ahead).
    pub resyncs: u64,
    /// Entries dropped because the queue to the writer was full.
    pub dropped: u64,
    /// Writes that failed (the entry is lost; the recording goes on).
    pub write_failures: u64,
    pub first_failure: Option<String>,
    pub lag_ms: Lag,
    /// The file's size at the end.
    pub bytes: u64,
}

/// The recorder: a queue to a writer thread that owns the file.
pub struct Recorder {
    tx: SyncSender<(Entry, u64)>,
    thread: JoinHandle<Report>,
    dropped: u64,
}

impl Recorder {
    /// Creates `path` and starts the file on this thread (so an unwritable directory is an error
    /// here, before anything flies), then hands it to the writer thread.
    pub fn create(path: &Path, metadata: &Metadata) -> io::Result<Self> {
        let file = File::create(path).map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", path.display())))?;
        let flight = FlightFile::new(BufWriter::new(file), metadata)
            .and_then(|mut f| f.flush().map(|()| f))
            .map_err(|e| io::Error::other(format!("{}: {e}", path.display())))?;
        let (tx, rx) = mpsc::sync_channel(QUEUE);
        let path = path.to_owned();
        let thread =
            std::thread::Builder::new().name("flight-writer".into()).spawn(move || write_all(flight, rx, path))?;
        Ok(Self { tx, thread, dropped: 0 })
    }

    /// Queues `entry`, received (or made) at `received_ns`; a full queue drops it (counted).
    pub fn record(&mut self, entry: Entry, received_ns: u64) {
        match self.tx.try_send((entry, received_ns)) {
            Ok(()) => {}
            Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) => self.dropped += 1,
        }
    }

    /// Writes what is queued, closes the file and reports.
    pub fn finish(self) -> Report {
        let Self { tx, thread, dropped } = self;
        drop(tx);
        let mut report = thread.join().unwrap_or_else(|_| Report {
            write_failures: 1,
            first_failure: Some("the writer thread panicked".into()),
            ..Report::default()
        });
        report.dropped = dropped;
        report
    }
}

/// The writer thread: every entry until the queue closes, then the summary.
fn write_all(mut flight: FlightFile<BufWriter<File>>, rx: Receiver<(Entry, u64)>, path: PathBuf) -> Report {
    // SAFETY: plain syscalls; on Linux a thread's nice value is its own.
    unsafe {
        let tid = libc::syscall(libc::SYS_gettid) as libc::id_t;
        libc::setpriority(libc::PRIO_PROCESS, tid, NICE);
    }
    let mut report = Report { path: path.clone(), ..Report::default() };
    let mut lags_us: Vec<u32> = Vec::new();
    let fail = |report: &mut Report, e: mcap::McapError| {
        report.write_failures += 1;
        report.first_failure.get_or_insert_with(|| e.to_string());
    };
    for (entry, received_ns) in rx {
        match flight.write(&entry, received_ns) {
            Ok(()) => *report.messages.entry(entry.topic().name()).or_default() += 1,
            Err(e) => fail(&mut report, e),
        }
        let lag = monotonic_ns().saturating_sub(log_time(&entry, received_ns));
        lags_us.push(u32::try_from(lag / 1000).unwrap_or(u32::MAX));
    }
    match flight.finish().and_then(|mut w| w.flush().map_err(Into::into)) {
        Ok(()) => {}
        Err(e) => fail(&mut report, e),
    }
    report.bytes = std::fs::metadata(&path).map_or(0, |m| m.len());
    report.lag_ms = lag(&mut lags_us);
    report
}

fn lag(us: &mut [u32]) -> Lag {
    us.sort_unstable();
    let pick = |q: f64| us.get(((us.len() as f64 - 1.0) * q).round() as usize).map_or(0.0, |v| f64::from(*v) / 1e3);
    Lag { p50: pick(0.5), p99: pick(0.99), max: pick(1.0) }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A writer whose disk fills up after `room` bytes.
    struct Filling {
        inner: io::Cursor<Vec<u8>>,
        room: usize,
    }

    impl Write for Filling {
        fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
            if self.inner.get_ref().len() + buf.len() > self.room {
                return Err(io::Error::new(io::ErrorKind::StorageFull, "no space left on device"));
            }
            self.inner.write(buf)
        }

        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    impl Seek for Filling {
        fn seek(&mut self, pos: io::SeekFrom) -> io::Result<u64> {
            self.inner.seek(pos)
        }
    }

    #[test]
    fn a_full_disk_fails_writes_without_a_panic() {
        let w = Filling { inner: io::Cursor::new(Vec::new()), room: 64 * 1024 };
        let mut flight = FlightFile::new(w, &Metadata::new()).unwrap();
        let mut failures = 0;
        for k in 0..5000 {
            let mut m = Measurement::default();
            m.header.seq = k;
            m.eta = [k as f64 * 0.1; 6];
            failures += u32::from(flight.write(&Entry::Measurement(m), 1).is_err());
            if k % 500 == 0 {
                failures += u32::from(flight.flush().is_err());
            }
        }
        assert!(failures > 0, "the disk filled up");
        assert!(flight.finish().is_err());
    }
}
