//! The three stages of a control cycle, each a pure function of the samples it receives:
//! the simulator publishes a [`Measurement`], the observer turns it into an [`Estimate`], the
//! MPC turns both into a [`Command`], and the simulator applies it and records the period.
//!
//! The in-process runner ([`crate::Mission`]) passes the samples from stage to stage by value;
//! the service processes pass the very same samples through iceoryx2. Both call these
//! functions, so their results agree to the bit.
//!
//! [`Measurement`]: eddy_shared_types::Measurement
//! [`Estimate`]: eddy_shared_types::Estimate
//! [`Command`]: eddy_shared_types::Command

pub mod controller;
pub mod observer;
pub mod simulator;

pub use controller::ControllerStage;
pub use observer::{ObserverSnapshot, ObserverStage};
pub use simulator::SimulatorStage;

use serde::de::DeserializeOwned;
use serde::Serialize;

/// One stage of the cycle: typed input and output, and the state it carries across a restart
/// or a hand-over as a serde snapshot (the observer's is `--resume-file`, JSON).
pub trait Stage {
    /// What the stage takes each cycle.
    type Input;
    /// What it makes of it.
    type Output;
    /// The state another instance continues from; `()` for a stage that starts afresh.
    type Snapshot: Serialize + DeserializeOwned;
    type Error: std::error::Error;

    /// One cycle.
    fn process(&mut self, input: &Self::Input) -> Self::Output;

    /// The state to continue from, once there is one.
    fn snapshot(&self) -> Option<Self::Snapshot>;

    /// Continues from `snapshot` (another instance's, or this one's own earlier).
    fn restore(&mut self, snapshot: &Self::Snapshot) -> Result<(), Self::Error>;
}
