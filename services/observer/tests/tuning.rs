//! The measurements behind `ObserverConfig::default()`'s δ, sub-steps and low-pass: convergence
//! after a disturbance step against ripple with and without pose noise. Not a check; run with
//! `cargo test -p eddy-observer --release --test tuning -- --ignored --nocapture`.

mod common;

use common::*;
use eddy_observer::{Exponents, ModelVelocity, ObserverConfig, ObserverKind};
use eddy_simulator::SensorNoise;

/// Settling after the current switches on (`step`) and after a fresh start in the crab
/// (`crab`), ripple in the crab's steady state (40–60 s) without and with noise.
struct Bench {
    step: Vec<Sample>,
    crab: Vec<Sample>,
    noisy: Vec<Sample>,
    noisy_nu: Vec<Sample>,
}

fn row(bench: &Bench, name: &str, config: ObserverConfig) {
    let fmt = |t: Option<f64>| t.map_or("  never".into(), |t| format!("{t:6.2}"));
    let settle = |s: &[Sample], t0| settling_times(&observe(config.clone(), s), s, t0);
    let (step, crab) = (settle(&bench.step, STEP_AT), settle(&bench.crab, 0.0));
    let window = |s: &[Sample]| ripple(&observe(config.clone(), s), s, 40.0, 0..3);
    let (clean, noisy, noisy_nu) = (window(&bench.crab), window(&bench.noisy), window(&bench.noisy_nu));
    println!(
        "{name:26} {} {} {} {} {} {} | {:7.5} {:7.4} | {:7.4} {:7.4} | {:7.4} {:7.4}",
        fmt(step[1]),
        fmt(step[3]),
        fmt(step[5]),
        fmt(crab[1]),
        fmt(crab[3]),
        fmt(crab[5]),
        clean.0,
        clean.1,
        noisy.0,
        noisy.1,
        noisy_nu.0,
        noisy_nu.1
    );
}

fn header(title: &str) {
    println!("\n{title}");
    println!(
        "{:26} {:>20} {:>20} | {:>15} | {:>15} | {:>15}",
        "", "settle: step (s)", "settle: crab (s)", "clean", "pose σ 0.05 m", "+ν σ 0.01 m/s"
    );
    println!(
        "{:26} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} | {:>7} {:>7} | {:>7} {:>7} | {:>7} {:>7}",
        "config", "y", "roll", "yaw", "y", "roll", "yaw", "sd Δd̂", "sd err", "sd Δd̂", "sd err", "sd Δd̂", "sd err"
    );
}

#[test]
#[ignore = "measurement sweep, prints tables; run in release"]
fn sweep() {
    let nu_noise = SensorNoise { sigma_nu: [0.01, 0.01, 0.01, 0.0, 0.0, 0.0], ..pose_noise(11) };
    let bench = Bench {
        step: step_run(SensorNoise::default()),
        crab: crab_run(1.0, 60.0, SensorNoise::default()),
        noisy: crab_run(1.0, 60.0, pose_noise(11)),
        noisy_nu: crab_run(1.0, 60.0, nu_noise),
    };
    let base = |kind| ObserverConfig { kind, delta: 0.2, d_hat_lowpass_tau: None, ..Default::default() };
    let fteso = base(ObserverKind::Fteso);
    let homogeneous = ObserverConfig { exponents: Exponents::Homogeneous { alpha: 0.9 }, ..fteso.clone() };

    println!("\ncost of one update (10 sub-steps, release):");
    for kind in ObserverKind::ALL {
        let start = std::time::Instant::now();
        let out = observe(base(kind), &bench.crab);
        println!("  {kind}: {:.2} µs", start.elapsed().as_secs_f64() * 1e6 / out.len() as f64);
    }

    header("linear zone δ (no low-pass, 10 sub-steps)");
    row(&bench, "leso", base(ObserverKind::Leso));
    for delta in [0.0, 0.001, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0] {
        row(&bench, &format!("fteso table2 δ={delta}"), ObserverConfig { delta, ..fteso.clone() });
    }
    for delta in [0.01, 0.05, 0.2] {
        row(&bench, &format!("fteso homog0.9 δ={delta}"), ObserverConfig { delta, ..homogeneous.clone() });
    }

    header("sub-steps (no low-pass)");
    for model_velocity in [ModelVelocity::Measured, ModelVelocity::Estimated] {
        for kind in [ObserverKind::Leso, ObserverKind::Fteso] {
            for substeps in [1, 2, 5, 10, 20, 50] {
                let c = ObserverConfig { substeps, model_velocity, ..base(kind) };
                row(&bench, &format!("{kind} {model_velocity:?} n={substeps}"), c);
            }
        }
    }

    header("low-pass τ on d̂");
    for kind in [ObserverKind::Leso, ObserverKind::Fteso] {
        for tau in [None, Some(0.1), Some(0.2), Some(0.3), Some(0.5), Some(1.0)] {
            row(&bench, &format!("{kind} τ={tau:?}"), ObserverConfig { d_hat_lowpass_tau: tau, ..base(kind) });
        }
    }
}
