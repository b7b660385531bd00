//! The flight recorder's logic: every sample of a flight as a JSON message with its JSON
//! Schema (Foxglove reads them without plugins), the flight's events, `flight.mcap` written on
//! a thread of its own behind a bounded queue, and read back to the bit. `eddy record` (the
//! stack's recorder process), `eddy mission`, `eddy export` and `eddy replay` use it.
//!
//! ```
//! use eddy_flight::{Entry, Flight, Metadata, Recorder};
//! use eddy_shared_types::Measurement;
//!
//! let path = std::env::temp_dir().join(format!("doc-{}.mcap", std::process::id()));
//! let mut recorder = Recorder::create(&path, &Metadata::new()).unwrap();
//! let mut m = Measurement::default();
//! m.eta[0] = 0.1 + 0.2;
//! recorder.record(Entry::Measurement(m), 1_000);
//! let report = recorder.finish();
//! assert_eq!((report.messages["/eddy/measurement"], report.write_failures), (1, 0));
//! let flight = Flight::read(&path).unwrap();
//! assert_eq!(flight.measurements, [m]);
//! # std::fs::remove_file(&path).unwrap();
//! ```

pub mod events;
pub mod export;
mod follow;
pub mod json;
mod reader;
pub mod replay;
mod writer;

pub use events::{Event, EventKind, Events};
pub use follow::Follow;
pub use reader::Flight;
pub use writer::{metadata_record, Entry, FlightFile, Lag, Metadata, Recorder, Report, Topic, QUEUE};
