//! The environment-adaptive weights of Eqs. (13)–(14).
//!
//! Two choices the paper leaves open, made here:
//! - (a) The weights take d̂ in the body frame: d̂ from the observer is an earth-frame
//!   acceleration (Eq. 8), so its translational part is rotated by R(Θ)ᵀ (the angular part is
//!   kept as it is). Q_v,11 weighs the surge velocity error, so it follows the disturbance along
//!   the vehicle's axis, which is what the paper's "strong counter-current ⇒ lower Q_v,11"
//!   argument needs whatever the heading.
//! - (b) R has one entry per actuator [thrust, δ_s, δ_r] (it acts on Δu normalised by each
//!   actuator's range, see `plan`). Entry k uses d̂ of the DOF the actuator mainly drives:
//!   DOF 1 (surge) for the thrust, DOF 5 (pitch) for δ_s, DOF 6 (yaw) for δ_r.

use eddy_model::kinematics::rotation;
use eddy_model::settings::Key;
use nalgebra::{Vector3, Vector6};

/// The DOF (0-based) whose disturbance sets R's entry for each actuator: surge, pitch, yaw.
pub const R_DOF: [usize; 3] = [0, 4, 5];

/// Parameters of Eqs. (13)–(14), per DOF j for Q_v and per actuator for R (`[mpc.weights]`).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AdaptiveWeights {
    /// q_0,j: velocity weight in still water. Table 2: 50.
    pub q0: [f64; 6],
    /// q_min,j: velocity weight under a strong disturbance. Table 2: 10.
    pub q_min: [f64; 6],
    /// λ_j (s²/m or s²/rad): decay of Q_v with |d̂_j|. Table 2: 0.8.
    pub lambda: [f64; 6],
    /// r_0: Δu weight in still water, per actuator. Table 2: 600.
    pub r0: [f64; 3],
    /// ρ: growth of R under a strong disturbance, per actuator. Table 2: 400.
    pub rho: [f64; 3],
    /// γ (s²/m or s²/rad): rate of R's growth with |d̂|, per actuator. Table 2: 0.8.
    pub gamma: [f64; 3],
}

impl Default for AdaptiveWeights {
    /// Table 2: q0 = 50, q_min = 10, r0 = 600, ρ = 400, λ = γ = 0.8 for every DOF.
    fn default() -> Self {
        Self { q0: [50.0; 6], q_min: [10.0; 6], lambda: [0.8; 6], r0: [600.0; 3], rho: [400.0; 3], gamma: [0.8; 3] }
    }
}

impl AdaptiveWeights {
    /// The keys of `[mpc.weights]`, in order (see [`eddy_model::settings`]).
    pub const KEYS: &'static [Key] = &[
        Key::new("q0", "Q_v in still water, per DOF", "finite and >= q_min"),
        Key::new("q_min", "Q_v under a strong disturbance, per DOF", "finite and >= 0"),
        Key::new("lambda", "s²/m or s²/rad, per DOF", "finite and >= 0"),
        Key::new("r0", "R in still water, per actuator", "finite and > 0"),
        Key::new("rho", "growth of R, per actuator", "finite and >= 0"),
        Key::new("gamma", "s²/m or s²/rad, per actuator", "finite and >= 0"),
    ];
}

/// Q_v,jj = q_min,j + (q_0,j − q_min,j) exp(−λ_j |d̂_j|), Eq. (13), with d̂ in the body frame.
pub fn q_v(w: &AdaptiveWeights, d_body: &Vector6<f64>) -> [f64; 6] {
    std::array::from_fn(|j| w.q_min[j] + (w.q0[j] - w.q_min[j]) * (-w.lambda[j] * d_body[j].abs()).exp())
}

/// R_kk = r_0,k + ρ_k (1 − exp(−γ_k |d̂_j(k)|)), Eq. (14), with j(k) = [`R_DOF`]\[k\].
pub fn r_weight(w: &AdaptiveWeights, d_body: &Vector6<f64>) -> [f64; 3] {
    std::array::from_fn(|k| w.r0[k] + w.rho[k] * (1.0 - (-w.gamma[k] * d_body[R_DOF[k]].abs()).exp()))
}

/// d̂ with its translational part rotated into the body frame, R(Θ)ᵀ d̂_lin (choice (a)).
pub fn body_disturbance(eta: &Vector6<f64>, d_hat: &Vector6<f64>) -> Vector6<f64> {
    let lin = rotation(eta[3], eta[4], eta[5]).transpose() * Vector3::new(d_hat[0], d_hat[1], d_hat[2]);
    Vector6::new(lin[0], lin[1], lin[2], d_hat[3], d_hat[4], d_hat[5])
}
