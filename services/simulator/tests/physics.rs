//! Physics invariants of the REMUS 100 plant that every user of the model relies on.

use eddy_model::kinematics::{eta_dot, rotation};
use eddy_model::{Actuators, Remus100Params, State};
use eddy_simulator::{ConstantCurrent, CurrentField, NoCurrent, Plant, PlantConfig};
use nalgebra::{Vector3, Vector6};

fn neutral() -> Remus100Params {
    Remus100Params { buoyancy: 299.0, ..Default::default() }
}

fn run(plant: &mut Plant, cmd: Actuators, field: &dyn CurrentField, seconds: f64) {
    let steps = (seconds / plant.config().ts).round() as u64;
    for _ in 0..steps {
        plant.step(cmd, field);
    }
}

#[test]
fn trimmed_straight_flight_is_an_equilibrium() {
    let params = neutral();
    let thrust = 3.86;
    let u0 = (thrust / 1.62f64).sqrt();
    let phi0 = params.trim_roll(thrust).unwrap();
    assert!((phi0.to_degrees() + 5.32).abs() < 0.01, "trim roll {}", phi0.to_degrees());
    let start =
        State { eta: Vector6::new(0.0, 0.0, 0.0, phi0, 0.0, 0.0), nu: Vector6::new(u0, 0.0, 0.0, 0.0, 0.0, 0.0) };
    let cmd = Actuators::new(thrust, 0.0, 0.0);
    let mut plant = Plant::new(params, PlantConfig::default(), start).with_actuators(cmd);
    let (mut du, mut dphi) = (0f64, 0f64);
    for _ in 0..400 {
        plant.step(cmd, &NoCurrent);
        du = du.max((plant.state().nu[0] - u0).abs());
        dphi = dphi.max((plant.state().eta[3] - phi0).abs().to_degrees());
    }
    assert!(du < 1e-3, "surge drifted by {du} m/s");
    assert!(dphi < 0.01, "roll drifted by {dphi} deg");
}

#[test]
fn passive_vehicle_started_with_the_water_moves_with_it() {
    for heading in [0.0, 0.7, 2.5] {
        let field = ConstantCurrent { speed: 1.0, direction: 40f64.to_radians() };
        let v_c = field.velocity(&Vector3::zeros(), 0.0);
        let eta = Vector6::new(0.0, 0.0, 10.0, 0.0, 0.0, heading);
        let lin = rotation(0.0, 0.0, heading).transpose() * v_c;
        let nu = Vector6::new(lin[0], lin[1], lin[2], 0.0, 0.0, 0.0);
        let mut plant = Plant::new(neutral(), PlantConfig::default(), State { eta, nu });
        let mut worst = 0f64;
        for _ in 0..1200 {
            plant.step(Actuators::default(), &field);
            let ground = eta_dot(&plant.state().eta, &plant.state().nu).fixed_rows::<3>(0).into_owned();
            worst = worst.max((ground - v_c).norm());
        }
        assert!(worst < 1e-6, "heading {heading}: ground velocity off the current by {worst} m/s");
    }
}

#[test]
fn passive_vehicle_released_from_rest_never_gains_speed_through_the_water() {
    for direction in [0.0, 30.0, 90.0, 120.0, 180.0, 250.0] {
        let field = ConstantCurrent { speed: 1.0, direction: f64::to_radians(direction) };
        let start = State { eta: Vector6::new(0.0, 0.0, 10.0, 0.0, 0.0, 0.3), nu: Vector6::zeros() };
        let mut plant = Plant::new(neutral(), PlantConfig::default(), start);
        let relative = |p: &Plant| {
            let s = p.state();
            let v_c = rotation(s.eta[3], s.eta[4], s.eta[5]).transpose() * field.velocity(&s.position(), 0.0);
            (s.nu.fixed_rows::<3>(0) - v_c).norm()
        };
        let mut last = relative(&plant);
        for k in 0..1200 {
            plant.step(Actuators::default(), &field);
            let now = relative(&plant);
            assert!(now <= last + 1e-12, "current toward {direction}°, step {k}: {last} -> {now}");
            last = now;
        }
        assert!(last < 1.0);
    }
}

#[test]
fn halving_the_substep_changes_a_rudder_turn_by_under_0_1_mm() {
    let start = State { eta: Vector6::zeros(), nu: Vector6::new(1.5, 0.0, 0.0, 0.0, 0.0, 0.0) };
    let cmd = Actuators::new(3.86, 0.0, 4f64.to_radians());
    let end_position = |substeps: u32| {
        let cfg = PlantConfig { substeps, ..Default::default() };
        let mut plant = Plant::new(Remus100Params::default(), cfg, start);
        run(&mut plant, cmd, &NoCurrent, 20.0);
        plant.state().position()
    };
    let diff = (end_position(10) - end_position(20)).norm();
    assert!(diff < 1e-4, "sub-step halving moved the end point by {diff} m");
}

#[test]
fn the_plant_enforces_fin_slew_and_range_and_thrust_range() {
    let start = State { eta: Vector6::zeros(), nu: Vector6::new(1.5, 0.0, 0.0, 0.0, 0.0, 0.0) };
    let mut plant = Plant::new(Remus100Params::default(), PlantConfig::default(), start);
    let cmd = Actuators::new(500.0, -30f64.to_radians(), 20f64.to_radians());
    run(&mut plant, cmd, &NoCurrent, 1.0);
    assert!((plant.actuators().delta_r.to_degrees() - 5.0).abs() < 1e-9);
    assert!((plant.actuators().delta_s.to_degrees() + 5.0).abs() < 1e-9);
    assert_eq!(plant.actuators().thrust, 200.0);
    run(&mut plant, cmd, &NoCurrent, 2.95);
    assert!(plant.actuators().delta_r.to_degrees() < 19.9);
    run(&mut plant, cmd, &NoCurrent, 0.05);
    assert!((plant.actuators().delta_r.to_degrees() - 20.0).abs() < 1e-9);
    assert!((plant.actuators().delta_s.to_degrees() + 20.0).abs() < 1e-9);
    plant.step(Actuators::new(-3.0, 0.0, 0.0), &NoCurrent);
    assert_eq!(plant.actuators().thrust, 0.0);
}

#[test]
fn positive_rudder_turns_to_port_and_positive_stern_plane_dives() {
    let start = State { eta: Vector6::zeros(), nu: Vector6::new(1.5, 0.0, 0.0, 0.0, 0.0, 0.0) };
    let mut turn = Plant::new(neutral(), PlantConfig::default(), start);
    run(&mut turn, Actuators::new(3.86, 0.0, 4f64.to_radians()), &NoCurrent, 3.0);
    assert!(turn.state().nu[5] < 0.0, "r = {}", turn.state().nu[5]);
    let mut dive = Plant::new(neutral(), PlantConfig::default(), start);
    run(&mut dive, Actuators::new(3.86, 4f64.to_radians(), 0.0), &NoCurrent, 3.0);
    assert!(dive.state().eta[4] < 0.0, "theta = {}", dive.state().eta[4]);
}
