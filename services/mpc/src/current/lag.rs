//! The observer's lag: how its d̂ follows the true d, as a filter run on the model's side.
//!
//! With the nominal model evaluated at the measured velocity, the error dynamics of the linear
//! ESO are exactly linear (Eq. 10), and d̂ follows d through H(s) = β3 / (s³ + β1 s² + β2 s + β3)
//! (unit gain at s = 0; a group delay β2 / β3 = 2 s for Table 2's gains), then through the
//! observer's first-order low-pass. Filtering the model's side through the same H puts both
//! sides of the fit at the same instant: without it the fit compares a d̂ of two seconds ago with
//! the model now, and every turn of the vehicle (which turns d with it) reads as a change of the
//! current.
//!
//! The FTESO's error dynamics are those of Eq. (10) with fal(e1, α_i, δ) in place of e1: linear
//! only inside Han's zone |e1| ≤ δ. Beyond it fal's secant gain is smaller, so d̂ lags d by more
//! than the zone's H says, and the fit would read the extra lag of every swing of the vehicle as
//! a change of the current: the FTESO-MPC weave (`docs/fteso-weave.md`). So for the FTESO
//! ([`ObserverResponse::fal`]) the model's side runs through a replica of the observer's own
//! nonlinear error dynamics, and the sensitivity of the replica's d̂ to the current through
//! their tangent (fal's slope at the replica's error): the same map d ↦ d̂ on both sides of the
//! fit, whatever the amplitude.

use nalgebra::{Matrix3, Matrix4, Vector2, Vector3};

/// How d̂ follows the true d, per channel: β3 / (s³ + β1 s² + β2 s + β3) for a linear ESO, the
/// FTESO's error dynamics with `fal` otherwise, then 1 / (τ s + 1).
#[derive(Clone, Debug, PartialEq)]
pub struct ObserverResponse {
    /// (β1, β2, β3): the observer's gains (β of Eq. 9 itself when `fal` is set).
    pub gains: [f64; 3],
    /// τ (s) of the observer's low-pass on d̂, if any.
    pub lowpass: Option<f64>,
    /// The FTESO's feedback fal(e1, α_i, δ) of Eq. (9): the model's side then runs through a
    /// replica of its nonlinear error dynamics. `None`: the linear H above.
    pub fal: Option<FalFeedback>,
}

/// The FTESO's error feedback g_i(e1) = fal(e1, α_i, δ), and how the observer integrates it.
#[derive(Clone, Debug, PartialEq)]
pub struct FalFeedback {
    /// α1, α2, α3.
    pub alpha: [f64; 3],
    /// Han's linear zone δ (> 0: fal's slope is finite everywhere, as the tangent needs).
    pub delta: f64,
    /// The observer's forward-Euler sub-steps per period.
    pub substeps: u32,
}

impl FalFeedback {
    /// fal(e, α_i, δ) (as `eddy_observer::fal::fal`) and its slope.
    fn eval(&self, i: usize, e: f64) -> (f64, f64) {
        let (a, d) = (self.alpha[i], self.delta);
        if e.abs() < d {
            let slope = d.powf(a - 1.0);
            (e * slope, slope)
        } else {
            let m = e.abs().powf(a);
            (m.copysign(e), a * m / e.abs())
        }
    }
}

impl ObserverResponse {
    /// True if s³ + β1 s² + β2 s + β3 is Hurwitz and τ, if set, is positive.
    pub(crate) fn is_valid(&self) -> bool {
        let [b1, b2, b3] = self.gains;
        let finite = self.gains.iter().all(|g| g.is_finite() && *g > 0.0);
        let fal_ok = self.fal.as_ref().is_none_or(|f| {
            f.alpha.iter().all(|a| a.is_finite() && *a > 0.0 && *a <= 1.0)
                && f.delta.is_finite()
                && f.delta > 0.0
                && f.substeps >= 1
        });
        finite && b1 * b2 > b3 && fal_ok && self.lowpass.is_none_or(|t| t.is_finite() && t > 0.0)
    }
}

/// Signals filtered together: 9 scalars (a 3 × 3 matrix, column-major).
pub(crate) const SIGNALS: usize = 9;

/// H discretised for the update period (zero-order hold on the input), with its states.
#[derive(Clone, Debug)]
pub(crate) struct Lag {
    phi: Matrix3<f64>,
    gamma: Vector3<f64>,
    beta3: f64,
    /// exp(−period / τ) of the low-pass; `None` without one.
    keep: Option<f64>,
    states: [Vector3<f64>; SIGNALS],
    outputs: [f64; SIGNALS],
    /// For the FTESO: the replica of its error dynamics instead of (phi, gamma).
    replica: Option<Replica>,
}

/// The FTESO's error dynamics per translational channel, driven by the model's d(V̂):
/// (ε1, ε2, z3) with ε1' = ε2 − β1 g1(ε1), ε2' = z3 − d − β2 g2(ε1), z3' = −β3 g3(ε1) (Eq. 9
/// minus Eq. 8 at the measured velocity), and their tangents with respect to the two current
/// components. Integrated as the observer does (forward Euler, its sub-steps, input held).
#[derive(Clone, Debug)]
struct Replica {
    fal: FalFeedback,
    gains: [f64; 3],
    h: f64,
    /// Per channel: (ε1, ε2, z3).
    state: [Vector3<f64>; 3],
    /// Per channel and current component: ∂(ε1, ε2, z3)/∂V_j.
    tangent: [[Vector3<f64>; 2]; 3],
    /// The current the state belongs to (the estimate it was last stepped at).
    at: Vector2<f64>,
}

impl Replica {
    /// One period with the model's disturbance `d` and its Jacobian `jac` (rows: channels,
    /// columns: V_N, V_E); returns per channel (z3, ∂z3/∂V_N, ∂z3/∂V_E).
    fn step(&mut self, d: &Vector3<f64>, jac: &Matrix3<f64>) -> Matrix3<f64> {
        let [b1, b2, b3] = self.gains;
        let mut out = Matrix3::zeros();
        for ch in 0..3 {
            let (mut x, mut t) = (self.state[ch], self.tangent[ch]);
            for _ in 0..self.fal.substeps {
                let [(g1, s1), (g2, s2), (g3, s3)] = [0, 1, 2].map(|i| self.fal.eval(i, x[0]));
                let rate = Vector3::new(x[1] - b1 * g1, x[2] - d[ch] - b2 * g2, -b3 * g3);
                for (j, tj) in t.iter_mut().enumerate() {
                    let r =
                        Vector3::new(tj[1] - b1 * s1 * tj[0], tj[2] - jac[(ch, j)] - b2 * s2 * tj[0], -b3 * s3 * tj[0]);
                    *tj += r * self.h;
                }
                x += rate * self.h;
            }
            (self.state[ch], self.tangent[ch]) = (x, t);
            out[(ch, 0)] = x[2];
            out[(ch, 1)] = t[0][2];
            out[(ch, 2)] = t[1][2];
        }
        out
    }
}

impl Lag {
    /// H for `response` at the update `period`, at rest (the observer starts with d̂ = 0).
    pub(crate) fn new(response: &ObserverResponse, period: f64) -> Self {
        let [b1, b2, b3] = response.gains;
        // Controllable canonical form of H with its input column, [[A, B], [0, 0]] · period.
        #[rustfmt::skip]
        let augmented = Matrix4::new(
            0.0, 1.0, 0.0, 0.0,
            0.0, 0.0, 1.0, 0.0,
            -b3, -b2, -b1, 1.0,
            0.0, 0.0, 0.0, 0.0,
        ) * period;
        let e = augmented.exp();
        Self {
            phi: e.fixed_view::<3, 3>(0, 0).into_owned(),
            gamma: e.fixed_view::<3, 1>(0, 3).into_owned(),
            beta3: b3,
            keep: response.lowpass.map(|tau| (-period / tau).exp()),
            states: [Vector3::zeros(); SIGNALS],
            outputs: [0.0; SIGNALS],
            replica: response.fal.as_ref().map(|fal| Replica {
                fal: fal.clone(),
                gains: response.gains,
                h: period / f64::from(fal.substeps),
                state: [Vector3::zeros(); 3],
                tangent: [[Vector3::zeros(); 2]; 3],
                at: Vector2::zeros(),
            }),
        }
    }

    /// Advances the filter by one period with input `signals`, the model's linearisation
    /// d_model(V) ≈ c + J V around the estimate `at` as columns [c, J], and returns the
    /// filtered signals in the same form: the observer's d̂ of the model ≈ c' + J' V.
    pub(crate) fn step(&mut self, signals: &Matrix3<f64>, at: &Vector2<f64>) -> Matrix3<f64> {
        let raw = match self.replica.as_mut() {
            None => {
                let mut raw = Matrix3::zeros();
                for (i, &u) in signals.iter().enumerate() {
                    self.states[i] = self.phi * self.states[i] + self.gamma * u;
                    raw[i] = self.beta3 * self.states[i][0];
                }
                raw
            }
            Some(replica) => {
                // The replica stands for "the current was `at` all along" (as H[c] + H[J] V
                // does): move its state, and the low-passed d̂, along the tangent to the new
                // estimate before the step.
                let dv = at - replica.at;
                replica.at = *at;
                for ch in 0..3 {
                    let [t0, t1] = replica.tangent[ch];
                    replica.state[ch] += t0 * dv[0] + t1 * dv[1];
                    self.outputs[ch] += self.outputs[3 + ch] * dv[0] + self.outputs[6 + ch] * dv[1];
                }
                let jac = Matrix3::from_columns(&[
                    signals.column(1).into_owned(),
                    signals.column(2).into_owned(),
                    Vector3::zeros(),
                ]);
                let d = signals.column(0) + signals.column(1) * at[0] + signals.column(2) * at[1];
                replica.step(&d, &jac)
            }
        };
        for (i, &eso) in raw.iter().enumerate() {
            self.outputs[i] = self.keep.map_or(eso, |k| k * self.outputs[i] + (1.0 - k) * eso);
        }
        let out = Matrix3::from_column_slice(&self.outputs);
        match self.replica {
            None => out,
            // d̂(V) ≈ z3 + S (V − V̂): back to the form [c', J'] with c' = z3 − S V̂.
            Some(_) => {
                let c = out.column(0) - out.column(1) * at[0] - out.column(2) * at[1];
                Matrix3::from_columns(&[c, out.column(1).into_owned(), out.column(2).into_owned()])
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TABLE_2: ObserverResponse = ObserverResponse { gains: [4.5, 6.75, 3.375], lowpass: Some(0.2), fal: None };

    #[test]
    fn unit_gain_and_the_linear_esos_delay() {
        let mut lag = Lag::new(&TABLE_2, 0.05);
        // A ramp comes out delayed, once the transient has passed, by β2 / β3 = 2 s (the ESO),
        // plus T_s e/(1 − e) = 0.176 s (the observer's discrete low-pass, e = exp(−T_s/τ)),
        // less T_s / 2 (the zero-order hold of the input).
        let mut out = Matrix3::zeros();
        for k in 0..2000 {
            out = lag.step(&Matrix3::repeat(0.05 * k as f64), &Vector2::zeros());
        }
        let delay = (0.05 * 1999.0 - out[0]) / 1.0;
        let expected = 2.0 + 0.05 * (-0.25f64).exp() / (1.0 - (-0.25f64).exp()) - 0.025;
        assert!((delay - expected).abs() < 1e-3, "delay {delay} s, expected {expected} s");
        // A constant passes with unit gain.
        for _ in 0..2000 {
            out = lag.step(&Matrix3::repeat(3.0), &Vector2::zeros());
        }
        assert!((out[4] - 3.0).abs() < 1e-9, "{}", out[4]);
    }

    /// With α = 1 (fal the identity) the replica is the linear ESO: it matches H (up to the
    /// observer's Euler against H's exact discretisation), at any linearisation point.
    #[test]
    fn the_replica_with_unit_exponents_is_the_linear_lag() {
        let fal = FalFeedback { alpha: [1.0; 3], delta: 0.2, substeps: 10 };
        let mut lin = Lag::new(&TABLE_2, 0.05);
        let mut rep = Lag::new(&ObserverResponse { fal: Some(fal), ..TABLE_2 }, 0.05);
        let at = Vector2::new(0.7, -0.3);
        let mut worst: f64 = 0.0;
        for k in 0..400 {
            let t = 0.05 * k as f64;
            let signals =
                Matrix3::from_fn(|r, c| (1.0 + r as f64 + 2.0 * c as f64) * (0.3 * t + 0.5 * (0.9 * t).sin()));
            let (a, b) = (lin.step(&signals, &at), rep.step(&signals, &at));
            // Compare the predicted d̂ at V = at and the Jacobians.
            let pa = a.column(0) + a.column(1) * at[0] + a.column(2) * at[1];
            let pb = b.column(0) + b.column(1) * at[0] + b.column(2) * at[1];
            worst = worst.max((pa - pb).amax()).max((a.fixed_columns::<2>(1) - b.fixed_columns::<2>(1)).amax());
        }
        assert!(worst < 0.05, "replica against H: {worst}");
    }
}
