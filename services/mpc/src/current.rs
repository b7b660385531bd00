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
//! c = d_model(V̂) − J V̂ and J = ∂d_model/∂V (forward differences), and filters c and J through
//! the observer's response H (the filter's memory carries the earlier linearisations). For the
//! FTESO, whose d̂ follows d through fal's amplitude-dependent gains, H is a replica of its
//! nonlinear error dynamics with their tangent ([`lag`]).
//!
//! The estimate is a Kalman filter of the current and its rate of change along the track,
//! [V; V̇]: a vehicle crossing a smooth field (the vortex) sees its current change at a rate
//! that holds for tens of seconds, which a filter of V alone follows only with a lag. Both drift
//! as random walks (`drift`, `rate_drift`; V ← V + V̇ T_s), from a prior of still water
//! ± `initial_sigma` and no change ± `initial_rate_sigma`, and V is seen through
//! H[c] + H[J] V = d̂ + e, e the observer's error (`d_noise` per channel). In information form
//! each update is the regularised Gauss-Newton step
//!
//! min |H[c] + H[J] V − d̂|² / σ_d² + (s − s⁻)ᵀ P⁻¹ (s − s⁻),   s = [V; V̇],
//!
//! s⁻ and P the prediction and its covariance, and P ← (Hᵀ H / σ_d² + P⁻¹)⁻¹ after it
//! (H = [H[J], 0]). The prior term is needed: along the vehicle's axis the current shows only
//! through the weak surge drag (2·|X_u|u|| u_r / m ≈ 0.2 m/s² per m/s at 2 m/s), and at rest every
//! sensitivity vanishes (all damping is quadratic), so without it the estimate would follow the
//! observer's noise along the weak direction, or be undefined. A direction that is seen converges
//! as fast as the information it gets allows: within seconds at the start, when P is the prior's,
//! and then with a gain that settles where the drift's growth of P balances the information; a
//! direction that is not seen (at rest, J = 0) goes on at its rate, and its P grows back toward
//! the prior, never beyond it.
//!
//! The estimators tried and their measured effect: `docs/departures.md`, section 2.
//!
//! Pure and allocation-free: 4 × 4 solves per update.

mod lag;

use eddy_model::{Actuators, Remus100, State};
use nalgebra::{Matrix2, Matrix3, Matrix3x2, Matrix3x4, Matrix4, SymmetricEigen, Vector2, Vector3, Vector4, Vector6};

use eddy_model::settings::Key;
use lag::Lag;

use crate::config::{non_negative, positive, Checker, MpcConfigError};
pub use lag::{FalFeedback, ObserverResponse};

/// Forward-difference step of the Jacobian (m/s).
const FD_STEP: f64 = 1e-4;
/// QR sweeps the covariance's eigen-decomposition may take (nalgebra's default has no bound).
const EIGEN_MAX_SWEEPS: usize = 200;

/// Settings of the current estimator (a scenario's `[estimator]` table; keys and ranges in
/// [`CurrentEstimation::KEYS`]).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CurrentEstimation {
    /// σ_0 (m/s): the prior's standard deviation of each horizontal component around still water.
    /// Default 1: ocean currents are mostly below 2 m/s.
    pub initial_sigma: f64,
    /// σ_V̇0 (m/s²): the prior's standard deviation of each component of the current's rate of
    /// change along the track, around zero. Default 0.05: the vortex's current changes by less
    /// than 0.05 m/s per s along the path.
    pub initial_rate_sigma: f64,
    /// σ_d (m/s²): standard deviation of the observer's error on each translational channel of d̂,
    /// after its lag. Default 3: the observers' error on a steady leg in a 2 m/s current
    /// (`docs/departures.md`, section 2).
    pub d_noise: f64,
    /// q_V (m/s per √s): the current's own random walk. Default 0.01.
    pub drift: f64,
    /// q_V̇ (m/s² per √s): the random walk of its rate of change. Default 0.002.
    pub rate_drift: f64,
    /// Largest speed (m/s) the estimate may take. Default 5 (the scenarios' limit).
    pub max_speed: f64,
    /// How the observer's d̂ follows the true d; `None`: without lag (an exact d̂). Not a
    /// setting: the mission derives it from the observer that feeds d̂ (its small-error gains
    /// and its low-pass).
    #[serde(skip)]
    pub response: Option<ObserverResponse>,
}

impl CurrentEstimation {
    /// The keys of `[estimator]`, in order (see [`eddy_model::settings`]).
    pub const KEYS: &'static [Key] = &[
        Key::new("initial_sigma", "m/s, prior σ of each component", "finite and > 0"),
        Key::new("initial_rate_sigma", "m/s², prior σ of the rate", "finite and > 0"),
        Key::new("d_noise", "m/s², σ of the observer's error", "finite and > 0"),
        Key::new("drift", "m/s per √s", "finite and >= 0"),
        Key::new("rate_drift", "m/s² per √s", "finite and >= 0"),
        Key::new("max_speed", "m/s", "finite and > 0"),
    ];

    /// Checks every field; the error names the first out of range (`estimator.d_noise`).
    pub fn validate(&self) -> Result<(), MpcConfigError> {
        let c = Checker { prefix: "estimator", keys: Self::KEYS };
        c.check("initial_sigma", positive(self.initial_sigma), self.initial_sigma)?;
        c.check("initial_rate_sigma", positive(self.initial_rate_sigma), self.initial_rate_sigma)?;
        c.check("d_noise", positive(self.d_noise), self.d_noise)?;
        c.check("drift", non_negative(self.drift), self.drift)?;
        c.check("rate_drift", non_negative(self.rate_drift), self.rate_drift)?;
        c.check("max_speed", positive(self.max_speed), self.max_speed)?;
        if !self.response.as_ref().is_none_or(ObserverResponse::is_valid) {
            return Err(MpcConfigError {
                key: "estimator.response".into(),
                value: format!("{:?}", self.response),
                range: "None, or positive Hurwitz gains (β1 β2 > β3), τ > 0, and fal with α in (0, 1], δ > 0",
            });
        }
        Ok(())
    }
}

impl Default for CurrentEstimation {
    /// σ_0 = 1 m/s, σ_V̇0 = 0.05 m/s², σ_d = 3 m/s², q_V = 0.01 m/s per √s, q_V̇ = 0.002 m/s² per
    /// √s, 5 m/s, no lag: set `response` to the observer's that feeds d̂.
    fn default() -> Self {
        Self {
            initial_sigma: 1.0,
            initial_rate_sigma: 0.05,
            d_noise: 3.0,
            drift: 0.01,
            rate_drift: 0.002,
            max_speed: 5.0,
            response: None,
        }
    }
}

/// d_model(V) = η̈(x, u, V) − η̈(x, u, 0): the lumped disturbance of Eq. (7) that a current V
/// (earth frame) alone causes, as the nominal model sees it.
pub fn model_disturbance(model: &Remus100, x: &State, act: &Actuators, v_c: &Vector3<f64>) -> Vector6<f64> {
    model.eta_ddot(x, act, v_c) - model.eta_ddot(x, act, &Vector3::zeros())
}

/// The estimator: its settings, the nominal model, the observer's lag, the last estimate and its
/// covariance.
#[derive(Clone, Debug)]
pub struct CurrentEstimator {
    model: Remus100,
    config: CurrentEstimation,
    lag: Option<Lag>,
    /// The transition F over one update period and the process noise Q added with it.
    transition: Matrix4<f64>,
    process: Matrix4<f64>,
    /// √ of the prior's covariance, diagonal.
    prior_sqrt: Vector4<f64>,
    /// [V_N, V_E, V̇_N, V̇_E] (m/s, m/s²).
    state: Vector4<f64>,
    /// P.
    covariance: Matrix4<f64>,
}

impl CurrentEstimator {
    /// An estimator on the nominal model `model`, updated every `period` seconds, starting from
    /// still water with the prior's covariance.
    pub fn new(model: Remus100, config: CurrentEstimation, period: f64) -> Self {
        let lag = config.response.as_ref().map(|r| Lag::new(r, period));
        let (dt, qv, qw) = (period, config.drift.powi(2), config.rate_drift.powi(2));
        let mut transition = Matrix4::identity();
        let mut process = Matrix4::zeros();
        for k in 0..2 {
            transition[(k, k + 2)] = dt;
            process[(k, k)] = qv * dt + qw * dt.powi(3) / 3.0;
            process[(k, k + 2)] = qw * dt.powi(2) / 2.0;
            process[(k + 2, k)] = qw * dt.powi(2) / 2.0;
            process[(k + 2, k + 2)] = qw * dt;
        }
        let (s0, sw) = (config.initial_sigma, config.initial_rate_sigma);
        let prior_sqrt = Vector4::new(s0, s0, sw, sw);
        let covariance = Matrix4::from_diagonal(&prior_sqrt.component_mul(&prior_sqrt));
        Self { model, config, lag, transition, process, prior_sqrt, state: Vector4::zeros(), covariance }
    }

    /// The last estimate, earth frame [V_N, V_E, 0] (m/s).
    pub fn estimate(&self) -> Vector3<f64> {
        self.velocity().push(0.0)
    }

    /// [V_N, V_E] of the state.
    fn velocity(&self) -> Vector2<f64> {
        self.state.fixed_rows::<2>(0).into_owned()
    }

    /// The estimated rate of change of the current along the track, [V̇_N, V̇_E, 0] (m/s²).
    pub fn rate(&self) -> Vector3<f64> {
        Vector3::new(self.state[2], self.state[3], 0.0)
    }

    /// The covariance of [V_N, V_E] ((m/s)²).
    pub fn covariance(&self) -> Matrix2<f64> {
        self.covariance.fixed_view::<2, 2>(0, 0).into_owned()
    }

    /// Standard deviations (m/s) of the estimate's two components [V_N, V_E].
    pub fn sigma(&self) -> Vector2<f64> {
        self.covariance().diagonal().map(f64::sqrt)
    }

    /// Updates the estimate from the state x̂, the actuators standing and d̂ (earth frame) of
    /// this cycle, and returns it. Non-finite inputs leave the estimate unchanged.
    pub fn update(&mut self, x: &State, act: &Actuators, d_hat: &Vector6<f64>) -> Vector3<f64> {
        if !(x.is_finite() && act.is_finite() && d_hat.iter().all(|v| v.is_finite())) {
            return self.estimate();
        }
        let (c, jac) = self.linearise(x, act);
        let signals = Matrix3::from_columns(&[c, jac.column(0).into_owned(), jac.column(1).into_owned()]);
        let estimate = self.velocity();
        let seen = self.lag.as_mut().map_or(signals, |l| l.step(&signals, &estimate));
        let (c, jac) = (seen.column(0).into_owned(), Matrix3x2::from_columns(&[seen.column(1), seen.column(2)]));
        let target = Vector3::new(d_hat[0], d_hat[1], d_hat[2]) - c;
        if let Some((s, p)) = self.kalman_step(&jac, &target) {
            self.state = s;
            let v = clamp_norm(self.velocity(), self.config.max_speed);
            self.state.fixed_rows_mut::<2>(0).copy_from(&v);
            self.covariance = p;
        }
        self.estimate()
    }

    /// The prediction (x ← F x, P ← F P Fᵀ + Q, at most back to the prior) and the measurement
    /// update in information form: the new state and its covariance, `None` if not finite.
    fn kalman_step(&self, jac: &Matrix3x2<f64>, target: &Vector3<f64>) -> Option<(Vector4<f64>, Matrix4<f64>)> {
        let predicted = self.transition * self.state;
        let grown = self.transition * self.covariance * self.transition.transpose() + self.process;
        let info = self.capped_at_prior(&grown).try_inverse()?;
        let noise = self.config.d_noise.powi(2);
        let mut h = Matrix3x4::zeros();
        h.fixed_columns_mut::<2>(0).copy_from(jac);
        let normal = h.transpose() * h / noise + info;
        let rhs = h.transpose() * target / noise + info * predicted;
        let covariance = normal.cholesky()?.inverse();
        let s = covariance * rhs;
        (s.iter().chain(covariance.iter()).all(|c| c.is_finite())).then_some((s, covariance))
    }

    /// P with every eigenvalue of P₀^(-1/2) P P₀^(-1/2) at most 1: never less certain than the
    /// prior; P itself if the decomposition does not converge in a bounded number of sweeps.
    fn capped_at_prior(&self, p: &Matrix4<f64>) -> Matrix4<f64> {
        let scale = Matrix4::from_diagonal(&self.prior_sqrt);
        let inv = Matrix4::from_diagonal(&self.prior_sqrt.map(|s| 1.0 / s));
        let Some(mut normalised) = SymmetricEigen::try_new(inv * p * inv, f64::EPSILON, EIGEN_MAX_SWEEPS) else {
            return *p;
        };
        normalised.eigenvalues.apply(|l| *l = l.min(1.0));
        scale * normalised.recompose() * scale
    }

    /// d_model(V) ≈ c + J V around the estimate: (c, J) on the translational channels.
    fn linearise(&self, x: &State, act: &Actuators) -> (Vector3<f64>, Matrix3x2<f64>) {
        let base = self.model.eta_ddot(x, act, &Vector3::zeros());
        let at = |v: &Vector2<f64>| {
            let a = self.model.eta_ddot(x, act, &Vector3::new(v[0], v[1], 0.0)) - base;
            Vector3::new(a[0], a[1], a[2])
        };
        let estimate = self.velocity();
        let y = at(&estimate);
        let column = |k: usize| (at(&(estimate + Vector2::ith(k, FD_STEP))) - y) / FD_STEP;
        let jac = Matrix3x2::from_columns(&[column(0), column(1)]);
        (y - jac * estimate, jac)
    }
}

/// `v` scaled down to length `max` if it is longer.
fn clamp_norm(v: Vector2<f64>, max: f64) -> Vector2<f64> {
    v * (max / v.norm()).min(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use eddy_model::Remus100Params;
    use eddy_simulator::{ConstantCurrent, CurrentField, Plant, PlantConfig};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};

    fn nominal() -> Remus100 {
        Remus100::new(Remus100Params::default())
    }

    /// A plant heading `psi` at `water` m/s of surge and `sway` m/s of sway through the water,
    /// in `current` (its velocity over ground is the sum), with cruise thrust and small fins.
    fn plant_in(current: &ConstantCurrent, psi: f64, water: f64, sway: f64) -> Plant {
        let mut eta = Vector6::new(0.0, 0.0, 50.0, 0.0, 0.0, psi);
        eta[4] = 0.02;
        let v_c = current.velocity(&Vector3::zeros(), 0.0);
        let nu_c = eddy_model::kinematics::rotation(0.0, 0.02, psi).transpose() * v_c;
        let nu = Vector6::new(water + nu_c[0], sway + nu_c[1], nu_c[2], 0.0, 0.0, 0.01);
        let act = Actuators::new(1.62 * water * water, 0.03, -0.02);
        Plant::new(Remus100Params::default(), PlantConfig::default(), State { eta, nu }).with_actuators(act)
    }

    /// Settings for an exact d̂: σ_d = 0.1 m/s² (a 30th of a real observer's).
    fn exact() -> CurrentEstimation {
        CurrentEstimation { d_noise: 0.1, ..CurrentEstimation::default() }
    }

    /// Runs `cycles` updates on the plant's true d, frozen, with [`exact`] settings; returns
    /// every estimate.
    fn estimates(plant: &Plant, current: &ConstantCurrent, cycles: usize) -> Vec<Vector3<f64>> {
        let mut est = CurrentEstimator::new(nominal(), exact(), 0.05);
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
    /// Y_uv u_r v_r), the surge direction more slowly: the prior's covariance lets the first
    /// seconds move the estimate by metres per second, where the drift alone would allow
    /// centimetres.
    #[test]
    fn converges_within_seconds_in_straight_flight() {
        let current = ConstantCurrent { speed: 2.0, direction: 1.0 };
        let truth = current.velocity(&Vector3::zeros(), 0.0);
        let plant = plant_in(&current, 0.3, 2.2, 0.0);
        let all = estimates(&plant, &current, 1200);
        let error = |k: usize| (all[k] - truth).norm();
        println!(
            "error after 1 s {:.3}, 5 s {:.3}, 20 s {:.4}, 60 s {:.5} m/s",
            error(19),
            error(99),
            error(399),
            error(1199)
        );
        assert!(error(99) < 0.5, "after 5 s: {}", error(99));
        assert!(error(399) < 0.2, "after 20 s: {}", error(399));
        assert!(error(1199) < 0.01, "after 60 s: {}", error(1199));
    }

    /// The covariance: a direction that is seen becomes certain; drifting with the estimated
    /// water (ν_r = 0: every sensitivity vanishes) with a d̂ the estimate explains, nothing is
    /// seen: the estimate goes on at its rate and P grows back toward the prior's, never beyond it.
    #[test]
    fn the_covariance_shrinks_when_seen_and_grows_back_to_the_prior_when_not() {
        let current = ConstantCurrent { speed: 1.0, direction: 2.0 };
        let plant = plant_in(&current, 0.3, 2.0, 0.1);
        let d = plant.disturbance(&nominal(), &current);
        let config = CurrentEstimation { drift: 0.2, ..exact() };
        let mut est = CurrentEstimator::new(nominal(), config.clone(), 0.05);
        assert_eq!(est.sigma(), Vector2::repeat(config.initial_sigma));
        for _ in 0..200 {
            est.update(plant.state(), &plant.actuators(), &d);
        }
        let (seen, held, rate) = (est.sigma(), est.estimate(), est.rate());
        assert!(seen.max() < 0.3 * config.initial_sigma, "σ after 10 s seen: {seen:?}");
        let eta = plant.state().eta;
        let drifting = |v: &Vector3<f64>| {
            let nu_c = eddy_model::kinematics::rotation(eta[3], eta[4], eta[5]).transpose() * v;
            State { eta, nu: Vector6::new(nu_c[0], nu_c[1], nu_c[2], 0.0, 0.0, 0.0) }
        };
        for k in 0..1200 {
            let x = drifting(&est.estimate());
            let explained = model_disturbance(&nominal(), &x, &Actuators::default(), &est.estimate());
            let v = est.update(&x, &Actuators::default(), &explained);
            let extrapolated = held + rate * 0.05 * (k + 1) as f64;
            assert!((v - extrapolated).norm() < 1e-3, "cycle {k}, drifting: {v:?}, extrapolated {extrapolated:?}");
            assert!(
                est.sigma().max() <= config.initial_sigma * (1.0 + 1e-12),
                "cycle {k}: σ {:?} beyond the prior",
                est.sigma()
            );
        }
        assert!(est.sigma().min() > 0.9 * config.initial_sigma, "σ after 60 s unseen: {:?}", est.sigma());
    }

    /// d̂ with white noise of the configured σ_d: the covariance the filter reports is that of
    /// its error. The normalised squared error eᵀ P⁻¹ e of the two components averages 2 for a
    /// consistent filter; its errors are correlated over tens of seconds, so the average over
    /// 240 s is checked loosely.
    #[test]
    fn the_reported_covariance_is_that_of_the_error_under_noise() {
        let current = ConstantCurrent { speed: 1.5, direction: -0.7 };
        let truth = current.velocity(&Vector3::zeros(), 0.0);
        let plant = plant_in(&current, 2.0, 2.2, 0.15);
        let d = plant.disturbance(&nominal(), &current);
        let config = CurrentEstimation::default();
        let mut est = CurrentEstimator::new(nominal(), config.clone(), 0.05);
        let (mut rng, noise) = (ChaCha8Rng::seed_from_u64(7), Normal::new(0.0, config.d_noise).unwrap());
        let (mut sum, mut n) = (0.0, 0);
        for k in 0..6000 {
            let noisy = d + Vector6::from_fn(|_, _| noise.sample(&mut rng));
            let e = (est.update(plant.state(), &plant.actuators(), &noisy) - truth).xy();
            if k >= 1200 {
                sum += (e.transpose() * est.covariance().try_inverse().unwrap() * e)[0];
                n += 1;
            }
        }
        let nees = sum / n as f64;
        println!("mean eᵀ P⁻¹ e over the last 240 s: {nees:.2} (2 if consistent)");
        assert!((0.5..5.0).contains(&nees), "mean normalised squared error {nees:.2}");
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
            let (x, act) = if (k / 100) % 2 == 0 {
                (&at_rest, Actuators::default())
            } else {
                (moving.state(), moving.actuators())
            };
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
