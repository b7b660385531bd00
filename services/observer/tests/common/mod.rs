//! The test bench shared by the observer tests: the real plant (true parameters, B = 306 N) in
//! a current, measured every T_s, with the true lumped disturbance d of Eq. (7) alongside.
#![allow(dead_code)] // each test file uses a different part of the bench

use eddy_model::kinematics::{eta_dot, nu_from_eta_dot, rotation};
use eddy_model::{Actuators, Remus100Params, State};
use eddy_observer::{NominalModel, Observer, ObserverConfig, ObserverInput, ObserverKind, ObserverOutput};
use eddy_simulator::{ConstantCurrent, CurrentField, Plant, PlantConfig, Sensor, SensorNoise};
use nalgebra::{Vector3, Vector6};

pub const TS: f64 = 0.05;
/// Absolute error floor of the accuracy checks: 0.02 m/s² (translations), 0.02 rad/s² (angles).
pub const FLOOR: f64 = 0.02;

/// 1 m/s toward east: a cross current for the vehicle that starts heading north.
pub fn cross_current() -> ConstantCurrent {
    ConstantCurrent { speed: 1.0, direction: 90f64.to_radians() }
}

/// A current that is off before `on_at` (s) and equal to `field` from then on.
pub struct Switched<F> {
    pub on_at: f64,
    pub field: F,
}

impl<F: CurrentField> CurrentField for Switched<F> {
    fn velocity(&self, pos: &Vector3<f64>, t: f64) -> Vector3<f64> {
        if t >= self.on_at {
            self.field.velocity(pos, t)
        } else {
            Vector3::zeros()
        }
    }
}

/// One sample of a run: time, measurement, true d.
pub struct Sample {
    pub t: f64,
    pub input: ObserverInput,
    pub d: Vector6<f64>,
}

/// Runs the plant for `seconds` at a fixed `thrust` (fins at zero), heading north at depth 20 m,
/// at the propeller's trim roll, moving through the water at the straight-flight speed and with
/// the water at t = 0 (`current_at_start` is the earth-frame current then). Returns the sample
/// at t = 0 and after every period.
pub fn simulate(
    thrust: f64,
    seconds: f64,
    field: &dyn CurrentField,
    current_at_start: Vector3<f64>,
    noise: SensorNoise,
) -> Vec<Sample> {
    let params = Remus100Params::default();
    let phi0 = params.trim_roll(thrust).expect("thrust below the largest righting moment");
    let eta = Vector6::new(0.0, 0.0, 20.0, phi0, 0.0, 0.0);
    let water = rotation(phi0, 0.0, 0.0).transpose() * current_at_start;
    let u0 = (thrust / -params.x_uu).sqrt();
    let nu = Vector6::new(u0 + water[0], water[1], water[2], 0.0, 0.0, 0.0);
    let command = Actuators::new(thrust, 0.0, 0.0);
    let mut plant =
        Plant::new(params, PlantConfig { ts: TS, ..Default::default() }, State { eta, nu }).with_actuators(command);
    let nominal = NominalModel::default();
    let mut sensor = Sensor::new(noise);
    let mut sample = |plant: &Plant| {
        let (eta, nu) = sensor.measure(plant.state());
        Sample {
            t: plant.time(),
            input: ObserverInput { eta, nu, actuators: plant.actuators() },
            d: plant.disturbance(nominal.model(), field),
        }
    };
    let steps = (seconds / TS).round() as usize;
    let mut out = Vec::with_capacity(steps + 1);
    out.push(sample(&plant));
    for _ in 0..steps {
        plant.step(command, field);
        assert!(plant.state().is_finite(), "plant blew up at t = {}", plant.time());
        out.push(sample(&plant));
    }
    out
}

/// When the current of [`step_run`] switches on (mid-period, s).
pub const STEP_AT: f64 = 5.0 + TS / 2.0;

/// The disturbance step: the passive vehicle (no thrust) at rest in still water until the 1 m/s
/// cross current switches on at [`STEP_AT`]; 60 s.
pub fn step_run(noise: SensorNoise) -> Vec<Sample> {
    let field = Switched { on_at: STEP_AT, field: cross_current() };
    simulate(0.0, 60.0, &field, Vector3::zeros(), noise)
}

/// The passive vehicle (no thrust) moving with a cross current of `speed` (m/s, toward east)
/// from t = 0: d is nearly constant (the vehicle crabs through the nominal model's still
/// water), so a fresh observer (z3 = 0) sees a clean step of d at t = 0.
pub fn crab_run(speed: f64, seconds: f64, noise: SensorNoise) -> Vec<Sample> {
    let field = ConstantCurrent { speed, ..cross_current() };
    simulate(0.0, seconds, &field, field.velocity(&Vector3::zeros(), 0.0), noise)
}

/// A synthetic disturbance on the nominal vehicle itself (no thrust, still water, at rest at
/// 20 m depth heading north): ν̇ = ν̇_nom + J⁻¹(η) d(t), so η̈ = η̈_nom + d(t) exactly and the
/// true lumped disturbance is d(t). RK4 with 10 sub-steps per period.
pub fn synthetic_run(seconds: f64, d: impl Fn(f64) -> Vector6<f64>) -> Vec<Sample> {
    let nominal = NominalModel::default();
    let act = Actuators::default();
    let rate = |x: &State, t: f64| State {
        eta: eta_dot(&x.eta, &x.nu),
        nu: nominal.model().nu_dot(x, &act, &Vector3::zeros()) + nu_from_eta_dot(&x.eta, &d(t)),
    };
    let add = |x: &State, k: &State, h: f64| State { eta: x.eta + k.eta * h, nu: x.nu + k.nu * h };
    let h = TS / 10.0;
    let mut x = State { eta: Vector6::new(0.0, 0.0, 20.0, 0.0, 0.0, 0.0), nu: Vector6::zeros() };
    let sample =
        |x: &State, t: f64| Sample { t, input: ObserverInput { eta: x.eta, nu: x.nu, actuators: act }, d: d(t) };
    let steps = (seconds / TS).round() as usize;
    let mut out = vec![sample(&x, 0.0)];
    for k in 0..steps * 10 {
        let t = k as f64 * h;
        let k1 = rate(&x, t);
        let k2 = rate(&add(&x, &k1, h / 2.0), t + h / 2.0);
        let k3 = rate(&add(&x, &k2, h / 2.0), t + h / 2.0);
        let k4 = rate(&add(&x, &k3, h), t + h);
        x.eta += (k1.eta + (k2.eta + k3.eta) * 2.0 + k4.eta) * (h / 6.0);
        x.nu += (k1.nu + (k2.nu + k3.nu) * 2.0 + k4.nu) * (h / 6.0);
        if (k + 1) % 10 == 0 {
            out.push(sample(&x, (k + 1) as f64 * h));
        }
    }
    out
}

pub fn config(kind: ObserverKind) -> ObserverConfig {
    ObserverConfig { kind, ..Default::default() }
}

/// Feeds every sample to a fresh observer with `config`; panics on any error.
pub fn observe(config: ObserverConfig, samples: &[Sample]) -> Vec<ObserverOutput> {
    let mut obs = Observer::new(config, NominalModel::default()).expect("valid config");
    samples.iter().map(|s| obs.update(&s.input).expect("clean input")).collect()
}

/// |d̂_j − d_j| ≤ fraction · |d_j| + FLOOR, per DOF.
pub fn in_band(d_hat: &Vector6<f64>, d: &Vector6<f64>, fraction: f64) -> [bool; 6] {
    std::array::from_fn(|j| (d_hat[j] - d[j]).abs() <= fraction * d[j].abs() + FLOOR)
}

/// Per DOF, the time from `t_step` until d̂ enters the 5 % band (+ FLOOR) around d and stays in
/// it to the end of the run; `None` if it is outside at the last sample.
pub fn settling_times(out: &[ObserverOutput], samples: &[Sample], t_step: f64) -> [Option<f64>; 6] {
    let mut last_out = [None; 6];
    for (o, s) in out.iter().zip(samples) {
        for (j, ok) in in_band(&o.d_hat, &s.d, 0.05).into_iter().enumerate() {
            if !ok {
                last_out[j] = Some(s.t);
            }
        }
    }
    let end = samples.last().expect("samples").t;
    last_out.map(|t| match t {
        Some(t) if t >= end => None,
        Some(t) => Some((t + TS - t_step).max(0.0)),
        None => Some(0.0),
    })
}

/// Ripple of d̂ over the samples with t ≥ `from`, the largest over the DOFs in `dofs`:
/// (std dev of the step-to-step change of d̂, std dev of d̂ − d).
pub fn ripple(out: &[ObserverOutput], samples: &[Sample], from: f64, dofs: std::ops::Range<usize>) -> (f64, f64) {
    let k0 = samples.iter().position(|s| s.t >= from).expect("window inside the run");
    dofs.map(|j| {
        let steps = (k0 + 1..out.len()).map(|k| out[k].d_hat[j] - out[k - 1].d_hat[j]);
        let errors = (k0..out.len()).map(|k| out[k].d_hat[j] - samples[k].d[j]);
        (std_dev(steps), std_dev(errors))
    })
    .fold((0.0, 0.0), |(a, b), (s, e)| (a.max(s), b.max(e)))
}

/// Standard deviation of a series.
pub fn std_dev(x: impl Iterator<Item = f64> + Clone) -> f64 {
    let n = x.clone().count() as f64;
    let mean = x.clone().sum::<f64>() / n;
    (x.map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt()
}

/// Pose noise σ = 0.05 m on the positions (angles and velocities clean), seeded.
pub fn pose_noise(seed: u64) -> SensorNoise {
    SensorNoise { sigma_eta: [0.05, 0.05, 0.05, 0.0, 0.0, 0.0], seed, ..Default::default() }
}

/// A vector as "[a, b, ...]" with `digits` decimals.
pub fn fmt6(v: &Vector6<f64>, digits: usize) -> String {
    let parts: Vec<String> = v.iter().map(|x| format!("{x:.digits$}")).collect();
    format!("[{}]", parts.join(", "))
}
