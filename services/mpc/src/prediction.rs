//! The prediction model of Eq. (11): RK4 of the nominal model (no current) with the observer's
//! lumped disturbance d̂ held constant over the horizon. d̂ is an earth-frame acceleration of η̈
//! (Eq. 8), so it enters the body-frame dynamics as ν̇ += J(η)⁻¹ d̂, with J at the attitude now
//! ([`DisturbanceFrame::Body`], default) or along the prediction ([`DisturbanceFrame::Earth`]).
//! The fins follow their commands through the plant's slew law ([`ActuatorRamp`]).
//!
//! Positions are simulated relative to the vehicle's position now, which keeps the finite
//! differences of the linearisation free of the round-off of kilometre-sized coordinates.

use eddy_simulator::kinematics::nu_from_eta_dot;
use eddy_simulator::{ActuatorLimits, ActuatorRamp, Actuators, Remus100, State};
use nalgebra::{Vector3, Vector6};

use crate::config::{DisturbanceFrame, MpcConfig};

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

/// The discrete model F_d + B_d d̂ of Eq. (11).
pub(crate) struct Predictor {
    model: Remus100,
    /// The slew law without the range clamp: the QP keeps commands in range, and the finite
    /// differences must see the model's slope at the range's edge.
    limits: ActuatorLimits,
    dt: f64,
    substeps: u32,
    frame: DisturbanceFrame,
    /// d̂ (earth frame), and J(η_now)⁻¹ d̂.
    d_hat: Vector6<f64>,
    d_nu: Vector6<f64>,
}

impl Predictor {
    pub(crate) fn new(model: Remus100, c: &MpcConfig) -> Self {
        let limits = ActuatorLimits { thrust_max: f64::INFINITY, fin_max: f64::INFINITY, ..c.limits.clone() };
        Self {
            model,
            limits,
            dt: c.pred_dt,
            substeps: c.pred_substeps,
            frame: c.disturbance_frame,
            d_hat: Vector6::zeros(),
            d_nu: Vector6::zeros(),
        }
    }

    /// The disturbance held over the coming horizon, `eta0` the attitude now.
    pub(crate) fn set_disturbance(&mut self, d_hat: &Vector6<f64>, eta0: &Vector6<f64>) {
        self.d_nu = nu_from_eta_dot(eta0, d_hat);
        self.d_hat = *d_hat;
    }

    /// Simulates `traj` from its step `from` to its end, step i commanded by
    /// `commands[move_of_step(i)]`.
    pub(crate) fn simulate(
        &self,
        traj: &mut Trajectory,
        from: usize,
        commands: &[Actuators],
        move_of_step: impl Fn(usize) -> usize,
    ) {
        for i in from..traj.states.len() - 1 {
            let ramp = ActuatorRamp::new(&self.limits, traj.actuators[i], commands[move_of_step(i)]);
            traj.states[i + 1] = self.step(&traj.states[i], &ramp);
            traj.actuators[i + 1] = ramp.at(self.dt);
        }
    }

    /// One prediction step of `dt` in `substeps` RK4 steps, the actuators following `ramp`.
    fn step(&self, x: &State, ramp: &ActuatorRamp) -> State {
        let h = self.dt / f64::from(self.substeps);
        (0..self.substeps).fold(*x, |x, s| self.rk4(&x, f64::from(s) * h, h, ramp))
    }

    fn rk4(&self, x: &State, t0: f64, h: f64, ramp: &ActuatorRamp) -> State {
        let f = |s: &State, tau: f64| self.derivative(s, &ramp.at(t0 + tau));
        let k1 = f(x, 0.0);
        let k2 = f(&add_scaled(x, &k1, h / 2.0), h / 2.0);
        let k3 = f(&add_scaled(x, &k2, h / 2.0), h / 2.0);
        let k4 = f(&add_scaled(x, &k3, h), h);
        State {
            eta: x.eta + (k1.eta + (k2.eta + k3.eta) * 2.0 + k4.eta) * (h / 6.0),
            nu: x.nu + (k1.nu + (k2.nu + k3.nu) * 2.0 + k4.nu) * (h / 6.0),
        }
    }

    /// ẋ of the nominal model with ν̇ += J(η)⁻¹ d̂ (Eq. 11's B_d d̂ term).
    fn derivative(&self, x: &State, act: &Actuators) -> State {
        let mut d = self.model.derivative(x, act, &Vector3::zeros());
        d.nu += match self.frame {
            DisturbanceFrame::Body => self.d_nu,
            DisturbanceFrame::Earth => nu_from_eta_dot(&x.eta, &self.d_hat),
        };
        d
    }
}

fn add_scaled(x: &State, d: &State, h: f64) -> State {
    State { eta: x.eta + d.eta * h, nu: x.nu + d.nu * h }
}

#[cfg(test)]
mod tests {
    use super::*;
    use eddy_simulator::{ConstantCurrent, Plant, PlantConfig, Remus100Params};

    /// Largest position error over the horizon of `config` against the same prediction with
    /// 50 sub-steps, for a vehicle heading north and drifting east with a `drift` m/s
    /// cross-current: the nominal model sees the drift as sway, the stiffest case (λ ≈ 40 |v| s⁻¹).
    fn worst_error(config: &MpcConfig, drift: f64) -> f64 {
        let current = ConstantCurrent { speed: drift, direction: std::f64::consts::FRAC_PI_2 };
        let start = State { eta: Vector6::new(0.0, 0.0, 50.0, 0.0, 0.0, 0.0), nu: Vector6::new(1.5, drift, 0.0, 0.0, 0.0, 0.0) };
        let cruise = Actuators::new(4.0, 0.05, -0.02);
        let plant = Plant::new(Remus100Params::default(), PlantConfig::default(), start).with_actuators(cruise);
        let nominal = Remus100::new(Remus100Params::default());
        let d_hat = plant.disturbance(&nominal, &current);
        let predict = |substeps| {
            let mut p = Predictor::new(nominal.clone(), &MpcConfig { pred_substeps: substeps, ..config.clone() });
            p.set_disturbance(&d_hat, &start.eta);
            let mut traj = Trajectory::new(config.n_p);
            traj.states[0] = start;
            traj.actuators[0] = cruise;
            p.simulate(&mut traj, 0, &[Actuators::new(4.0, 0.1, 0.05)], |_| 0);
            traj
        };
        let (fine, coarse) = (predict(50), predict(config.pred_substeps));
        fine.states.iter().zip(&coarse.states).map(|(a, b)| (a.position() - b.position()).norm()).fold(0.0, f64::max)
    }

    /// Measured at pred_dt = 0.2 s (default), 2 m/s drift: 5 sub-steps diverge (16 m), 6 give
    /// 1e-4 m; at 1.5 m/s 5 suffice. At the paper's 0.05 s, 1 sub-step diverges from 1.5 m/s on.
    #[test]
    fn default_substeps_are_stable_and_accurate_up_to_2_m_per_s_drift() {
        for config in [MpcConfig::default(), MpcConfig::paper()] {
            for frame in [DisturbanceFrame::Body, DisturbanceFrame::Earth] {
                let config = MpcConfig { disturbance_frame: frame, ..config.clone() };
                for drift in [0.5, 1.0, 1.5, 2.0] {
                    let e = worst_error(&config, drift);
                    assert!(e < 1e-3, "pred_dt {} x {} sub-steps, {frame:?}, drift {drift}: {e} m", config.pred_dt, config.pred_substeps);
                }
            }
        }
    }
}
