//! current30's third corner (the 91° turn onto leg 4): asked as a step, the hard turn's roll
//! couples into pitch and the vehicle pitches by more than 10°; with the default heading ramp
//! (`[controller] heading_ramp_deg_s`) the MPC is asked the turn at a bounded lead and the
//! pitch stays within 6° (measured figures: `docs/departures.md`, 6.1).

use eddy_stack::{ControllerKind, Mission, MissionConfig, Scenario};

/// Past the 91° corner and the minute after it.
const SECONDS: f64 = 560.0;

/// The largest |θ − θ at the switch| (°) of FTESO-MPC from the switch onto leg 4 to the end.
fn pitch_excursion(ramp_deg_s: Option<f64>) -> f64 {
    let mut scenario = Scenario::builtin("current30").unwrap();
    scenario.duration_s = SECONDS;
    if let Some(ramp) = ramp_deg_s {
        scenario.controller.heading_ramp_deg_s = ramp;
    }
    let mut mission = Mission::new(MissionConfig::new(scenario, ControllerKind::FtesoMpc)).unwrap();
    let (mut trim, mut excursion) = (None, 0.0f64);
    while let Some(record) = mission.step() {
        let row = &record.row;
        if row.segment == 4 {
            let trim = *trim.get_or_insert(row.eta[4]);
            excursion = excursion.max((row.eta[4] - trim).abs().to_degrees());
        }
    }
    assert!(trim.is_some(), "the vehicle reached leg 4 in {SECONDS} s");
    excursion
}

#[test]
fn a_sharp_turn_is_asked_as_a_ramp_and_the_pitch_holds() {
    let [ramped, step] = std::thread::scope(|s| {
        [None, Some(f64::INFINITY)].map(|r| s.spawn(move || pitch_excursion(r))).map(|h| h.join().expect("a mission"))
    });
    println!("pitch excursion after the 91° switch: ramped {ramped:.1}°, as a step {step:.1}°");
    assert!(ramped < 6.0, "with the default ramp: {ramped:.1}°");
    assert!(step > 10.0, "asked as a step: {step:.1}° (the turn no longer upsets the pitch)");
}
