//! The REMUS 100 simulator's algorithms, free of I/O: the plant (the vehicle model of
//! `eddy-model` integrated with its actuators' slew and lag), ocean current fields, and the
//! sensors (white noise on every value, or a suite of navigation sensors at their own rates). See `docs/model.md`.

pub mod current;
pub mod plant;
pub mod sensor;
pub mod simulator;
pub mod suite;

pub use current::{ConstantCurrent, CurrentField, NoCurrent, Vortex};
pub use plant::{Plant, PlantConfig};
pub use sensor::{Sensor, SensorNoise};
pub use simulator::{Measurement, Simulator, Truth};
pub use suite::{Profile, Readings, SensorSuite, SuiteSpec};
