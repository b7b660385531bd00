//! The closed loop on the plant in a constant 0.5 m/s cross-current (toward east) along a line
//! north: with the exact disturbance the MPC holds the line (crabbing), with d̂ = 0 it keeps an
//! offset.

mod common;

use eddy_mpc::{Mpc, MpcConfig, MpcStatus};
use eddy_simulator::ConstantCurrent;

const SECONDS: f64 = 150.0;
/// The steady-state window at the end of the run.
const STEADY: f64 = 50.0;

/// Mean |cross-track error| over the last `STEADY` seconds, and the failure count.
fn steady_cross_track(exact: bool) -> (f64, u64) {
    let current = ConstantCurrent { speed: 0.5, direction: 90f64.to_radians() };
    let mut mpc = Mpc::new(MpcConfig::default(), common::nominal()).unwrap();
    let (mut sum, mut n) = (0.0, 0usize);
    common::closed_loop(&mut mpc, &current, exact, SECONDS, |out, plant| {
        assert_ne!(out.status, MpcStatus::Failed, "t = {}", plant.time());
        if plant.time() > SECONDS - STEADY {
            sum += plant.state().eta[1].abs();
            n += 1;
        }
    });
    (sum / n as f64, mpc.failures())
}

/// Measured: 0.39 m (crab angle 18°).
#[test]
fn exact_disturbance_removes_the_cross_track_offset() {
    let (error, failures) = steady_cross_track(true);
    assert_eq!(failures, 0);
    assert!(error < 1.0, "steady cross-track error with the exact d: {error:.3} m");
}

/// Measured: 6.5 m (the nominal model does not know why the vehicle drifts).
#[test]
fn without_the_disturbance_an_offset_remains() {
    let (error, _) = steady_cross_track(false);
    assert!(error > 3.0, "steady cross-track error with d̂ = 0: {error:.3} m");
}
