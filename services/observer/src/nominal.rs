//! The nominal model of Eqs. (4)–(6): the REMUS 100 of the plant crate with nominal parameters
//! and still water. Everything the true vehicle does beyond it is the lumped disturbance d of
//! Eq. (7) that the observers estimate.

use eddy_model::kinematics::nu_from_eta_dot;
use eddy_model::{Actuators, Remus100, Remus100Params, State};
use nalgebra::{Vector3, Vector6};

/// The observer's model of the vehicle: f(x1, x2) and B(x1) of Eqs. (5)–(6), no current.
#[derive(Clone, Debug)]
pub struct NominalModel {
    model: Remus100,
}

impl NominalModel {
    pub fn new(params: Remus100Params) -> Self {
        Self { model: Remus100::new(params) }
    }

    /// The underlying vehicle model (e.g. for `Plant::disturbance`).
    pub fn model(&self) -> &Remus100 {
        &self.model
    }

    /// f(x1, x2) + B(x1) u_c (Eqs. 5–6): the earth-frame acceleration the nominal model predicts
    /// at pose `x1`, earth-frame velocity `x2` and the actuator values `act`.
    ///
    /// Computed as J̇ν + J ν̇_nom(η, ν, act) with ν = J⁻¹(x1) x2. (Eq. 4 prints the first term as
    /// J J⁻¹ x2; it is J̇ J⁻¹ x2 = J̇ν, the rotating-frame part of η̈ = d/dt (J ν).) The actuator
    /// forces τ enter through ν̇_nom, so B(x1) u_c = J M⁻¹ τ is included.
    pub fn acceleration(&self, x1: &Vector6<f64>, x2: &Vector6<f64>, act: &Actuators) -> Vector6<f64> {
        let state = State { eta: *x1, nu: nu_from_eta_dot(x1, x2) };
        self.model.eta_ddot(&state, act, &Vector3::zeros())
    }
}

impl Default for NominalModel {
    /// The plant specification's parameters (`Remus100Params::default()`).
    fn default() -> Self {
        Self::new(Remus100Params::default())
    }
}
