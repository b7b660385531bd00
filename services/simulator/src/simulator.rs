//! The simulator stage: the plant in its current field with its sensor and the disturbance
//! truth. The in-process runner and the simulator service both drive the vehicle through this.

use nalgebra::{Vector3, Vector6};

use crate::current::CurrentField;
use crate::plant::Plant;
use crate::sensor::Sensor;
use eddy_model::actuators::Actuators;
use eddy_model::dynamics::{Remus100, State};
use eddy_model::kinematics::rotation;

/// What the simulator publishes each control period.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measurement {
    /// Simulation time (s).
    pub t: f64,
    pub eta: Vector6<f64>,
    pub nu: Vector6<f64>,
    /// The measured ν less the water's velocity in the body frame: the velocity through the
    /// water, as a DVL's water track gives it (with ν's noise).
    pub nu_r: Vector6<f64>,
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
        let (_, water) = self.current();
        let nu_r = nu - Vector6::new(water[0], water[1], water[2], 0.0, 0.0, 0.0);
        Measurement { t: self.plant.time(), eta, nu, nu_r, actuators: self.plant.actuators() }
    }

    /// The water's velocity at the vehicle: in the earth frame, and in the body frame.
    fn current(&self) -> (Vector3<f64>, Vector3<f64>) {
        let state = self.plant.state();
        let current = self.field.velocity(&state.position(), self.plant.time());
        (current, rotation(state.eta[3], state.eta[4], state.eta[5]).transpose() * current)
    }

    pub fn truth(&self) -> Truth {
        let state = *self.plant.state();
        let (current, body) = self.current();
        Truth { state, d: self.plant.disturbance(&self.nominal, self.field.as_ref()), current, current_surge: body[0] }
    }

    /// Applies `command` for one control period. Returns the clamped command.
    pub fn step(&mut self, command: Actuators) -> Actuators {
        self.plant.step(command, self.field.as_ref())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::current::ConstantCurrent;
    use crate::plant::PlantConfig;
    use crate::sensor::SensorNoise;
    use eddy_model::params::Remus100Params;

    /// Heading east at 1.5 m/s over ground in 1 m/s of water flowing north: the water is on the
    /// vehicle's port side, so through the water it moves 1 m/s to starboard.
    #[test]
    fn velocity_through_the_water_is_the_ground_velocity_less_the_current() {
        let start = State {
            eta: Vector6::new(0.0, 0.0, 20.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2),
            nu: Vector6::new(1.5, 0.0, 0.0, 0.0, 0.0, 0.1),
        };
        let params = Remus100Params::default();
        let plant = Plant::new(params.clone(), PlantConfig::default(), start);
        let field = Box::new(ConstantCurrent { speed: 1.0, direction: 0.0 });
        let mut sim = Simulator::new(plant, Sensor::new(SensorNoise::default()), field, Remus100::new(params));
        let m = sim.measure();
        assert_eq!(m.nu, start.nu);
        let expected = Vector6::new(1.5, 1.0, 0.0, 0.0, 0.0, 0.1);
        assert!((m.nu_r - expected).norm() < 1e-12, "{:?}", m.nu_r);
    }
}
