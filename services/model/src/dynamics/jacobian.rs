//! The analytic Jacobian of the plant's derivative ẋ = f(x, u) (Eqs. 1 and 3) with respect to the
//! state and the actuators, for the MPC's linearisation.
//!
//! f does not depend on the position (the current is given at the vehicle), so only the
//! attitude Θ = [φ, θ, ψ] and the velocity ν have columns: `wrt_state` is ∂f/∂[Θ; ν] (12 × 9).

use nalgebra::{Matrix3, SMatrix, Vector3, Vector6};

use super::{body_current, Remus100, State};
use crate::actuators::Actuators;
use crate::kinematics::{body_vector_jacobian, Attitude};

/// ẋ and its derivatives at one state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DerivativeJacobian {
    pub f: State,
    /// ∂f/∂[φ, θ, ψ, u, v, w, p, q, r].
    pub wrt_state: SMatrix<f64, 12, 9>,
    /// ∂f/∂[thrust, δ_s, δ_r].
    pub wrt_actuators: SMatrix<f64, 12, 3>,
}

impl Remus100 {
    /// f(x, u) of [`Remus100::derivative`] and its Jacobians, for the earth-frame current `v_c`
    /// at the vehicle (held fixed).
    pub fn derivative_jacobian(&self, x: &State, act: &Actuators, v_c: &Vector3<f64>) -> DerivativeJacobian {
        let att = Attitude::of(&x.eta);
        let dr = att.rotation_derivatives();
        let mut wrt_state = SMatrix::<f64, 12, 9>::zeros();
        wrt_state.fixed_view_mut::<6, 9>(0, 0).copy_from(&kinematics_jacobian(&att, &dr, &x.nu));
        // ∂ν_c/∂Θ (linear part): the current turning in the body frame.
        let current_turn = body_vector_jacobian(&dr, v_c);
        let (forces_state, forces_act) = self.force_jacobians(&att, &current_turn, &x.nu, act, v_c);
        wrt_state.fixed_view_mut::<6, 9>(6, 0).copy_from(&(self.mass_inv * forces_state));
        let mut wrt_actuators = SMatrix::<f64, 12, 3>::zeros();
        wrt_actuators.fixed_view_mut::<6, 3>(6, 0).copy_from(&(self.mass_inv * forces_act));
        let f = State { eta: att.eta_dot(&x.nu), nu: self.nu_dot_at(&att, x, act, v_c) };
        DerivativeJacobian { f, wrt_state, wrt_actuators }
    }

    /// ∂F/∂[Θ; ν] and ∂F/∂u of the force sum F of Eq. (3) (M ν̇ = F).
    fn force_jacobians(
        &self,
        att: &Attitude,
        current_turn: &Matrix3<f64>,
        nu: &Vector6<f64>,
        act: &Actuators,
        v_c: &Vector3<f64>,
    ) -> (SMatrix<f64, 6, 9>, SMatrix<f64, 6, 3>) {
        let nu_c = body_current(att, v_c);
        let nu_r = nu - nu_c;
        let hydro = self.hydrodynamic_jacobian(&nu_r, act);
        let omega = Vector3::new(nu[3], nu[4], nu[5]);
        let m_a = self.added_mass.fixed_columns::<3>(0);
        // Current reaction M_A [−ω × ν_c; 0]: ∂/∂ω = M_A S(ν_c), ∂/∂Θ = −M_A S(ω) ∂ν_c/∂Θ.
        let c = Vector3::new(nu_c[0], nu_c[1], nu_c[2]);
        let mut wrt_state = SMatrix::<f64, 6, 9>::zeros();
        let wrt_attitude = -hydro.fixed_columns::<3>(0) * current_turn + self.restoring_jacobian(att)
            - m_a * omega.cross_matrix() * current_turn;
        wrt_state.fixed_columns_mut::<3>(0).copy_from(&wrt_attitude);
        let mut wrt_nu = hydro + self.coriolis_jacobian(nu);
        let mut wrt_omega = wrt_nu.fixed_columns_mut::<3>(3);
        wrt_omega += m_a * c.cross_matrix();
        wrt_state.fixed_columns_mut::<6>(3).copy_from(&wrt_nu);
        (wrt_state, self.actuator_jacobian(&nu_r))
    }

    /// ∂F_h/∂ν_r of [`Remus100::hydrodynamic_forces`] (d(x|x|)/dx = 2|x|).
    fn hydrodynamic_jacobian(&self, nu_r: &Vector6<f64>, act: &Actuators) -> SMatrix<f64, 6, 6> {
        let c = &self.params;
        let (u, v, w, p, q, r) = (nu_r[0], nu_r[1], nu_r[2], nu_r[3], nu_r[4], nu_r[5]);
        let (ds, dr) = (act.delta_s, act.delta_r);
        #[rustfmt::skip]
        let j = SMatrix::<f64, 6, 6>::from_row_slice(&[
            2.0 * c.x_uu * u.abs(), c.x_vr * r, c.x_wq * q, 0.0, c.x_wq * w + 2.0 * c.x_qq * q, c.x_vr * v + 2.0 * c.x_rr * r,
            c.y_uv * v + c.y_ur * r + 2.0 * c.y_uudr * u * dr, 2.0 * c.y_vv * v.abs() + c.y_uv * u, c.y_wp * p, c.y_wp * w + c.y_pq * q, c.y_pq * p, 2.0 * c.y_rr * r.abs() + c.y_ur * u,
            c.z_uw * w + c.z_uq * q + 2.0 * c.z_uuds * u * ds, c.z_vp * p, 2.0 * c.z_ww * w.abs() + c.z_uw * u, c.z_vp * v + c.z_rp * r, 2.0 * c.z_qq * q.abs() + c.z_uq * u, c.z_rp * p,
            0.0, 0.0, 0.0, 2.0 * c.k_pp * p.abs(), 0.0, 0.0,
            c.m_uw * w + c.m_uq * q + 2.0 * c.m_uuds * u * ds, c.m_vp * p, 2.0 * c.m_ww * w.abs() + c.m_uw * u, c.m_vp * v + c.m_rp * r, 2.0 * c.m_qq * q.abs() + c.m_uq * u, c.m_rp * p,
            c.n_uv * v + c.n_ur * r + 2.0 * c.n_uudr * u * dr, 2.0 * c.n_vv * v.abs() + c.n_uv * u, c.n_wp * p, c.n_wp * w + c.n_pq * q, c.n_pq * p, 2.0 * c.n_rr * r.abs() + c.n_ur * u,
        ]);
        j
    }

    /// ∂F_h/∂[thrust, δ_s, δ_r].
    fn actuator_jacobian(&self, nu_r: &Vector6<f64>) -> SMatrix<f64, 6, 3> {
        let c = &self.params;
        let uu = nu_r[0] * nu_r[0];
        #[rustfmt::skip]
        let j = SMatrix::<f64, 6, 3>::from_row_slice(&[
            1.0, 0.0, 0.0,
            0.0, 0.0, c.y_uudr * uu,
            0.0, c.z_uuds * uu, 0.0,
            c.k_prop_slope(), 0.0, 0.0,
            0.0, c.m_uuds * uu, 0.0,
            0.0, 0.0, c.n_uudr * uu,
        ]);
        j
    }

    /// ∂(−g)/∂Θ of [`Remus100::restoring_forces`] (no ψ column).
    fn restoring_jacobian(&self, att: &Attitude) -> SMatrix<f64, 6, 3> {
        let c = &self.params;
        let wb = c.weight - c.buoyancy;
        let (sf, cf, st, ct) = (att.sf, att.cf, att.st, att.ct);
        let [xg, yg, zg] = c.r_g;
        let [xb, yb, zb] = c.r_b;
        let (mx, my, mz) =
            (xg * c.weight - xb * c.buoyancy, yg * c.weight - yb * c.buoyancy, zg * c.weight - zb * c.buoyancy);
        #[rustfmt::skip]
        let j = -SMatrix::<f64, 6, 3>::from_row_slice(&[
            0.0, wb * ct, 0.0,
            -wb * ct * cf, wb * st * sf, 0.0,
            wb * ct * sf, wb * st * cf, 0.0,
            my * ct * sf + mz * ct * cf, my * st * cf - mz * st * sf, 0.0,
            -mx * ct * sf, mz * ct - mx * st * cf, 0.0,
            -mx * ct * cf, mx * st * sf - my * ct, 0.0,
        ]);
        j
    }

    /// ∂C/∂ν of [`Remus100::rigid_body_coriolis`].
    fn coriolis_jacobian(&self, nu: &Vector6<f64>) -> SMatrix<f64, 6, 6> {
        let c = &self.params;
        let m = c.mass();
        let mz = m * c.r_g[2];
        let [ixx, iyy, izz] = c.inertia;
        let (u, v, w, p, q, r) = (nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]);
        #[rustfmt::skip]
        let j = SMatrix::<f64, 6, 6>::from_row_slice(&[
            0.0, m * r, -m * q, -mz * r, -m * w, m * v - mz * p,
            -m * r, 0.0, m * p, m * w, -mz * r, -m * u - mz * q,
            m * q, -m * p, 0.0, -m * v + 2.0 * mz * p, m * u + 2.0 * mz * q, 0.0,
            mz * r, 0.0, -mz * p, -mz * w, -(izz - iyy) * r, -(izz - iyy) * q + mz * u,
            0.0, mz * r, -mz * q, -(ixx - izz) * r, -mz * w, -(ixx - izz) * p + mz * v,
            0.0, 0.0, 0.0, -(iyy - ixx) * q, -(iyy - ixx) * p, 0.0,
        ]);
        j
    }
}

/// ∂(J(Θ) ν)/∂[Θ; ν] (6 × 9) of Eq. (1), `dr` being ∂R/∂Θ.
fn kinematics_jacobian(att: &Attitude, dr: &[Matrix3<f64>; 3], nu: &Vector6<f64>) -> SMatrix<f64, 6, 9> {
    let lin = Vector3::new(nu[0], nu[1], nu[2]);
    let ang = Vector3::new(nu[3], nu[4], nu[5]);
    let dt = att.euler_rates_derivatives();
    let mut j = SMatrix::<f64, 6, 9>::zeros();
    for (a, d) in dr.iter().enumerate() {
        j.fixed_view_mut::<3, 1>(0, a).copy_from(&(d * lin));
    }
    for (a, d) in dt.iter().enumerate() {
        j.fixed_view_mut::<3, 1>(3, a).copy_from(&(d * ang));
    }
    j.fixed_view_mut::<3, 3>(0, 3).copy_from(&att.rotation());
    j.fixed_view_mut::<3, 3>(3, 6).copy_from(&att.euler_rates());
    j
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Remus100Params;

    /// The state coordinates of `wrt_state`'s columns: η indices 3..6, then ν.
    fn perturbed(x: &State, col: usize, h: f64) -> State {
        let mut y = *x;
        if col < 3 {
            y.eta[3 + col] += h
        } else {
            y.nu[col - 3] += h
        }
        y
    }

    /// Every column of both Jacobians against central differences of f, in a turning, rolling,
    /// diving state in a 1.5 m/s current.
    #[test]
    fn analytic_jacobians_match_central_differences() {
        let model = Remus100::new(Remus100Params::default());
        let x = State {
            eta: Vector6::new(10.0, -5.0, 40.0, 0.2, -0.3, 1.1),
            nu: Vector6::new(1.6, 0.3, -0.2, 0.1, -0.15, 0.25),
        };
        let act = Actuators::new(30.0, 0.1, -0.2);
        let v_c = Vector3::new(0.8, 1.2, 0.1);
        let jac = model.derivative_jacobian(&x, &act, &v_c);
        let flat = |s: State| SMatrix::<f64, 12, 1>::from_iterator(s.eta.iter().chain(s.nu.iter()).copied());
        let h = 1e-6;
        let scale = jac.wrt_state.abs().max().max(jac.wrt_actuators.abs().max());
        for col in 0..9 {
            let numeric = (flat(model.derivative(&perturbed(&x, col, h), &act, &v_c))
                - flat(model.derivative(&perturbed(&x, col, -h), &act, &v_c)))
                / (2.0 * h);
            let err = (numeric - jac.wrt_state.column(col)).abs().max();
            assert!(err < 1e-6 * scale, "state column {col}: {err} (scale {scale})");
        }
        for col in 0..3 {
            let shift = |h: f64| {
                let mut a = act.to_array();
                a[col] += h;
                Actuators::from_array(a)
            };
            let numeric = (flat(model.derivative(&x, &shift(h), &v_c)) - flat(model.derivative(&x, &shift(-h), &v_c)))
                / (2.0 * h);
            let err = (numeric - jac.wrt_actuators.column(col)).abs().max();
            assert!(err < 1e-6 * scale, "actuator column {col}: {err} (scale {scale})");
        }
        assert_eq!(jac.f, model.derivative(&x, &act, &v_c));
    }

    #[test]
    fn body_rates_jacobian_matches_central_differences() {
        let rates = Vector3::new(0.3, -0.2, 0.5);
        let att = |phi: f64, theta: f64| Attitude::new(phi, theta, 0.7);
        let (phi, theta, h) = (0.3, -0.4, 1e-6);
        let j = att(phi, theta).body_rates_jacobian(&rates);
        let d_phi = (att(phi + h, theta).euler_rates_inv() - att(phi - h, theta).euler_rates_inv()) * rates / (2.0 * h);
        let d_theta =
            (att(phi, theta + h).euler_rates_inv() - att(phi, theta - h).euler_rates_inv()) * rates / (2.0 * h);
        assert!(
            (j.column(0) - d_phi).norm() < 1e-9 && (j.column(1) - d_theta).norm() < 1e-9 && j.column(2).norm() == 0.0
        );
    }
}
