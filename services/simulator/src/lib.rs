//! The REMUS 100 simulator's algorithms, free of I/O: the 6-DOF plant of
//! `docs/remus100-plant.md` (Prestero's model as the paper uses it), ocean current fields, the
//! actuators with their limits, and the measurement.
//!
//! Every other part of eddy takes its vehicle model from here: the observers and the MPC use
//! [`Remus100`] with nominal parameters and no current as their nominal model f(x1, x2), B(x1).

pub mod actuators;
pub mod current;
pub mod dynamics;
pub mod kinematics;
pub mod params;
pub mod plant;
pub mod sensor;
pub mod simulator;

pub use actuators::{ActuatorLimits, ActuatorRamp, Actuators, RampSlopes};
pub use current::{ConstantCurrent, CurrentField, NoCurrent, Vortex};
pub use dynamics::{DerivativeJacobian, Remus100, State};
pub use params::{PropTorque, Remus100Params};
pub use plant::{Plant, PlantConfig};
pub use sensor::{Sensor, SensorNoise};
pub use simulator::{Measurement, Simulator, Truth};
