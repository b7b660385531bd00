//! The paper's metrics: cross-track RMSE and IAE, depth RMSE, and the energy index of
//! Eqs. (17)–(19), with the flight quality on straight legs ([`crate::steady`]). Pure
//! accumulation, one sample per control period.

use serde::{Deserialize, Serialize};

use crate::steady::{Steadiness, SteadySample, SteadySummary};

/// Constants of the energy metric. The paper prints neither; these defaults are the plant
/// spec's, and every report states the values it used.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EnergyConstants {
    /// Overall propulsion efficiency η_prop.
    pub eta_prop: f64,
    /// Steering conversion factor k_s (J / (rad²·s)).
    pub k_s: f64,
    /// |X_u|u|| (kg/m), the surge drag of Eq. (17).
    pub x_uu: f64,
}

impl Default for EnergyConstants {
    fn default() -> Self {
        Self { eta_prop: 0.3, k_s: 1000.0, x_uu: 1.62 }
    }
}

/// One control period's contribution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MetricSample {
    pub cross_track: f64,
    pub depth_error: f64,
    /// Surge speed through the water u − u_c (m/s).
    pub surge_relative: f64,
    /// The attitude and actuators of the period: the fins for Eq. (18), all of it for the
    /// steadiness metrics.
    pub steady: SteadySample,
}

/// Running sums over a mission.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Metrics {
    energy: EnergyConstants,
    dt: f64,
    steps: u64,
    sum_e2: f64,
    sum_abs_e: f64,
    max_abs_e: f64,
    sum_depth2: f64,
    e_prop: f64,
    e_steer: f64,
    steadiness: Steadiness,
}

/// The totals, in the units of the paper's tables.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MetricsSummary {
    pub steps: u64,
    pub rmse_m: f64,
    pub iae_ms: f64,
    pub max_cross_track_m: f64,
    pub depth_rmse_m: f64,
    pub e_prop_j: f64,
    pub e_steer_rad2s: f64,
    pub e_total_j: f64,
    pub eta_prop: f64,
    pub k_s: f64,
    /// Flight quality on straight legs; absent for a mission too short to have any.
    pub steady: Option<SteadySummary>,
    /// With a sensor suite: the navigation solution against the truth, and the readings lost.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub navigation: Option<NavigationQuality>,
}

/// How the navigation solution the controllers were given stood against the truth over a
/// mission with a sensor suite, and what the sensors lost.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct NavigationQuality {
    /// RMS of the horizontal position error (m).
    pub position_error_rms_m: f64,
    pub position_error_max_m: f64,
    /// RMS of the depth error (m).
    pub depth_error_rms_m: f64,
    /// RMS of the heading error (deg).
    pub heading_error_rms_deg: f64,
    /// Sensor readings refused as not finite (they never reached the observer).
    pub invalid_readings: u64,
    /// DVL pings that gave nothing.
    pub dvl_dropouts: u64,
}

/// Running sums of the navigation errors, one sample per control period.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NavigationErrors {
    steps: u64,
    sum_xy2: f64,
    max_xy: f64,
    sum_z2: f64,
    sum_psi2: f64,
}

impl NavigationErrors {
    /// One period: the true pose and the navigation solution's.
    pub fn push(&mut self, truth: &[f64; 6], nav: &[f64; 6]) {
        let xy = (truth[0] - nav[0]).hypot(truth[1] - nav[1]);
        self.steps += 1;
        self.sum_xy2 += xy * xy;
        self.max_xy = self.max_xy.max(xy);
        self.sum_z2 += (truth[2] - nav[2]).powi(2);
        self.sum_psi2 += (truth[5] - nav[5]).powi(2);
    }

    /// The RMS and maximum errors, with the sensors' counts.
    pub fn summary(&self, invalid_readings: u64, dvl_dropouts: u64) -> NavigationQuality {
        let n = self.steps.max(1) as f64;
        NavigationQuality {
            position_error_rms_m: (self.sum_xy2 / n).sqrt(),
            position_error_max_m: self.max_xy,
            depth_error_rms_m: (self.sum_z2 / n).sqrt(),
            heading_error_rms_deg: (self.sum_psi2 / n).sqrt().to_degrees(),
            invalid_readings,
            dvl_dropouts,
        }
    }
}

impl Metrics {
    pub fn new(energy: EnergyConstants, dt: f64) -> Self {
        Self { energy, dt, steadiness: Steadiness::new(dt), ..Default::default() }
    }

    pub fn push(&mut self, s: &MetricSample) {
        let e = s.cross_track.abs();
        self.steps += 1;
        self.sum_e2 += e * e;
        self.sum_abs_e += e * self.dt;
        self.max_abs_e = self.max_abs_e.max(e);
        self.sum_depth2 += s.depth_error * s.depth_error;
        let p_prop = self.energy.x_uu / self.energy.eta_prop * s.surge_relative.abs().powi(3); // Eq. (17)
        self.e_prop += p_prop * self.dt;
        let (delta_s, delta_r) = (s.steady.delta_s, s.steady.delta_r);
        self.e_steer += (delta_r * delta_r + delta_s * delta_s) * self.dt; // Eq. (18)
        self.steadiness.push(&s.steady);
    }

    pub fn summary(&self) -> MetricsSummary {
        let n = self.steps.max(1) as f64;
        MetricsSummary {
            steps: self.steps,
            rmse_m: (self.sum_e2 / n).sqrt(),
            iae_ms: self.sum_abs_e,
            max_cross_track_m: self.max_abs_e,
            depth_rmse_m: (self.sum_depth2 / n).sqrt(),
            e_prop_j: self.e_prop,
            e_steer_rad2s: self.e_steer,
            e_total_j: self.e_prop + self.energy.k_s * self.e_steer, // Eq. (19)
            eta_prop: self.energy.eta_prop,
            k_s: self.energy.k_s,
            steady: self.steadiness.summary(),
            navigation: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sums_match_hand_computed_values() {
        let mut m = Metrics::new(EnergyConstants::default(), 0.05);
        for e in [3.0, -4.0] {
            m.push(&MetricSample {
                cross_track: e,
                depth_error: 1.0,
                surge_relative: 2.0,
                steady: SteadySample {
                    t: 0.0,
                    segment: 0,
                    psi: 0.0,
                    theta: 0.0,
                    psi_crab: 0.0,
                    delta_s: 0.1,
                    delta_r: -0.2,
                    thrust: 0.0,
                },
            });
        }
        let s = m.summary();
        assert!((s.rmse_m - 12.5f64.sqrt()).abs() < 1e-12);
        assert!((s.iae_ms - 7.0 * 0.05).abs() < 1e-12);
        assert_eq!(s.max_cross_track_m, 4.0);
        assert!((s.depth_rmse_m - 1.0).abs() < 1e-12);
        let p = 1.62 / 0.3 * 8.0;
        assert!((s.e_prop_j - 2.0 * p * 0.05).abs() < 1e-12);
        assert!((s.e_steer_rad2s - 2.0 * 0.05 * 0.05).abs() < 1e-12);
        assert!((s.e_total_j - (s.e_prop_j + 1000.0 * s.e_steer_rad2s)).abs() < 1e-9);
    }
}
