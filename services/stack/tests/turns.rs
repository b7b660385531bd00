//! current30's first corner (the 40° turn at the first waypoint, about 410 s in): with the
//! default `turns = "at-waypoint"` the reference runs straight on until the vehicle crosses the
//! switching line, so the heading stays on the leg to its end; with `"ahead"` the MPC sees the
//! corner within its horizon and starts the turn seconds before the switch, inside the
//! straight-leg window (`docs/departures.md`, 6.1).

use eddy_guidance::Turns;
use eddy_stack::{ControllerKind, Mission, MissionConfig, Scenario};

/// Past the first switch and the 30 s after it that the straight-leg window leaves out.
const SECONDS: f64 = 450.0;

/// Straight-leg heading sd (°) of FTESO-MPC over current30's first leg and its corner.
fn heading_sd(turns: Turns) -> f64 {
    let mut scenario = Scenario::builtin("current30").unwrap();
    scenario.duration_s = SECONDS;
    assert_eq!(scenario.controller.turns, Turns::AtWaypoint, "the default");
    scenario.controller.turns = turns;
    let mut mission = Mission::new(MissionConfig::new(scenario, ControllerKind::FtesoMpc)).unwrap();
    while mission.step().is_some() {}
    mission.metrics().steady.expect("straight-leg time").heading_sd_deg
}

#[test]
fn a_line_is_flown_to_its_end_before_the_turn() {
    let [at_waypoint, ahead] = std::thread::scope(|s| {
        [Turns::AtWaypoint, Turns::Ahead].map(|t| s.spawn(move || heading_sd(t))).map(|h| h.join().expect("a mission"))
    });
    println!("straight-leg heading sd: at the waypoint {at_waypoint:.2}°, ahead {ahead:.2}°");
    assert!(at_waypoint < 0.5, "at the waypoint: heading sd {at_waypoint:.2}°");
    assert!(ahead > 1.0, "ahead: heading sd {ahead:.2}° (the early turn no longer shows)");
}
