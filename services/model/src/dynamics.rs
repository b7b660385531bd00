//! The REMUS 100 equations of motion, Eq. (3) in Prestero's coefficient form: M ν̇ = Σ forces,
//! with every hydrodynamic term in the velocity relative to the water ν_r = ν − ν_c.

use nalgebra::{Matrix6, Vector3, Vector6};

use crate::actuators::Actuators;
use crate::kinematics::{jacobian, jacobian_dot_nu, Attitude};
use crate::params::Remus100Params;

mod jacobian;
pub use jacobian::DerivativeJacobian;

/// The vehicle model: its parameters with the constant mass matrix and its inverse precomputed.
#[derive(Clone, Debug)]
pub struct Remus100 {
    params: Remus100Params,
    /// M = M_RB + M_A (origin at the centre of buoyancy).
    mass_matrix: Matrix6<f64>,
    mass_inv: Matrix6<f64>,
    /// M_A, for the reaction to the current's acceleration seen in the body frame.
    added_mass: Matrix6<f64>,
}

/// The 12-state x = [η; ν] of the plant.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct State {
    /// η = [x, y, z, φ, θ, ψ]: NED position (m) and ZYX Euler angles (rad).
    pub eta: Vector6<f64>,
    /// ν = [u, v, w, p, q, r]: body-frame velocity (m/s, rad/s).
    pub nu: Vector6<f64>,
}

impl State {
    pub fn position(&self) -> Vector3<f64> {
        self.eta.fixed_rows::<3>(0).into_owned()
    }

    fn add_scaled(&self, d: &State, h: f64) -> State {
        State { eta: self.eta + d.eta * h, nu: self.nu + d.nu * h }
    }

    pub fn is_finite(&self) -> bool {
        self.eta.iter().chain(self.nu.iter()).all(|v| v.is_finite())
    }
}

impl Remus100 {
    pub fn new(params: Remus100Params) -> Self {
        let added_mass = added_mass_matrix(&params);
        let mass_matrix = rigid_body_mass_matrix(&params) + added_mass;
        let mass_inv = mass_matrix.try_inverse().expect("the REMUS 100 mass matrix is positive definite");
        Self { params, mass_matrix, mass_inv, added_mass }
    }

    pub fn params(&self) -> &Remus100Params {
        &self.params
    }

    pub fn mass_matrix(&self) -> &Matrix6<f64> {
        &self.mass_matrix
    }

    /// ν̇ for the state (η, ν), actuators `act` and the earth-frame current `v_c` at the vehicle.
    pub fn nu_dot(&self, x: &State, act: &Actuators, v_c: &Vector3<f64>) -> Vector6<f64> {
        self.nu_dot_at(&Attitude::of(&x.eta), x, act, v_c)
    }

    /// [`Remus100::nu_dot`] with the attitude's sines and cosines given.
    fn nu_dot_at(&self, att: &Attitude, x: &State, act: &Actuators, v_c: &Vector3<f64>) -> Vector6<f64> {
        let nu_c = body_current(att, v_c);
        let nu_r = x.nu - nu_c;
        let forces = self.hydrodynamic_forces(&nu_r, act)
            + self.restoring_forces(att)
            + self.rigid_body_coriolis(&x.nu)
            + self.current_reaction(&x.nu, &nu_c);
        self.mass_inv * forces
    }

    /// ẋ = [J(η) ν; ν̇], the plant's full derivative.
    pub fn derivative(&self, x: &State, act: &Actuators, v_c: &Vector3<f64>) -> State {
        let att = Attitude::of(&x.eta);
        State { eta: att.eta_dot(&x.nu), nu: self.nu_dot_at(&att, x, act, v_c) }
    }

    /// Earth-frame acceleration ẍ1 = η̈ = J̇ ν + J ν̇: the state x2 = η̇ of Eq. (4) differentiated.
    pub fn eta_ddot(&self, x: &State, act: &Actuators, v_c: &Vector3<f64>) -> Vector6<f64> {
        jacobian_dot_nu(&x.eta, &x.nu) + jacobian(&x.eta) * self.nu_dot(x, act, v_c)
    }

    /// The coefficient sums of the plant spec (thesis Appendix B) in ν_r, including the
    /// actuator forces and the propeller torque. Sway and yaw share one set of terms, heave and
    /// pitch another.
    fn hydrodynamic_forces(&self, nu_r: &Vector6<f64>, act: &Actuators) -> Vector6<f64> {
        let c = &self.params;
        let (u, v, w, p, q, r) = (nu_r[0], nu_r[1], nu_r[2], nu_r[3], nu_r[4], nu_r[5]);
        let (ds, dr) = (act.delta_s, act.delta_r);
        let uu = u * u;
        let lateral = [(v, v.abs()), (r, r.abs()), (u, v), (u, r), (w, p), (p, q), (uu, dr)];
        let vertical = [(w, w.abs()), (q, q.abs()), (u, w), (u, q), (v, p), (r, p), (uu, ds)];
        Vector6::new(
            c.x_uu * u * u.abs() + c.x_wq * w * q + c.x_qq * q * q + c.x_vr * v * r + c.x_rr * r * r + act.thrust,
            sum_of_products([c.y_vv, c.y_rr, c.y_uv, c.y_ur, c.y_wp, c.y_pq, c.y_uudr], &lateral),
            sum_of_products([c.z_ww, c.z_qq, c.z_uw, c.z_uq, c.z_vp, c.z_rp, c.z_uuds], &vertical),
            c.k_pp * p * p.abs() + c.k_prop(act.thrust),
            sum_of_products([c.m_ww, c.m_qq, c.m_uw, c.m_uq, c.m_vp, c.m_rp, c.m_uuds], &vertical),
            sum_of_products([c.n_vv, c.n_rr, c.n_uv, c.n_ur, c.n_wp, c.n_pq, c.n_uudr], &lateral),
        )
    }

    /// −g(η): Fossen's restoring forces and moments for W, B, r_G, r_B, on the right-hand side.
    fn restoring_forces(&self, att: &Attitude) -> Vector6<f64> {
        let c = &self.params;
        let (w, b) = (c.weight, c.buoyancy);
        let (sf, cf, st, ct) = (att.sf, att.cf, att.st, att.ct);
        let [xg, yg, zg] = c.r_g;
        let [xb, yb, zb] = c.r_b;
        let (mx, my, mz) = (xg * w - xb * b, yg * w - yb * b, zg * w - zb * b);
        -Vector6::new(
            (w - b) * st,
            -(w - b) * ct * sf,
            -(w - b) * ct * cf,
            -my * ct * cf + mz * ct * sf,
            mz * st + mx * ct * cf,
            -mx * ct * sf - my * st,
        )
    }

    /// The rigid-body Coriolis and centripetal terms in the absolute velocity ν, moved to the
    /// right-hand side (thesis equations of motion with x_G = y_G = 0 kept general in z_G).
    fn rigid_body_coriolis(&self, nu: &Vector6<f64>) -> Vector6<f64> {
        let c = &self.params;
        let m = c.mass();
        let zg = c.r_g[2];
        let [ixx, iyy, izz] = c.inertia;
        let (u, v, w, p, q, r) = (nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]);
        Vector6::new(
            m * (v * r - w * q) - m * zg * p * r,
            m * (w * p - u * r) - m * zg * q * r,
            m * (u * q - v * p) + m * zg * (p * p + q * q),
            -(izz - iyy) * q * r - m * zg * (w * p - u * r),
            -(ixx - izz) * r * p + m * zg * (v * r - w * q),
            -(iyy - ixx) * p * q,
        )
    }

    /// M_A ν̇_c with ν̇_c = [−ω × ν_c; 0]: the added-mass reaction to a current that is constant
    /// in the earth frame but turns in the body frame.
    fn current_reaction(&self, nu: &Vector6<f64>, nu_c: &Vector6<f64>) -> Vector6<f64> {
        let omega = Vector3::new(nu[3], nu[4], nu[5]);
        let lin = -omega.cross(&Vector3::new(nu_c[0], nu_c[1], nu_c[2]));
        self.added_mass * Vector6::new(lin[0], lin[1], lin[2], 0.0, 0.0, 0.0)
    }

    /// One RK4 step of length `h` from `x`, the actuators given as a function of the time since
    /// `t0` and the current as a field evaluated at each stage's position and time.
    pub fn rk4_step(
        &self,
        x: &State,
        t0: f64,
        h: f64,
        act: impl Fn(f64) -> Actuators,
        current: impl Fn(&Vector3<f64>, f64) -> Vector3<f64>,
    ) -> State {
        let f = |s: &State, tau: f64| self.derivative(s, &act(tau), &current(&s.position(), t0 + tau));
        let k1 = f(x, 0.0);
        let k2 = f(&x.add_scaled(&k1, h / 2.0), h / 2.0);
        let k3 = f(&x.add_scaled(&k2, h / 2.0), h / 2.0);
        let k4 = f(&x.add_scaled(&k3, h), h);
        State {
            eta: x.eta + (k1.eta + k2.eta * 2.0 + k3.eta * 2.0 + k4.eta) * (h / 6.0),
            nu: x.nu + (k1.nu + k2.nu * 2.0 + k3.nu * 2.0 + k4.nu) * (h / 6.0),
        }
    }
}

/// Σ k_i a_i b_i over the terms (a_i, b_i), summed left to right as the spec writes them.
fn sum_of_products(k: [f64; 7], terms: &[(f64, f64); 7]) -> f64 {
    let first = k[0] * terms[0].0 * terms[0].1;
    k.iter().zip(terms).skip(1).fold(first, |sum, (k, (a, b))| sum + k * a * b)
}

/// ν_c = [R(Θ)ᵀ V_c; 0, 0, 0]: the earth-frame current `v_c` in the body frame of attitude `att`.
pub fn body_current(att: &Attitude, v_c: &Vector3<f64>) -> Vector6<f64> {
    let lin = att.rotation().transpose() * v_c;
    Vector6::new(lin[0], lin[1], lin[2], 0.0, 0.0, 0.0)
}

fn rigid_body_mass_matrix(c: &Remus100Params) -> Matrix6<f64> {
    let m = c.mass();
    let mzg = m * c.r_g[2];
    let [ixx, iyy, izz] = c.inertia;
    #[rustfmt::skip]
    let mrb = Matrix6::new(
        m,    0.0,  0.0,  0.0,  mzg,  0.0,
        0.0,  m,    0.0, -mzg,  0.0,  0.0,
        0.0,  0.0,  m,    0.0,  0.0,  0.0,
        0.0, -mzg,  0.0,  ixx,  0.0,  0.0,
        mzg,  0.0,  0.0,  0.0,  iyy,  0.0,
        0.0,  0.0,  0.0,  0.0,  0.0,  izz,
    );
    mrb
}

fn added_mass_matrix(c: &Remus100Params) -> Matrix6<f64> {
    #[rustfmt::skip]
    let ma = -Matrix6::new(
        c.x_udot, 0.0,      0.0,      0.0,      0.0,      0.0,
        0.0,      c.y_vdot, 0.0,      0.0,      0.0,      c.y_rdot,
        0.0,      0.0,      c.z_wdot, 0.0,      c.z_qdot, 0.0,
        0.0,      0.0,      0.0,      c.k_pdot, 0.0,      0.0,
        0.0,      0.0,      c.m_wdot, 0.0,      c.m_qdot, 0.0,
        0.0,      c.n_vdot, 0.0,      0.0,      0.0,      c.n_rdot,
    );
    ma
}
