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
pub use observer::ObserverStage;
pub use simulator::SimulatorStage;
