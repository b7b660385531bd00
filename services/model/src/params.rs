//! REMUS 100 parameters: every number of `docs/remus100-plant.md`, in one plain struct whose
//! `Default` is the specification. Coefficients keep Prestero's names: `y_uv` is Y_uv, `x_uu` is
//! X_u|u|, `y_uudr` is Y_uuδr, and so on.

/// How the propeller's roll torque K_prop follows the thrust.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PropTorque {
    /// K_prop = k_prop_cruise · T / t_cruise: a propeller's torque grows with its thrust (default).
    Proportional,
    /// K_prop = k_prop_cruise whatever the thrust: the thesis' literal model, for comparison.
    Constant,
}

/// Physical and hydrodynamic parameters of the REMUS 100 (body origin at the centre of buoyancy).
#[derive(Clone, Debug, PartialEq)]
pub struct Remus100Params {
    /// Weight W (N).
    pub weight: f64,
    /// Buoyancy B (N). 306 N (the thesis also prints 308).
    pub buoyancy: f64,
    /// Gravity g (m/s²); the mass is m = W / g.
    pub gravity: f64,
    /// Centre of gravity r_G = [x_G, y_G, z_G] (m).
    pub r_g: [f64; 3],
    /// Centre of buoyancy r_B (m); the body origin, so zero by default.
    pub r_b: [f64; 3],
    /// Principal moments of inertia I_xx, I_yy, I_zz (kg·m²).
    pub inertia: [f64; 3],

    // Added mass (kg, kg·m, kg·m²).
    pub x_udot: f64,
    pub y_vdot: f64,
    pub y_rdot: f64,
    pub z_wdot: f64,
    pub z_qdot: f64,
    pub k_pdot: f64,
    pub m_wdot: f64,
    pub m_qdot: f64,
    pub n_vdot: f64,
    pub n_rdot: f64,

    // Surge: X_u|u|, X_wq, X_qq, X_vr, X_rr.
    pub x_uu: f64,
    pub x_wq: f64,
    pub x_qq: f64,
    pub x_vr: f64,
    pub x_rr: f64,
    // Sway: Y_v|v|, Y_r|r|, Y_uv, Y_ur, Y_wp, Y_pq, Y_uuδr.
    pub y_vv: f64,
    pub y_rr: f64,
    pub y_uv: f64,
    pub y_ur: f64,
    pub y_wp: f64,
    pub y_pq: f64,
    pub y_uudr: f64,
    // Heave: Z_w|w|, Z_q|q|, Z_uw, Z_uq, Z_vp, Z_rp, Z_uuδs.
    pub z_ww: f64,
    pub z_qq: f64,
    pub z_uw: f64,
    pub z_uq: f64,
    pub z_vp: f64,
    pub z_rp: f64,
    pub z_uuds: f64,
    // Roll: K_p|p|.
    pub k_pp: f64,
    // Pitch: M_w|w|, M_q|q|, M_uw, M_uq, M_vp, M_rp, M_uuδs.
    pub m_ww: f64,
    pub m_qq: f64,
    pub m_uw: f64,
    pub m_uq: f64,
    pub m_vp: f64,
    pub m_rp: f64,
    pub m_uuds: f64,
    // Yaw: N_v|v|, N_r|r|, N_uv, N_ur, N_wp, N_pq, N_uuδr.
    pub n_vv: f64,
    pub n_rr: f64,
    pub n_uv: f64,
    pub n_ur: f64,
    pub n_wp: f64,
    pub n_pq: f64,
    pub n_uudr: f64,

    /// Propeller roll torque at cruise thrust (N·m): the thesis' −0.543 N·m.
    pub k_prop_cruise: f64,
    /// The cruise thrust at which `k_prop_cruise` was measured (N).
    pub t_cruise: f64,
    /// How K_prop follows the thrust.
    pub prop_torque: PropTorque,
}

impl Default for Remus100Params {
    fn default() -> Self {
        Self {
            weight: 299.0,
            buoyancy: 306.0,
            gravity: 9.81,
            r_g: [0.0, 0.0, 0.0196],
            r_b: [0.0, 0.0, 0.0],
            inertia: [0.177, 3.45, 3.45],
            x_udot: -0.93,
            y_vdot: -35.5,
            y_rdot: 1.93,
            z_wdot: -35.5,
            z_qdot: -1.93,
            k_pdot: -0.0704,
            m_wdot: -1.93,
            m_qdot: -4.88,
            n_vdot: 1.93,
            n_rdot: -4.88,
            x_uu: -1.62,
            x_wq: -35.5,
            x_qq: -1.93,
            x_vr: 35.5,
            x_rr: -1.93,
            y_vv: -1310.0,
            y_rr: 0.632,
            y_uv: -28.6,
            y_ur: 5.22,
            y_wp: 35.5,
            y_pq: 1.93,
            y_uudr: 9.64,
            z_ww: -131.0,
            z_qq: -0.632,
            z_uw: -28.6,
            z_uq: -5.22,
            z_vp: -35.5,
            z_rp: 1.93,
            z_uuds: -9.64,
            k_pp: -0.130,
            m_ww: 3.18,
            m_qq: -188.0,
            m_uw: 24.0,
            m_uq: -2.0,
            m_vp: -1.93,
            m_rp: 4.86,
            m_uuds: -6.15,
            n_vv: -3.18,
            n_rr: -94.0,
            n_uv: -24.0,
            n_ur: -2.0,
            n_wp: -1.93,
            n_pq: -4.86,
            n_uudr: -6.15,
            k_prop_cruise: -0.543,
            t_cruise: 3.86,
            prop_torque: PropTorque::Proportional,
        }
    }
}

impl Remus100Params {
    /// Mass m = W / g (kg).
    pub fn mass(&self) -> f64 {
        self.weight / self.gravity
    }

    /// dK_prop/dT (N·m/N): the slope of [`Remus100Params::k_prop`].
    pub fn k_prop_slope(&self) -> f64 {
        match self.prop_torque {
            PropTorque::Proportional => self.k_prop_cruise / self.t_cruise,
            PropTorque::Constant => 0.0,
        }
    }

    /// Propeller roll torque K_prop (N·m) at thrust `thrust` (N).
    pub fn k_prop(&self, thrust: f64) -> f64 {
        match self.prop_torque {
            PropTorque::Proportional => self.k_prop_cruise * thrust / self.t_cruise,
            PropTorque::Constant => self.k_prop_cruise,
        }
    }

    /// The roll angle at which the restoring moment balances the propeller torque at `thrust`
    /// in straight, level flight: sin φ = K_prop / (z_G W) (rad). `None` past the largest
    /// righting moment z_G·W.
    pub fn trim_roll(&self, thrust: f64) -> Option<f64> {
        let s = self.k_prop(thrust) / (self.r_g[2] * self.weight);
        (s.abs() <= 1.0).then(|| s.asin())
    }
}
