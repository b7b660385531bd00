//! The simulated vehicle: state, actuators and clock, advanced one control period at a time by
//! RK4 with sub-steps. Pure code: no I/O, no allocation per step.

use nalgebra::Vector6;

use crate::current::CurrentField;
use eddy_model::actuators::{ActuatorLimits, ActuatorRamp, Actuators};
use eddy_model::dynamics::{Remus100, State};
use eddy_model::params::Remus100Params;

/// How the plant is integrated.
#[derive(Clone, Debug, PartialEq)]
pub struct PlantConfig {
    /// Control period T_s (s): the paper's 0.05 s.
    pub ts: f64,
    /// RK4 sub-steps per control period. Sway damping at |v_r| ≈ 2 m/s has a time constant
    /// near 13 ms; 10 sub-steps (5 ms) keep RK4 well inside its stability region.
    pub substeps: u32,
    pub limits: ActuatorLimits,
}

impl Default for PlantConfig {
    fn default() -> Self {
        Self { ts: 0.05, substeps: 10, limits: ActuatorLimits::default() }
    }
}

/// The vehicle in its current field.
pub struct Plant {
    model: Remus100,
    config: PlantConfig,
    state: State,
    actuators: Actuators,
    step_count: u64,
}

impl Plant {
    pub fn new(params: Remus100Params, config: PlantConfig, initial: State) -> Self {
        Self { model: Remus100::new(params), config, state: initial, actuators: Actuators::default(), step_count: 0 }
    }

    /// Starts with the actuators standing at `actuators` (clamped to their ranges).
    pub fn with_actuators(mut self, actuators: Actuators) -> Self {
        self.actuators = self.config.limits.clamp(actuators, Actuators::default());
        self
    }

    pub fn model(&self) -> &Remus100 {
        &self.model
    }

    pub fn config(&self) -> &PlantConfig {
        &self.config
    }

    pub fn state(&self) -> &State {
        &self.state
    }

    /// The actuator values standing now (after the last period's slew).
    pub fn actuators(&self) -> Actuators {
        self.actuators
    }

    /// Simulation time (s): the step count times T_s, so it never drifts.
    pub fn time(&self) -> f64 {
        self.step_count as f64 * self.config.ts
    }

    pub fn step_count(&self) -> u64 {
        self.step_count
    }

    /// Advances one control period holding `command`; the actuators follow it within their
    /// range and slew limits. Returns the clamped command that was applied.
    pub fn step(&mut self, command: Actuators, field: &dyn CurrentField) -> Actuators {
        let ramp = ActuatorRamp::new(&self.config.limits, self.actuators, command);
        let t0 = self.time();
        let h = self.config.ts / f64::from(self.config.substeps);
        let mut x = self.state;
        for i in 0..self.config.substeps {
            let offset = f64::from(i) * h;
            x = self.model.rk4_step(&x, t0 + offset, h, |tau| ramp.at(offset + tau), |pos, t| field.velocity(pos, t));
        }
        self.state = x;
        self.actuators = ramp.at(self.config.ts);
        self.step_count += 1;
        ramp.target()
    }

    /// The true lumped disturbance d of Eq. (7) now, in the observer's units (earth-frame
    /// accelerations): the true η̈ minus what the nominal model (`nominal`: no current, nominal
    /// parameters) predicts for the same state and actuators.
    pub fn disturbance(&self, nominal: &Remus100, field: &dyn CurrentField) -> Vector6<f64> {
        let v_c = field.velocity(&self.state.position(), self.time());
        let truth = self.model.eta_ddot(&self.state, &self.actuators, &v_c);
        let predicted = nominal.eta_ddot(&self.state, &self.actuators, &nalgebra::Vector3::zeros());
        truth - predicted
    }
}
