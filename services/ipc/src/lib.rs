//! The one place where eddy talks to iceoryx2.
//!
//! A process joins a run with a [`Transport`], takes an [`Outbox`] for what
//! it publishes and an [`Inbox`] for what it reads, and sleeps on a
//! [`Waiter`] between cycles:
//!
//! ```no_run
//! use core::time::Duration;
//! use eddy_ipc::{RunName, StackSettings, Transport, Waiter};
//! use eddy_shared_types::{monotonic_ns, Estimate, Measurement};
//!
//! # fn main() -> Result<(), eddy_ipc::IpcError> {
//! let transport = Transport::new(&RunName::new("trial-7")?)?;
//! let settings = StackSettings::default();
//! let mut measurements = transport.inbox::<Measurement>(&settings)?;
//! let mut estimates = transport.outbox::<Estimate>(&settings)?;
//! let waiter = Waiter::new()?;
//! loop {
//!     measurements.update_connections()?;
//!     estimates.update_connections()?;
//!     if waiter.wait(&[&measurements], Duration::from_millis(100))?.is_empty() {
//!         continue; // timeout, or a signal: check the shutdown flag here
//!     }
//!     let mut latest = None;
//!     measurements.drain(|m| latest = Some(*m))?;
//!     if let Some(m) = latest {
//!         estimates.send(|e| {
//!             e.header = m.header;
//!             e.header.stamps.estimate_published_ns = monotonic_ns();
//!         })?;
//!     }
//! }
//! # }
//! ```
//!
//! Every run is isolated by its [`RunName`]; [`remove_run_files`] deletes
//! everything a run left behind. The crate's README lists the files.

mod channel;
mod error;
mod inbox;
mod outbox;
mod reclaim;
mod run;
mod settings;
mod transport;
mod waiter;

pub use channel::Payload;
pub use error::IpcError;
pub use inbox::Inbox;
pub use outbox::Outbox;
pub use reclaim::{has_live_node, runs_with_files};
pub use run::{ignore_missing, remove_run_files, RunName};
pub use settings::{StackSettings, LISTENER_BUFFER};
pub use transport::{DeadNodes, StackServices, Transport};
pub use waiter::{Fired, Listener, WaitMode, Waiter, Wakeable};
