//! The ocean current V̂_c recovered from the observer's lumped disturbance d̂ (Eq. 7).
//!
//! In a current, almost all of d̂ is the nominal model's reaction to a water velocity it does
//! not know about. The current that explains it solves, on the translational channels,
//!
//! d_model(V) = η̈(x̂, u, V) − η̈(x̂, u, 0) = d̂,
//!
//! with the nominal [`Remus100`]. The unknown is the horizontal current [V_N, V_E] (the paper's
//! currents are horizontal; V_D = 0); the three residuals are the earth-frame x, y, z channels.
//!
//! d̂ lags the true d by seconds ([`lag`]), so the model's side is passed through the same lag:
//! each update linearises d_model at the last estimate, d_model(V) ≈ c + J V with
//! c = d_model(V̂) − J V̂ and J = ∂d_model/∂V (forward differences), filters c and J through the
//! observer's response H, and takes the regularised Gauss-Newton step
//!
//! min |H[c] + H[J] V − d̂|² + μ |V − V̂|²,
//!
//! one step per update (the filter's memory carries the earlier linearisations). The Tikhonov term
//! is needed: along the vehicle's axis the current shows only through the weak surge drag
//! (2·|X_u|u|| u_r / m ≈ 0.2 m/s² per m/s at 2 m/s), and at rest every sensitivity vanishes (all
//! damping is quadratic), so without it the estimate would follow the observer's noise along the
//! weak direction, or be undefined. With it each direction converges at the rate σ² / (σ² + μ)
//! per update, σ its sensitivity, and a d̂ that stays at zero leaves the estimate where it is.
//! The change per update is limited as well (`max_rate`).
//!
//! Pure and allocation-free: a 2 × 2 solve per update.

mod lag;

use eddy_simulator::{Actuators, Remus100, State};
use nalgebra::{Matrix2, Matrix3, Matrix3x2, Vector2, Vector3, Vector6};

pub use lag::ObserverResponse;
use lag::Lag;

/// Forward-difference step of the Jacobian (m/s).
const FD_STEP: f64 = 1e-4;

/// Settings of the current estimator.
#[derive(Clone, Debug, PartialEq)]
pub struct CurrentEstimation {
    /// μ ((m/s²)² per (m/s)²): weight of the pull toward the previous estimate. Default 2: the
    /// sway direction (σ ≈ 1 m/s² per m/s at 2 m/s through the water, from the lift term Y_uv)
    /// converges within a few cycles, the surge direction (σ ≈ 0.2) with a time constant of
    /// about 2.5 s (0.05 s cycles), which smooths the observer's noise along it. Measured, vortex,
    /// LESO-MPC, 400 s: μ = 2 RMSE 0.67 m, μ = 20 0.69 m.
    pub regularisation: f64,
    /// Largest speed (m/s) the estimate may take. Default 5 (the scenarios' limit).
    pub max_speed: f64,
    /// Largest change of the estimate (m/s per s). Default 0.05: 2 m/s is reached 40 s after the
    /// start (while the vehicle dives), and a d̂ that no current explains (an observer far from
    /// convergence, a sharp turn) moves the estimate by at most 2.5 mm/s per cycle; the vortex's
    /// current changes by < 0.05 m/s per s along the path. Measured, FTESO-MPC, full missions
    /// (30° / 120° / vortex, RMSE and time): 0.05: 4.8 m in 882 s / 9.4 m in 2495 s / 2.0 m in
    /// 3406 s; 0.2: 3.6 m in 929 s / 5.8 m, not done in 3000 s (the vehicle weaves ±1 rad in
    /// heading) / 2.6 m, not done in 3600 s.
    pub max_rate: f64,
    /// How the observer's d̂ follows the true d; `None`: without lag (an exact d̂).
    pub response: Option<ObserverResponse>,
}

impl Default for CurrentEstimation {
    /// μ = 2, 5 m/s, 0.05 m/s², no lag: set `response` to the observer's that feeds d̂.
    fn default() -> Self {
        Self { regularisation: 2.0, max_speed: 5.0, max_rate: 0.05, response: None }
    }
}

/// d_model(V) = η̈(x, u, V) − η̈(x, u, 0): the lumped disturbance of Eq. (7) that a current V
/// (earth frame) alone causes, as the nominal model sees it.
pub fn model_disturbance(model: &Remus100, x: &State, act: &Actuators, v_c: &Vector3<f64>) -> Vector6<f64> {
    model.eta_ddot(x, act, v_c) - model.eta_ddot(x, act, &Vector3::zeros())
}

/// The estimator: its settings, the nominal model, the observer's lag and the last estimate.
#[derive(Clone, Debug)]
pub struct CurrentEstimator {
    model: Remus100,
    config: CurrentEstimation,
    lag: Option<Lag>,
    /// Largest change per update (m/s): `max_rate` × the update period.
    max_change: f64,
    /// [V_N, V_E] (m/s).
    estimate: Vector2<f64>,
}

impl CurrentEstimator {
    /// An estimator on the nominal model `model`, updated every `period` seconds, starting from
    /// still water.
    pub fn new(model: Remus100, config: CurrentEstimation, period: f64) -> Self {
        let lag = config.response.as_ref().map(|r| Lag::new(r, period));
        let max_change = config.max_rate * period;
        Self { model, config, lag, max_change, estimate: Vector2::zeros() }
    }

    /// The last estimate, earth frame [V_N, V_E, 0] (m/s).
    pub fn estimate(&self) -> Vector3<f64> {
        Vector3::new(self.estimate[0], self.estimate[1], 0.0)
    }

    /// Updates the estimate from the state x̂, the actuators standing and d̂ (earth frame) of
    /// this cycle, and returns it. Non-finite inputs leave the estimate unchanged.
    pub fn update(&mut self, x: &State, act: &Actuators, d_hat: &Vector6<f64>) -> Vector3<f64> {
        if !(x.is_finite() && act.is_finite() && d_hat.iter().all(|v| v.is_finite())) {
            return self.estimate();
        }
        let (c, jac) = self.linearise(x, act);
        let signals = Matrix3::from_columns(&[c, jac.column(0).into_owned(), jac.column(1).into_owned()]);
        let seen = self.lag.as_mut().map_or(signals, |l| l.step(&signals));
        let (c, jac) = (seen.column(0).into_owned(), Matrix3x2::from_columns(&[seen.column(1), seen.column(2)]));
        let target = Vector3::new(d_hat[0], d_hat[1], d_hat[2]) - c;
        let mu = self.config.regularisation;
        let normal = jac.transpose() * jac + Matrix2::identity() * mu;
        let rhs = jac.transpose() * target + self.estimate * mu;
        if let Some(v) = normal.cholesky().map(|ch| ch.solve(&rhs)).filter(|v| v.iter().all(|c| c.is_finite())) {
            let next = self.estimate + clamp_norm(v - self.estimate, self.max_change);
            self.estimate = clamp_norm(next, self.config.max_speed);
        }
        self.estimate()
    }

    /// d_model(V) ≈ c + J V around the estimate: (c, J) on the translational channels.
    fn linearise(&self, x: &State, act: &Actuators) -> (Vector3<f64>, Matrix3x2<f64>) {
        let base = self.model.eta_ddot(x, act, &Vector3::zeros());
        let at = |v: &Vector2<f64>| {
            let a = self.model.eta_ddot(x, act, &Vector3::new(v[0], v[1], 0.0)) - base;
            Vector3::new(a[0], a[1], a[2])
        };
        let y = at(&self.estimate);
        let column = |k: usize| (at(&(self.estimate + Vector2::ith(k, FD_STEP))) - y) / FD_STEP;
        let jac = Matrix3x2::from_columns(&[column(0), column(1)]);
        (y - jac * self.estimate, jac)
    }
}

/// `v` scaled down to length `max` if it is longer.
fn clamp_norm(v: Vector2<f64>, max: f64) -> Vector2<f64> {
    v * (max / v.norm()).min(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use eddy_simulator::{ConstantCurrent, CurrentField, Plant, PlantConfig, Remus100Params};

    fn nominal() -> Remus100 {
        Remus100::new(Remus100Params::default())
    }

    /// A plant heading `psi` at `water` m/s of surge and `sway` m/s of sway through the water,
    /// in `current` (its velocity over ground is the sum), with cruise thrust and small fins.
    fn plant_in(current: &ConstantCurrent, psi: f64, water: f64, sway: f64) -> Plant {
        let mut eta = Vector6::new(0.0, 0.0, 50.0, 0.0, 0.0, psi);
        eta[4] = 0.02;
        let v_c = current.velocity(&Vector3::zeros(), 0.0);
        let nu_c = eddy_simulator::kinematics::rotation(0.0, 0.02, psi).transpose() * v_c;
        let nu = Vector6::new(water + nu_c[0], sway + nu_c[1], nu_c[2], 0.0, 0.0, 0.01);
        let act = Actuators::new(1.62 * water * water, 0.03, -0.02);
        Plant::new(Remus100Params::default(), PlantConfig::default(), State { eta, nu }).with_actuators(act)
    }

    /// Runs `cycles` updates on the plant's true d, frozen; returns every estimate.
    fn estimates(plant: &Plant, current: &ConstantCurrent, cycles: usize) -> Vec<Vector3<f64>> {
        let mut est = CurrentEstimator::new(nominal(), CurrentEstimation::default(), 0.05);
        let d = plant.disturbance(&nominal(), current);
        (0..cycles).map(|_| est.update(plant.state(), &plant.actuators(), &d)).collect()
    }

    #[test]
    fn recovers_a_known_current_when_sway_is_excited() {
        for (speed, direction) in [(2.0, 30f64), (2.0, 120.0), (1.0, -75.0), (0.3, 200.0)] {
            let current = ConstantCurrent { speed, direction: direction.to_radians() };
            let truth = current.velocity(&Vector3::zeros(), 0.0);
            for (psi, sway) in [(1.107, 0.2), (-2.5, -0.1)] {
                let plant = plant_in(&current, psi, 2.2, sway);
                let last = *estimates(&plant, &current, 1200).last().unwrap();
                let error = (last - truth).norm();
                assert!(error < 0.01, "current {speed} m/s toward {direction}°, ψ {psi}: error {error} m/s");
            }
        }
    }

    /// With sway at zero relative velocity, the sway direction still converges (lift term
    /// Y_uv u_r v_r), the surge direction more slowly; the rate limit (0.05 m/s per s) lets
    /// 2 m/s be reached no sooner than after 40 s.
    #[test]
    fn converges_within_seconds_in_straight_flight() {
        let current = ConstantCurrent { speed: 2.0, direction: 1.0 };
        let truth = current.velocity(&Vector3::zeros(), 0.0);
        let plant = plant_in(&current, 0.3, 2.2, 0.0);
        let all = estimates(&plant, &current, 1200);
        let error = |k: usize| (all[k] - truth).norm();
        println!("error after 40 s {:.3}, 50 s {:.4}, 60 s {:.5} m/s", error(799), error(999), error(1199));
        assert!(error(999) < 0.05, "after 50 s: {}", error(999));
        assert!(error(1199) < 0.01, "after 60 s: {}", error(1199));
        let step = CurrentEstimation::default().max_rate * 0.05;
        for k in 1..1200 {
            assert!((all[k] - all[k - 1]).norm() <= step + 1e-12, "cycle {k}: faster than the rate limit");
        }
    }

    /// d̂ ≈ 0 (still water, or the observer-less controller's d̂ = 0), with the vehicle at rest
    /// (every sensitivity zero) and moving: the estimate stays near zero and moves smoothly.
    #[test]
    fn stays_bounded_and_continuous_when_the_disturbance_vanishes() {
        let still = ConstantCurrent { speed: 0.0, direction: 0.0 };
        let moving = plant_in(&still, 0.7, 1.5, 0.05);
        let at_rest = State { eta: moving.state().eta, nu: Vector6::zeros() };
        let mut est = CurrentEstimator::new(nominal(), CurrentEstimation::default(), 0.05);
        let mut last = est.estimate();
        for k in 0..2000 {
            let noise = Vector6::from_fn(|i, _| 1e-3 * (((k * 7 + i * 3) % 5) as f64 - 2.0));
            let (x, act) = if (k / 100) % 2 == 0 { (&at_rest, Actuators::default()) } else { (moving.state(), moving.actuators()) };
            let v = est.update(x, &act, &noise);
            assert!(v.norm() < 0.05, "cycle {k}: {v:?}");
            assert!((v - last).norm() < 0.01, "jump of {} m/s at cycle {k}", (v - last).norm());
            last = v;
        }
        // Exactly zero d̂ from still water stays exactly at still water.
        let mut fresh = CurrentEstimator::new(nominal(), CurrentEstimation::default(), 0.05);
        assert_eq!(fresh.update(&at_rest, &Actuators::default(), &Vector6::zeros()), Vector3::zeros());
        assert_eq!(fresh.update(moving.state(), &moving.actuators(), &Vector6::zeros()), Vector3::zeros());
    }

    #[test]
    fn non_finite_input_keeps_the_estimate() {
        let mut est = CurrentEstimator::new(nominal(), CurrentEstimation::default(), 0.05);
        let x = State::default();
        let mut d = Vector6::zeros();
        d[1] = f64::NAN;
        assert_eq!(est.update(&x, &Actuators::default(), &d), Vector3::zeros());
    }
}
