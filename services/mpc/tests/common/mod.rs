//! Helpers shared by the MPC's integration tests.
#![allow(dead_code)] // each test binary uses a part of these helpers

use eddy_guidance::{Guidance, Path};
use eddy_model::{ActuatorRamp, Actuators, Remus100, Remus100Params, State};
use eddy_mpc::{CurrentEstimation, CurrentEstimator, Mpc, MpcConfig, MpcInput, MpcOutput, RefPoint};
use eddy_simulator::{ConstantCurrent, Plant, PlantConfig};
use nalgebra::{Vector2, Vector6};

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
    plant_off_line(0.0)
}

/// As `plant_on_line`, `east` metres east of the line.
pub fn plant_off_line(east: f64) -> Plant {
    let start =
        State { eta: Vector6::new(0.0, east, DEPTH, 0.0, 0.0, 0.0), nu: Vector6::new(SPEED, 0.0, 0.0, 0.0, 0.0, 0.0) };
    let cruise = Actuators::new(1.62 * SPEED * SPEED, 0.0, 0.0);
    Plant::new(Remus100Params::default(), PlantConfig::default(), start).with_actuators(cruise)
}

/// Runs the MPC on the plant in a current for `seconds` along a straight path north through the
/// origin at `DEPTH`, with the crate's guidance at `SPEED`. When `exact`, d̂ is the plant's true
/// disturbance and V̂_c the current estimator's from it (no observer lag, σ_d = 0.1 m/s²: a
/// 30th of a real observer's error); otherwise both are zero. Calls `each` with every output, the plant after its step and the cross-track error.
pub fn closed_loop(
    mpc: &mut Mpc,
    current: &ConstantCurrent,
    exact: bool,
    seconds: f64,
    each: impl FnMut(&MpcOutput, &Plant, f64),
) {
    closed_loop_from(plant_on_line(), mpc, current, exact, seconds, each)
}

/// As `closed_loop`, from `plant`.
pub fn closed_loop_from(
    plant: Plant,
    mpc: &mut Mpc,
    current: &ConstantCurrent,
    exact: bool,
    seconds: f64,
    each: impl FnMut(&MpcOutput, &Plant, f64),
) {
    closed_loop_solving(plant, mpc, current, exact, seconds, |mpc, input| mpc.solve(input), each)
}

/// As `closed_loop_from`, each cycle's output given by `solve` (which calls `Mpc::solve`).
pub fn closed_loop_solving(
    mut plant: Plant,
    mpc: &mut Mpc,
    current: &ConstantCurrent,
    exact: bool,
    seconds: f64,
    mut solve: impl FnMut(&mut Mpc, &MpcInput) -> MpcOutput,
    mut each: impl FnMut(&MpcOutput, &Plant, f64),
) {
    let nominal = nominal();
    let exact_d = CurrentEstimation { d_noise: 0.1, ..CurrentEstimation::default() };
    let mut estimator = CurrentEstimator::new(nominal.clone(), exact_d, plant.config().ts);
    let path = Path::from_east_north(&[(0.0, 0.0), (0.0, 1e5)], DEPTH).expect("a valid path");
    let mut guidance = Guidance::new(path, SPEED, &Remus100Params::default());
    let mut reference = vec![RefPoint::default(); mpc.config().n_p];
    let steps = (seconds / plant.config().ts).round() as usize;
    for _ in 0..steps {
        let x = *plant.state();
        let d_hat = if exact { plant.disturbance(&nominal, current) } else { Vector6::zeros() };
        let v_c = estimator.update(&x, &plant.actuators(), &d_hat);
        let here = guidance.update(&Vector2::new(x.eta[0], x.eta[1]));
        guidance.fill_reference(&here, x.eta[2], x.eta[5], &v_c, mpc.config().pred_dt, &mut reference);
        let input = MpcInput { x_hat: x, d_hat, current: v_c, actuators: plant.actuators(), reference: &reference };
        let out = solve(mpc, &input);
        plant.step(out.command, current);
        each(&out, &plant, here.cross_track);
    }
}

/// The actuators one control period after `start` under `command` (the plant's servo law).
pub fn servo(config: &MpcConfig, start: Actuators, command: Actuators) -> Actuators {
    ActuatorRamp::new(&config.limits, start, command).at(config.ts)
}
