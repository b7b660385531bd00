//! The latency tool's logic, free of I/O: the six stages of a control cycle, the recorder that
//! matches each cycle's samples by `seq` into one HdrHistogram per stage (1 µs to 60 s, 3
//! significant digits) while counting deadline misses and lost, duplicated or out-of-order
//! samples and finding the observer hand-overs with the worst cycle around each, the
//! `latency.json` report, and the `.hgrm` percentile-distribution files.
//!
//! ```
//! use eddy_latency::{Provenance, Recorder, Report};
//! use eddy_shared_types::Cycle;
//!
//! let mut recorder = Recorder::new(50_000_000); // a 50 ms budget, in ns
//! let mut cycle = Cycle::default();
//! cycle.header.stamps.measurement_published_ns = 1_000_000;
//! cycle.header.stamps.command_received_ns = 3_000_000;
//! recorder.cycle(&cycle);
//! let recording = recorder.finish();
//! let provenance = Provenance { git_commit: "abc".into(), config_hash: None, run: "demo".into() };
//! let report = Report::new(&recording, 50.0, provenance);
//! assert_eq!(report.cycles, 1);
//! assert!((report.worst.unwrap().us - 2_000.0).abs() < 2.0);
//! ```

pub mod hgrm;
mod recorder;
mod report;
mod sequence;
mod stage;
mod swap;

pub use recorder::{Recorder, Recording, Samples, WorstCycle, HIGHEST_NS, LATE_WINDOW, LOWEST_NS, SIGNIFICANT_DIGITS};
pub use report::{Provenance, Report, StageStats, SwapReport, Worst, SCHEMA_VERSION};
pub use stage::Stage;
pub use swap::{SwapWindow, AFTER as SWAP_AFTER, BEFORE as SWAP_BEFORE};
