//! Helpers shared by the MPC's integration tests.
#![allow(dead_code)] // each test binary uses a part of these helpers

use eddy_mpc::{Mpc, MpcConfig, MpcInput, MpcOutput, RefPoint};
use eddy_simulator::{
    ActuatorRamp, Actuators, ConstantCurrent, Plant, PlantConfig, Remus100, Remus100Params, State,
};
use nalgebra::Vector6;

pub const SPEED: f64 = 1.5;
pub const DEPTH: f64 = 50.0;

pub fn nominal() -> Remus100 {
    Remus100::new(Remus100Params::default())
}

/// A straight line north at `DEPTH` through the origin: n_p points ahead of the vehicle's
/// along-track position at `SPEED`, heading north.
pub fn line_reference(x: &State, config: &MpcConfig) -> Vec<RefPoint> {
    (1..=config.n_p)
        .map(|i| RefPoint {
            eta_ref: Vector6::new(x.eta[0] + SPEED * config.pred_dt * i as f64, 0.0, DEPTH, 0.0, 0.0, 0.0),
            nu_ref: Vector6::new(SPEED, 0.0, 0.0, 0.0, 0.0, 0.0),
            path_angle: 0.0,
        })
        .collect()
}

/// On the line at depth, heading north at `SPEED`, thrust at the still-water cruise value.
pub fn plant_on_line() -> Plant {
    let start = State { eta: Vector6::new(0.0, 0.0, DEPTH, 0.0, 0.0, 0.0), nu: Vector6::new(SPEED, 0.0, 0.0, 0.0, 0.0, 0.0) };
    let cruise = Actuators::new(1.62 * SPEED * SPEED, 0.0, 0.0);
    Plant::new(Remus100Params::default(), PlantConfig::default(), start).with_actuators(cruise)
}

/// Runs the MPC on the plant in a current for `seconds`, d̂ the plant's true disturbance when
/// `exact` (zero otherwise). Calls `each` with every output and the plant after its step.
pub fn closed_loop(mpc: &mut Mpc, current: &ConstantCurrent, exact: bool, seconds: f64, mut each: impl FnMut(&MpcOutput, &Plant)) {
    let nominal = nominal();
    let mut plant = plant_on_line();
    let steps = (seconds / plant.config().ts).round() as usize;
    for _ in 0..steps {
        let d_hat = if exact { plant.disturbance(&nominal, current) } else { Vector6::zeros() };
        let reference = line_reference(plant.state(), mpc.config());
        let input = MpcInput { x_hat: *plant.state(), d_hat, actuators: plant.actuators(), reference: &reference };
        let out = mpc.solve(&input);
        plant.step(out.command, current);
        each(&out, &plant);
    }
}

/// The actuators one control period after `start` under `command` (the plant's servo law).
pub fn servo(config: &MpcConfig, start: Actuators, command: Actuators) -> Actuators {
    ActuatorRamp::new(&config.limits, start, command).at(config.ts)
}
