//! An observer MPC in the paper's 2 m/s current toward 120°, on the first leg (a 40° crab):
//! with the water track in the estimated current (its default velocity) the heading is steady
//! once the vehicle is on the line; on the ground velocity the prediction's ν_r carries the
//! current estimate's error and the heading rings (`docs/fteso-weave.md`, "Ringing after
//! turns").

use eddy_stack::stage::controller::VelocitySource;
use eddy_stack::{ControllerKind, Mission, MissionConfig, Scenario};

/// The first leg ends at about 350 s; the straight-leg window starts at 100 s.
const SECONDS: f64 = 340.0;

/// Straight-leg heading sd (°) of FTESO-MPC over current120's first leg.
fn heading_sd(velocity: VelocitySource) -> f64 {
    let mut scenario = Scenario::builtin("current120").unwrap();
    scenario.duration_s = SECONDS;
    let mut config = MissionConfig::new(scenario, ControllerKind::FtesoMpc);
    assert_eq!(config.velocity, VelocitySource::WaterTrack, "the default with an observer");
    config.velocity = velocity;
    let mut mission = Mission::new(config).unwrap();
    while mission.step().is_some() {}
    let steady = mission.metrics().steady.expect("240 s of straight leg");
    steady.heading_sd_deg
}

#[test]
fn the_water_track_keeps_the_heading_steady_in_a_crab() {
    let [water_track, ground] = std::thread::scope(|s| {
        [VelocitySource::WaterTrack, VelocitySource::Measured]
            .map(|v| s.spawn(move || heading_sd(v)))
            .map(|h| h.join().expect("a mission panicked"))
    });
    println!("heading sd on the first leg: water track {water_track:.2}°, ground velocity {ground:.2}°");
    assert!(water_track < 0.5, "water track: heading sd {water_track:.2}°");
    assert!(ground > 2.0, "ground velocity: heading sd {ground:.2}° (no ringing left to show)");
}
