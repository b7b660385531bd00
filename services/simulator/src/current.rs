//! Ocean current fields V_c(x, y, z, t) in the earth frame (NED, m/s).

use nalgebra::Vector3;

/// An ocean current field. `velocity` is the water's earth-frame velocity [V_N, V_E, V_D] at the
/// NED position `pos` and simulation time `t`. Implementations must be pure functions of their
/// arguments (seeded fields included) so that runs replay bit for bit.
pub trait CurrentField: Send + Sync {
    fn velocity(&self, pos: &Vector3<f64>, t: f64) -> Vector3<f64>;
}

/// Still water.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NoCurrent;

impl CurrentField for NoCurrent {
    fn velocity(&self, _pos: &Vector3<f64>, _t: f64) -> Vector3<f64> {
        Vector3::zeros()
    }
}

/// A horizontal current of constant `speed` (m/s), flowing toward `direction` (rad, measured
/// from north toward east): the paper's Scenario 1 with 2 m/s toward 30° or 120°.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConstantCurrent {
    pub speed: f64,
    pub direction: f64,
}

impl CurrentField for ConstantCurrent {
    fn velocity(&self, _pos: &Vector3<f64>, _t: f64) -> Vector3<f64> {
        let (s, c) = self.direction.sin_cos();
        Vector3::new(self.speed * c, self.speed * s, 0.0)
    }
}

/// The paper's vortex, Eq. (20): centred at (`north`, `east`), speed
/// V_c = V_max (r / R_v) e^(1 − r / R_v), direction β_c = atan2(E − E_c, N − N_c) + π/2
/// (tangential, clockwise seen from above in NED: toward east when north of the centre).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vortex {
    pub north: f64,
    pub east: f64,
    /// Radius of the peak speed R_v (m).
    pub radius: f64,
    /// Peak speed V_max (m/s), reached at r = R_v.
    pub v_max: f64,
}

impl Default for Vortex {
    /// The paper's Scenario 2: centre (1500, 1200) m, R_v = 500 m, V_max = 2 m/s.
    fn default() -> Self {
        Self { north: 1500.0, east: 1200.0, radius: 500.0, v_max: 2.0 }
    }
}

impl CurrentField for Vortex {
    fn velocity(&self, pos: &Vector3<f64>, _t: f64) -> Vector3<f64> {
        let (dn, de) = (pos[0] - self.north, pos[1] - self.east);
        let rho = dn.hypot(de) / self.radius;
        let speed = self.v_max * rho * (1.0 - rho).exp(); // Eq. (20)
        let beta = de.atan2(dn) + std::f64::consts::FRAC_PI_2; // Eq. (20)
        let (s, c) = beta.sin_cos();
        Vector3::new(speed * c, speed * s, 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_current_flows_toward_its_direction() {
        let c = ConstantCurrent { speed: 2.0, direction: 30f64.to_radians() };
        let v = c.velocity(&Vector3::zeros(), 0.0);
        assert!((v[0] - 2.0 * 30f64.to_radians().cos()).abs() < 1e-15);
        assert!((v[1] - 1.0).abs() < 1e-12);
        assert_eq!(v[2], 0.0);
    }

    #[test]
    fn vortex_is_zero_at_centre_peaks_at_radius_and_is_tangential() {
        let vx = Vortex::default();
        let centre = Vector3::new(vx.north, vx.east, 50.0);
        assert!(vx.velocity(&centre, 0.0).norm() < 1e-15);
        for k in 0..16 {
            let a = k as f64 * std::f64::consts::TAU / 16.0;
            let radial = Vector3::new(a.cos(), a.sin(), 0.0);
            let at_peak = vx.velocity(&(centre + radial * vx.radius), 0.0);
            assert!((at_peak.norm() - vx.v_max).abs() < 1e-12);
            assert!(at_peak.dot(&radial).abs() < 1e-12, "not tangential at {a}");
            // The peak is a maximum along the radius.
            for f in [0.5, 0.9, 1.1, 2.0] {
                assert!(vx.velocity(&(centre + radial * vx.radius * f), 0.0).norm() < vx.v_max);
            }
        }
        // North of the centre the water flows east.
        let north = vx.velocity(&(centre + Vector3::new(100.0, 0.0, 0.0)), 0.0);
        assert!(north[1] > 0.0 && north[0].abs() < 1e-12);
    }
}
