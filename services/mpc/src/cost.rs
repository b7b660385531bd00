//! The cost of Eq. (12) with the soft constraints of Table 2.
//!
//! Tracking error per prediction step i (12 components): [e_along, e_cross, e_z, e_φ, e_θ, e_ψ,
//! ν_r − ν_ref], the horizontal position error rotated into the path axes of the reference point,
//! the attitude errors wrapped to (−π, π] and ν_r the velocity through the water the prediction
//! assumes.

use eddy_model::kinematics::{rotation, wrap_angle, Attitude};
use eddy_model::State;
use nalgebra::Vector3;

use crate::config::SoftLimits;
use crate::prediction::{StateSensitivity, Trajectory};
use crate::RefPoint;

/// Components of the tracking error per prediction step.
pub(crate) const N_ERR: usize = 12;

/// The attitude components of the tracking error (φ, θ, ψ), wrapped to (−π, π]: the plant's
/// angles are continuous, so a vehicle that has rolled over once has φ ≈ −2π.
pub(crate) const ANGLES: std::ops::Range<usize> = 3..6;

/// The tracking-error component each soft constraint limits: cross-track, φ, θ, ψ − ψ_ref.
pub(crate) const SOFT_COMPONENT: [usize; 4] = [1, 3, 4, 5];

/// The diagonal weights of one cycle: [Q_η, Q_v(d̂)] on the tracking error, R(d̂) on z.
pub(crate) struct Weights {
    pub(crate) tracking: [f64; N_ERR],
    pub(crate) effort: [f64; 3],
}

/// What a trajectory's errors are measured from, besides the reference.
pub(crate) struct Origin {
    /// The position the trajectory's positions are relative to (the vehicle's now).
    pub(crate) position: Vector3<f64>,
    /// The current the prediction runs in (earth frame): the velocity error is that of the
    /// velocity through the water, ν − [R(Θ)ᵀ V_c; 0] (ν itself for the lumped prediction).
    pub(crate) current: Vector3<f64>,
}

/// Tracking errors of the steps after `from` into `out` (row i: the state after step i + 1
/// against `reference[i]`).
pub(crate) fn tracking_errors(
    traj: &Trajectory,
    origin: &Origin,
    reference: &[RefPoint],
    from: usize,
    out: &mut [f64],
) {
    for (i, r) in reference.iter().enumerate().skip(from) {
        let x = &traj.states[i + 1];
        let e = &mut out[N_ERR * i..N_ERR * (i + 1)];
        let dx = x.eta[0] - (r.eta_ref[0] - origin.position[0]);
        let dy = x.eta[1] - (r.eta_ref[1] - origin.position[1]);
        let (s, c) = r.path_angle.sin_cos();
        e[0] = c * dx + s * dy;
        e[1] = -s * dx + c * dy;
        e[2] = x.eta[2] - (r.eta_ref[2] - origin.position[2]);
        for k in ANGLES {
            e[k] = wrap_angle(x.eta[k] - r.eta_ref[k]);
        }
        let w = rotation(x.eta[3], x.eta[4], x.eta[5]).transpose() * origin.current;
        let water = [w[0], w[1], w[2], 0.0, 0.0, 0.0];
        for k in 0..6 {
            e[6 + k] = x.nu[k] - water[k] - r.nu_ref[k];
        }
    }
}

/// Row block `i` of ∂err/∂z (column-major, `rows` per column) from ∂x/∂z of the state `x` after
/// step i + 1: the derivatives of [`tracking_errors`]'s components (the wrap has slope 1, the
/// velocity through the water turns with the attitude). Columns from `n` on are zero.
pub(crate) fn tracking_error_jacobian(
    x: &State,
    origin: &Origin,
    r: &RefPoint,
    sens: &StateSensitivity,
    n: usize,
    i: usize,
    jac: &mut [f64],
) {
    let rows = jac.len() / sens.len();
    let (s, c) = r.path_angle.sin_cos();
    let turn = Attitude::of(&x.eta).body_vector_jacobian(&origin.current);
    for (k, col) in jac.chunks_exact_mut(rows).enumerate() {
        let g = &mut col[N_ERR * i..N_ERR * (i + 1)];
        if k >= n {
            g.fill(0.0);
            continue;
        }
        let d = &sens[k];
        g[0] = c * d[0] + s * d[1];
        g[1] = -s * d[0] + c * d[1];
        g[2..6].copy_from_slice(&[d[2], d[3], d[4], d[5]]);
        let water = turn * d.fixed_rows::<3>(3);
        for a in 0..3 {
            g[6 + a] = d[6 + a] - water[a];
            g[9 + a] = d[9 + a];
        }
    }
}

/// The steps with the largest and the smallest value of error component `c`.
pub(crate) fn extremes(err: &[f64], c: usize) -> (usize, usize) {
    let values = err.chunks_exact(N_ERR).map(|e| e[c]);
    let (mut hi, mut lo) = ((0, f64::NEG_INFINITY), (0, f64::INFINITY));
    for (i, v) in values.enumerate() {
        if v > hi.1 {
            hi = (i, v);
        }
        if v < lo.1 {
            lo = (i, v);
        }
    }
    (hi.0, lo.0)
}

/// J of Eq. (12) plus the slack penalties: Σ_i ‖e_i‖²_W + Σ_j ‖z_j‖²_R + Σ_t (l1 s_t + l2 s_t²),
/// s_t the largest violation of soft limit t over the horizon as a fraction of its bound.
pub(crate) fn merit(err: &[f64], z: &[f64], w: &Weights, soft: &SoftLimits) -> f64 {
    let tracking: f64 =
        err.chunks_exact(N_ERR).map(|e| e.iter().zip(&w.tracking).map(|(x, q)| q * x * x).sum::<f64>()).sum();
    let effort: f64 = z.iter().enumerate().map(|(k, x)| w.effort[k % 3] * x * x).sum();
    let penalty: f64 = SOFT_COMPONENT
        .iter()
        .zip(soft.bounds())
        .map(|(&c, bound)| {
            let worst = err.chunks_exact(N_ERR).fold(0f64, |m, e| m.max(e[c].abs()));
            let s = (worst / bound - 1.0).max(0.0);
            soft.slack_l1 * s + soft.slack_l2 * s * s
        })
        .sum();
    tracking + effort + penalty
}
