//! The prediction model: RK4 of the nominal model with a disturbance held constant over the
//! horizon. With [`Prediction::LumpedDisturbance`] that is Eq. (11): no current, the observer's
//! lumped disturbance d̂ added. With [`Prediction::CurrentEstimate`] the nominal model runs in
//! the estimated current V̂_c (constant in the earth frame) and only the residual
//! d̂ − d_model(V̂_c) is added, scaled by `residual_gain` (default 0). The added term is an earth-frame acceleration of η̈ (Eq. 8), so it
//! enters the body-frame dynamics as ν̇ += J(η)⁻¹ d, with J at the attitude now
//! ([`DisturbanceFrame::Body`], default) or along the prediction ([`DisturbanceFrame::Earth`]).
//! The fins follow their commands through the plant's slew law ([`ActuatorRamp`]).
//!
//! Positions are simulated relative to the vehicle's position now, which keeps the finite
//! differences of the linearisation free of the round-off of kilometre-sized coordinates.

use eddy_model::kinematics::nu_from_eta_dot;
use eddy_model::{ActuatorLimits, ActuatorRamp, Actuators, Remus100, State};
use nalgebra::{Matrix6, Schur, Vector3, Vector6};

use crate::config::{DisturbanceFrame, MpcConfig, Prediction};
use crate::current::model_disturbance;

mod sensitivity;
pub(crate) use sensitivity::{Sensitivities, StateSensitivity};

/// Largest h ρ the adaptive sub-steps allow (RK4 is stable to 2.79 on the real axis, 2.83 on the
/// imaginary one).
const STABLE_H_RHO: f64 = 2.0;
/// Most RK4 sub-steps per prediction step.
const MAX_SUBSTEPS: u32 = 12;
/// Velocity step of the stiffness estimate's finite differences (m/s, rad/s).
const JAC_STEP: f64 = 1e-5;
/// QR sweeps the Schur decomposition of the stiffness estimate may take: nalgebra's
/// `complex_eigenvalues` sweeps without a bound and never returns for some matrices
/// (docs/performance.md, 9).
const SCHUR_MAX_SWEEPS: usize = 200;
/// RK4's stage times as fractions of the step.
const RK4_NODES: [f64; 4] = [0.0, 0.5, 0.5, 1.0];

/// A predicted trajectory: the state and the standing actuators at the start of each step
/// (index 0: now; index i: after step i).
#[derive(Clone)]
pub(crate) struct Trajectory {
    pub(crate) states: Vec<State>,
    pub(crate) actuators: Vec<Actuators>,
}

impl Trajectory {
    pub(crate) fn new(n_p: usize) -> Self {
        Self { states: vec![State::default(); n_p + 1], actuators: vec![Actuators::default(); n_p + 1] }
    }

    /// Copies the part of `other` up to step `i` (the start of a re-simulation).
    pub(crate) fn copy_prefix(&mut self, other: &Trajectory, i: usize) {
        self.states[..=i].copy_from_slice(&other.states[..=i]);
        self.actuators[..=i].copy_from_slice(&other.actuators[..=i]);
    }
}

/// The discrete model: F_d + B_d d̂ of Eq. (11), or F_d in V̂_c + B_d (d̂ − d_model(V̂_c)).
pub(crate) struct Predictor {
    model: Remus100,
    /// The slew law without the range clamp: the QP keeps commands in range, and the finite
    /// differences must see the model's slope at the range's edge.
    limits: ActuatorLimits,
    dt: f64,
    /// The configured fewest RK4 sub-steps per prediction step of the cost's and of the
    /// linearisation's simulations, and this cycle's (at least as many).
    min_substeps: u32,
    substeps: u32,
    min_linearise_substeps: u32,
    linearise_substeps: u32,
    frame: DisturbanceFrame,
    prediction: Prediction,
    residual_gain: f64,
    /// The current the model runs in (earth frame): V̂_c, or zero for the lumped prediction.
    current: Vector3<f64>,
    /// The added disturbance (earth frame), and J(η_now)⁻¹ of it.
    d_earth: Vector6<f64>,
    d_nu: Vector6<f64>,
}

impl Predictor {
    pub(crate) fn new(model: Remus100, c: &MpcConfig) -> Self {
        let limits = ActuatorLimits { thrust_max: f64::INFINITY, fin_max: f64::INFINITY, ..c.limits.clone() };
        Self {
            model,
            limits,
            dt: c.pred_dt,
            min_substeps: c.pred_substeps,
            substeps: c.pred_substeps,
            min_linearise_substeps: c.linearise_substeps,
            linearise_substeps: c.linearise_substeps,
            frame: c.disturbance_frame,
            prediction: c.prediction,
            residual_gain: c.residual_gain,
            current: Vector3::zeros(),
            d_earth: Vector6::zeros(),
            d_nu: Vector6::zeros(),
        }
    }

    /// The water over the coming horizon: d̂ and the current estimate V̂_c of this cycle, `x0`
    /// and `a0` the state and the actuators now.
    pub(crate) fn set_disturbance(&mut self, d_hat: &Vector6<f64>, current: &Vector3<f64>, x0: &State, a0: &Actuators) {
        (self.current, self.d_earth) = match self.prediction {
            Prediction::LumpedDisturbance => (Vector3::zeros(), *d_hat),
            Prediction::CurrentEstimate => {
                (*current, (d_hat - model_disturbance(&self.model, x0, a0, current)) * self.residual_gain)
            }
        };
        self.d_nu = nu_from_eta_dot(&x0.eta, &self.d_earth);
        let stable = self.stable_substeps(x0, a0);
        self.substeps = stable.max(self.min_substeps);
        self.linearise_substeps = stable.max(self.min_linearise_substeps);
    }

    /// Sub-steps that keep RK4 stable at the state now: h ρ ≤ [`STABLE_H_RHO`], ρ the spectral
    /// radius of ∂ν̇/∂ν (forward differences), at least 1, at most [`MAX_SUBSTEPS`]. The
    /// quadratic damping makes ρ grow with the speed through the water the model sees (sway:
    /// ≈ 40 |v_r| s⁻¹), which is large whenever that model's water is wrong:
    /// before the current estimate has settled, or always with the lumped prediction in a
    /// current (2 m/s of drift seen as sway: ρ ≈ 80 s⁻¹).
    fn stable_substeps(&self, x0: &State, a0: &Actuators) -> u32 {
        let f0 = self.model.nu_dot(x0, a0, &self.current);
        let jac = Matrix6::from_fn(|i, j| {
            let mut x = *x0;
            x.nu[j] += JAC_STEP;
            (self.model.nu_dot(&x, a0, &self.current)[i] - f0[i]) / JAC_STEP
        });
        if !jac.iter().all(|v| v.is_finite()) {
            return 1;
        }
        let rho = spectral_radius(&jac);
        let needed = (self.dt * rho / STABLE_H_RHO).ceil();
        (needed.min(f64::from(MAX_SUBSTEPS)) as u32).max(1)
    }

    /// This cycle's RK4 sub-steps per prediction step: of the cost's simulations, and of the
    /// linearisation's.
    pub(crate) fn substeps(&self) -> u32 {
        self.substeps
    }

    pub(crate) fn linearise_substeps(&self) -> u32 {
        self.linearise_substeps
    }

    /// The current the model runs in this cycle (earth frame).
    pub(crate) fn current(&self) -> Vector3<f64> {
        self.current
    }

    /// Simulates `traj` from its step `from` to its end in `substeps` RK4 steps per prediction
    /// step, step i commanded by `commands[move_of_step(i)]`.
    pub(crate) fn simulate(
        &self,
        traj: &mut Trajectory,
        from: usize,
        substeps: u32,
        commands: &[Actuators],
        move_of_step: impl Fn(usize) -> usize,
    ) {
        for i in from..traj.states.len() - 1 {
            let ramp = ActuatorRamp::new(&self.limits, traj.actuators[i], commands[move_of_step(i)]);
            traj.states[i + 1] = self.step(&traj.states[i], substeps, &ramp);
            traj.actuators[i + 1] = ramp.at(self.dt);
        }
    }

    /// One prediction step of `dt` in `substeps` RK4 steps, the actuators following `ramp`.
    fn step(&self, x: &State, substeps: u32, ramp: &ActuatorRamp) -> State {
        let h = self.dt / f64::from(substeps);
        (0..substeps).fold(*x, |x, s| self.rk4(&x, f64::from(s) * h, h, ramp))
    }

    fn rk4(&self, x: &State, t0: f64, h: f64, ramp: &ActuatorRamp) -> State {
        let mut k = [State::default(); 4];
        for s in 0..4 {
            let y = if s == 0 { *x } else { add_scaled(x, &k[s - 1], RK4_NODES[s] * h) };
            k[s] = self.derivative(&y, &ramp.at(t0 + RK4_NODES[s] * h));
        }
        rk4_combine(x, &k, h)
    }

    /// ẋ of the nominal model in the current with ν̇ += J(η)⁻¹ d (Eq. 11's B_d d̂ term).
    fn derivative(&self, x: &State, act: &Actuators) -> State {
        let mut d = self.model.derivative(x, act, &self.current);
        d.nu += match self.frame {
            DisturbanceFrame::Body => self.d_nu,
            DisturbanceFrame::Earth => nu_from_eta_dot(&x.eta, &self.d_earth),
        };
        d
    }
}

fn add_scaled(x: &State, d: &State, h: f64) -> State {
    State { eta: x.eta + d.eta * h, nu: x.nu + d.nu * h }
}

/// x + h/6 (k1 + 2 k2 + 2 k3 + k4).
fn rk4_combine(x: &State, k: &[State; 4], h: f64) -> State {
    State {
        eta: x.eta + (k[0].eta + (k[1].eta + k[2].eta) * 2.0 + k[3].eta) * (h / 6.0),
        nu: x.nu + (k[0].nu + (k[1].nu + k[2].nu) * 2.0 + k[3].nu) * (h / 6.0),
    }
}

/// ρ(A), the largest eigenvalue modulus, in a bounded number of sweeps; when they do not
/// converge, the largest absolute row sum, an upper bound of ρ (more sub-steps, never fewer).
fn spectral_radius(a: &Matrix6<f64>) -> f64 {
    match Schur::try_new(*a, f64::EPSILON, SCHUR_MAX_SWEEPS) {
        Some(schur) => schur.complex_eigenvalues().iter().fold(0f64, |m, l| m.max(l.norm())),
        None => a.row_iter().map(|row| row.abs().sum()).fold(0f64, f64::max),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use eddy_model::Remus100Params;
    use eddy_simulator::{ConstantCurrent, CurrentField, Plant, PlantConfig};

    /// Largest position error over the horizon of `config` against the same prediction with
    /// 50 sub-steps, for a vehicle heading north and drifting east with a `drift` m/s
    /// cross-current. The lumped prediction sees the drift as sway, the stiffest case
    /// (ρ ≈ 40 |v| s⁻¹); the current-aware one is given the true current.
    fn worst_error(config: &MpcConfig, drift: f64) -> f64 {
        let current = ConstantCurrent { speed: drift, direction: std::f64::consts::FRAC_PI_2 };
        let start = State {
            eta: Vector6::new(0.0, 0.0, 50.0, 0.0, 0.0, 0.0),
            nu: Vector6::new(1.5, drift, 0.0, 0.0, 0.0, 0.0),
        };
        let cruise = Actuators::new(4.0, 0.05, -0.02);
        let plant = Plant::new(Remus100Params::default(), PlantConfig::default(), start).with_actuators(cruise);
        let nominal = Remus100::new(Remus100Params::default());
        let d_hat = plant.disturbance(&nominal, &current);
        let v_c = current.velocity(&start.position(), 0.0);
        let predict = |substeps| {
            let mut p = Predictor::new(nominal.clone(), &MpcConfig { pred_substeps: substeps, ..config.clone() });
            p.set_disturbance(&d_hat, &v_c, &start, &cruise);
            let mut traj = Trajectory::new(config.n_p);
            traj.states[0] = start;
            traj.actuators[0] = cruise;
            p.simulate(&mut traj, 0, p.substeps(), &[Actuators::new(4.0, 0.1, 0.05)], |_| 0);
            traj
        };
        let (fine, coarse) = (predict(50), predict(config.pred_substeps));
        fine.states.iter().zip(&coarse.states).map(|(a, b)| (a.position() - b.position()).norm()).fold(0.0, f64::max)
    }

    /// The adaptive count keeps any minimum stable where a fixed count diverges (lumped, 2 m/s
    /// drift); the errors per sub-step count are in docs/departures.md, 1.4.
    #[test]
    fn default_substeps_are_stable_and_accurate_up_to_2_m_per_s_drift() {
        let lumped = MpcConfig { prediction: Prediction::LumpedDisturbance, ..MpcConfig::default() };
        for config in [MpcConfig::default(), lumped, MpcConfig::paper()] {
            for frame in [DisturbanceFrame::Body, DisturbanceFrame::Earth] {
                let config = MpcConfig { disturbance_frame: frame, ..config.clone() };
                for drift in [0.5, 1.0, 1.5, 2.0] {
                    let e = worst_error(&config, drift);
                    let what = format!(
                        "{:?}, pred_dt {} x {} sub-steps, {frame:?}, drift {drift}",
                        config.prediction, config.pred_dt, config.pred_substeps
                    );
                    assert!(e < 1e-3, "{what}: {e} m");
                }
            }
        }
    }

    /// ∂ν̇/∂ν of an envelope run (current 1 m/s toward 15°, observer-less MPC) on which
    /// nalgebra's unbounded `complex_eigenvalues` never returned, column by column.
    const NON_CONVERGING: [f64; 36] = [
        -0.2561670471148969,
        -0.007169732672753642,
        0.051963975272105396,
        0.01816445608371353,
        -0.0020025031707490704,
        0.0035950432466028133,
        0.03088533579650998,
        -1.3271607298121975,
        -0.11869310322656856,
        -3.2046608854363607,
        -0.0011692193055325845,
        -7.463446338566389,
        -0.1366462523862133,
        0.11872730486250925,
        -1.5153599691195527,
        0.0,
        7.5588784075620525,
        -8.673617379884034e-14,
        -0.000543436790706453,
        -0.05597931501356498,
        0.0020977332085422244,
        -0.12759362175707167,
        0.013880112376303542,
        0.003039732084575072,
        0.1342321756039877,
        -5.239383770588856e-5,
        0.9794347219708965,
        -0.00012651405478791844,
        -0.9817373256616658,
        -0.11593160750946253,
        -0.006117427048257794,
        -0.9506021462893365,
        6.961299923546709e-5,
        3.7019090328938016,
        0.11634751040600319,
        -1.1482746996329967,
    ];

    #[test]
    fn the_spectral_radius_returns_on_a_matrix_whose_schur_sweeps_do_not_converge() {
        let a = Matrix6::from_column_slice(&NON_CONVERGING);
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || tx.send(spectral_radius(&a)));
        let rho = rx.recv_timeout(std::time::Duration::from_secs(20)).expect("ρ returns, bounded");
        // ρ of a real matrix is at least |trace| / n and at most any induced norm.
        let row_sums = a.row_iter().map(|row| row.abs().sum()).fold(0f64, f64::max);
        assert!(rho.is_finite() && rho >= a.trace().abs() / 6.0 && rho <= row_sums, "ρ = {rho}");
    }

    #[test]
    fn the_spectral_radius_of_a_converging_matrix_is_its_largest_eigenvalue_modulus() {
        // Eigenvalues −3 and −1 ± 2i: ρ = 3.
        let mut a = Matrix6::zeros();
        a[(0, 0)] = -3.0;
        a[(1, 1)] = -1.0;
        a[(1, 2)] = 2.0;
        a[(2, 1)] = -2.0;
        a[(2, 2)] = -1.0;
        assert!((spectral_radius(&a) - 3.0).abs() < 1e-12);
    }
}
