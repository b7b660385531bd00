//! Convergence after a step in the disturbance: the time until |d̂ − d| enters the 5 % band
//! (+ 0.02 floor) and stays there, FTESO against LESO. The paper claims the FTESO converges 70 %
//! faster; this prints what the implementation does and asserts only that both converge.

mod common;

use common::*;
use eddy_observer::{Exponents, ObserverConfig, ObserverKind};
use eddy_simulator::SensorNoise;
use nalgebra::Vector6;

/// Settling of every observer on `samples`, printed per DOF; returns the worst DOF's time.
fn report(title: &str, samples: &[Sample], t_step: f64, dofs: &[usize]) -> Vec<(String, f64)> {
    println!("\n{title} (settling time per DOF, s)");
    let observers = [
        ("leso".to_string(), config(ObserverKind::Leso)),
        ("fteso α=0.95".to_string(), config(ObserverKind::Fteso)),
        (
            "fteso Table 2".to_string(),
            ObserverConfig { exponents: Exponents::PaperTable, ..config(ObserverKind::Fteso) },
        ),
    ];
    observers
        .into_iter()
        .map(|(name, config)| {
            let times = settling_times(&observe(config, samples), samples, t_step);
            let shown: Vec<String> =
                dofs.iter().map(|&j| times[j].map_or("never".into(), |t| format!("{t:.2}"))).collect();
            let worst = dofs.iter().map(|&j| times[j].unwrap_or(f64::INFINITY)).fold(0.0, f64::max);
            println!("  {name:12} DOFs {dofs:?}: {}  worst {worst:.2}", shown.join(" "));
            (name, worst)
        })
        .collect()
}

fn assert_converged(results: &[(String, f64)], bound: f64) {
    for (name, worst) in results {
        assert!(*worst <= bound, "{name} needed {worst} s (bound {bound} s)");
    }
    let (leso, fteso) = (results[0].1, results[1].1);
    println!("  FTESO vs LESO: {:+.0} % (negative = faster)", 100.0 * (fteso - leso) / leso);
}

/// The real plant: the passive vehicle at rest in still water until the 1 m/s cross current
/// switches on at t = 5.025 s. d jumps to ≈ (−2, 19, −5, 47, 1, 5) and then follows the roll
/// oscillation the current excites.
#[test]
fn current_switching_on() {
    let samples = step_run(SensorNoise::default());
    let results = report("current switches on at 5.025 s", &samples, STEP_AT, &[1, 3, 5]);
    assert_converged(&results, 40.0);
}

/// The real plant crabbing with the current from t = 0 while the observers start from z3 = 0:
/// a clean step of the nearly constant d ≈ (0, 20.4, 0, 49.3, 0, 5.1).
#[test]
fn fresh_start_in_a_cross_current() {
    let samples = crab_run(1.0, 60.0, SensorNoise::default());
    let results = report("fresh start in the crab", &samples, 0.0, &[1, 3, 5]);
    assert_converged(&results, 40.0);
}

/// Synthetic steps of d in sway (earth y) on the nominal vehicle, at t = 5.025 s, from small to
/// large: the FTESO's speed relative to the LESO depends on the size of the error.
#[test]
fn synthetic_steps_of_several_sizes() {
    for size in [0.1, 1.0, 10.0, 20.0, 30.0] {
        let samples = synthetic_run(40.0, |t| {
            if t >= STEP_AT {
                Vector6::new(0.0, size, 0.0, 0.0, 0.0, 0.0)
            } else {
                Vector6::zeros()
            }
        });
        let results = report(&format!("synthetic sway step of {size} m/s²"), &samples, STEP_AT, &[0, 1, 2, 3, 4, 5]);
        assert_converged(&results, 30.0);
    }
}
