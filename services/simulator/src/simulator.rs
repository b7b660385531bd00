//! The simulator stage: the plant in its current field with its sensor and the disturbance
//! truth. The in-process runner and the simulator service both drive the vehicle through this.

use nalgebra::{Vector3, Vector6};

use crate::actuators::Actuators;
use crate::current::CurrentField;
use crate::dynamics::{Remus100, State};
use crate::kinematics::rotation;
use crate::plant::Plant;
use crate::sensor::Sensor;

/// What the simulator publishes each control period.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measurement {
    /// Simulation time (s).
    pub t: f64,
    pub eta: Vector6<f64>,
    pub nu: Vector6<f64>,
    /// Actuator values standing at `t`.
    pub actuators: Actuators,
}

/// What only the simulator knows: logged beside the estimates, never sent to the controller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Truth {
    pub state: State,
    /// The lumped disturbance d of Eq. (7) in earth-frame accelerations.
    pub d: Vector6<f64>,
    /// The water's velocity at the vehicle, earth frame (m/s).
    pub current: Vector3<f64>,
    /// The current's surge component in the body frame, u_c of Eq. (17) (m/s).
    pub current_surge: f64,
}

pub struct Simulator {
    plant: Plant,
    sensor: Sensor,
    field: Box<dyn CurrentField>,
    nominal: Remus100,
}

impl Simulator {
    /// `nominal` is the observers' nominal model, against which the truth d is computed.
    pub fn new(plant: Plant, sensor: Sensor, field: Box<dyn CurrentField>, nominal: Remus100) -> Self {
        Self { plant, sensor, field, nominal }
    }

    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The measurement of the present state (draws the sensor noise once).
    pub fn measure(&mut self) -> Measurement {
        let (eta, nu) = self.sensor.measure(self.plant.state());
        Measurement { t: self.plant.time(), eta, nu, actuators: self.plant.actuators() }
    }

    pub fn truth(&self) -> Truth {
        let state = *self.plant.state();
        let current = self.field.velocity(&state.position(), self.plant.time());
        let body = rotation(state.eta[3], state.eta[4], state.eta[5]).transpose() * current;
        Truth {
            state,
            d: self.plant.disturbance(&self.nominal, self.field.as_ref()),
            current,
            current_surge: body[0],
        }
    }

    /// Applies `command` for one control period. Returns the clamped command.
    pub fn step(&mut self, command: Actuators) -> Actuators {
        self.plant.step(command, self.field.as_ref())
    }
}
