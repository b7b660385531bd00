//! The observer's lag: how its d̂ follows the true d, as a linear filter run on the model's side.
//!
//! With the nominal model evaluated at the measured velocity, the error dynamics of the linear
//! ESO are exactly linear (Eq. 10), and d̂ follows d through H(s) = β3 / (s³ + β1 s² + β2 s + β3)
//! (unit gain at s = 0; a group delay β2 / β3 = 2 s for Table 2's gains), then through the
//! observer's first-order low-pass. The FTESO behaves so inside Han's linear zone, with the
//! gains β_i / δ^(1−α_i). Filtering the model's side through the same H puts both sides of the
//! fit at the same instant: without it the fit compares a d̂ of two seconds ago with the model
//! now, and every turn of the vehicle (which turns d with it) reads as a change of the current.

use nalgebra::{Matrix3, Matrix4, Vector3};

/// How d̂ follows the true d, per channel: β3 / (s³ + β1 s² + β2 s + β3), then 1 / (τ s + 1).
#[derive(Clone, Debug, PartialEq)]
pub struct ObserverResponse {
    /// (β1, β2, β3): the observer's gains (its linear-zone gains for the FTESO).
    pub gains: [f64; 3],
    /// τ (s) of the observer's low-pass on d̂, if any.
    pub lowpass: Option<f64>,
}

impl ObserverResponse {
    /// True if s³ + β1 s² + β2 s + β3 is Hurwitz and τ, if set, is positive.
    pub(crate) fn is_valid(&self) -> bool {
        let [b1, b2, b3] = self.gains;
        let finite = self.gains.iter().all(|g| g.is_finite() && *g > 0.0);
        finite && b1 * b2 > b3 && self.lowpass.is_none_or(|t| t.is_finite() && t > 0.0)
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
        }
    }

    /// Advances the filter by one period with input `signals` and returns the filtered signals.
    pub(crate) fn step(&mut self, signals: &Matrix3<f64>) -> Matrix3<f64> {
        for (i, &u) in signals.iter().enumerate() {
            self.states[i] = self.phi * self.states[i] + self.gamma * u;
            let eso = self.beta3 * self.states[i][0];
            self.outputs[i] = self.keep.map_or(eso, |k| k * self.outputs[i] + (1.0 - k) * eso);
        }
        Matrix3::from_column_slice(&self.outputs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TABLE_2: ObserverResponse = ObserverResponse { gains: [4.5, 6.75, 3.375], lowpass: Some(0.2) };

    #[test]
    fn unit_gain_and_the_linear_esos_delay() {
        let mut lag = Lag::new(&TABLE_2, 0.05);
        // A ramp comes out delayed, once the transient has passed, by β2 / β3 = 2 s (the ESO),
        // plus T_s e/(1 − e) = 0.176 s (the observer's discrete low-pass, e = exp(−T_s/τ)),
        // less T_s / 2 (the zero-order hold of the input).
        let mut out = Matrix3::zeros();
        for k in 0..2000 {
            out = lag.step(&Matrix3::repeat(0.05 * k as f64));
        }
        let delay = (0.05 * 1999.0 - out[0]) / 1.0;
        let expected = 2.0 + 0.05 * (-0.25f64).exp() / (1.0 - (-0.25f64).exp()) - 0.025;
        assert!((delay - expected).abs() < 1e-3, "delay {delay} s, expected {expected} s");
        // A constant passes with unit gain.
        for _ in 0..2000 {
            out = lag.step(&Matrix3::repeat(3.0));
        }
        assert!((out[4] - 3.0).abs() < 1e-9, "{}", out[4]);
    }
}
