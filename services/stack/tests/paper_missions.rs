//! The paper's three missions flown with the current-aware prediction (the default) and with
//! the lumped prediction of Eq. (11), one setting apart, in this process. Ignored: a few minutes.
//!
//! ```sh
//! cargo test --release -p eddy-stack --test paper_missions -- --ignored --nocapture
//! ```

use eddy_mpc::Prediction;
use eddy_stack::{ControllerKind, Mission, MissionConfig, Scenario};

/// One mission's outcome.
struct Outcome {
    rmse: f64,
    max_cross_track: f64,
    completed: bool,
    time: f64,
    failures: u64,
    median_ms: f64,
    max_ms: f64,
}

fn fly(scenario: &str, controller: ControllerKind, prediction: Prediction) -> Outcome {
    let mut config = MissionConfig::new(Scenario::builtin(scenario).unwrap(), controller);
    config.mpc.prediction = prediction;
    let mut mission = Mission::new(config).unwrap();
    let mut ms: Vec<f64> = Vec::with_capacity(mission.max_steps() as usize);
    let mut time = 0.0;
    while let Some(record) = mission.step() {
        let t = record.times;
        assert!(
            record.row.eta.iter().chain(&record.row.nu).all(|v| v.is_finite()),
            "{scenario}: diverged at {} s",
            record.row.t
        );
        ms.push((t.simulate + t.linearise + t.condense + t.qp).as_secs_f64() * 1e3);
        time = record.row.t;
    }
    ms.sort_by(f64::total_cmp);
    let m = mission.metrics();
    Outcome {
        rmse: m.rmse_m,
        max_cross_track: m.max_cross_track_m,
        completed: mission.completed(),
        time,
        failures: mission.mpc_failures(),
        median_ms: ms[ms.len() / 2],
        max_ms: ms[ms.len() - 1],
    }
}

#[test]
#[ignore = "three full missions per prediction: minutes"]
fn fteso_mpc_current_aware_against_lumped() {
    let controller = ControllerKind::FtesoMpc;
    println!(
        "{controller}: scenario, prediction: RMSE m, max |e_y| m, completed, time s, failures, MPC median / max ms"
    );
    // The three scenarios of one prediction at a time, in parallel (the times are wall-clock).
    let runs: Vec<_> = [Prediction::CurrentEstimate, Prediction::LumpedDisturbance]
        .into_iter()
        .flat_map(|p| {
            std::thread::scope(|s| {
                let handles: Vec<_> =
                    Scenario::BUILTIN.iter().map(|&name| (name, s.spawn(move || fly(name, controller, p)))).collect();
                handles.into_iter().map(|(name, h)| (name, p, h.join().unwrap())).collect::<Vec<_>>()
            })
        })
        .collect();
    for (name, p, o) in &runs {
        println!(
            "{name}, {p:?}: {:.2}, {:.2}, {}, {:.0}, {}, {:.2} / {:.2}",
            o.rmse, o.max_cross_track, o.completed, o.time, o.failures, o.median_ms, o.max_ms
        );
    }
}
