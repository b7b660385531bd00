//! Simulator → observer and MPC: the measured vehicle state.

use iceoryx2::prelude::ZeroCopySend;

use crate::validate::{
    check_flags, check_values, SampleError, ACTUATOR_BOUNDS, BODY_VELOCITY_BOUNDS, POSE_BOUNDS, SIM_TIME_S,
};
use crate::{header_accessors, Header, Sample};

/// The vehicle state measured by the simulator at cycle `k`.
#[repr(C)]
#[derive(Copy, Clone, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("eddy::v5::Measurement")]
pub struct Measurement {
    pub header: Header,
    /// Pose eta = (x, y, z, phi, theta, psi) in NED: m, m, m (positive
    /// down), rad, rad, rad. psi may be unwrapped.
    pub eta: [f64; 6],
    /// Body-frame velocity nu = (u, v, w, p, q, r): m/s and rad/s.
    pub nu: [f64; 6],
    /// Velocity through the water ν_r = ν − [R(Θ)ᵀ V_c; 0] (m/s, rad/s), as a DVL's water
    /// track measures it: the velocity of the observer-less MPC, whose still-water model has no
    /// other way to tell its own speed from the current's.
    pub nu_r: [f64; 6],
    /// Actuators actually standing at the sample time: thrust (N), stern
    /// plane delta_s (rad), rudder delta_r (rad).
    pub actuators: [f64; 3],
    /// Bit set of [`Measurement::FAILSAFE`].
    pub flags: u32,
    /// Always 0; keeps the layout free of implicit padding.
    pub reserved: u32,
    /// Per sensor ([`Measurement::DVL`] … [`Measurement::FIX`]): the time (s) since the
    /// newest valid reading the values rest on was taken. 0 with ideal sensors.
    pub sensor_age_s: [f64; 4],
    /// Bit set of the sensors (`1 << Measurement::DVL`, …) with a new valid reading in this
    /// period; all four with ideal sensors.
    pub fresh: u32,
    /// Bit set of the sensors whose reading of this period was not finite: refused, the values
    /// rest on the last good one.
    pub invalid: u32,
    /// Sensor readings refused as not finite since the start.
    pub invalid_readings: u64,
}

impl Measurement {
    /// The simulator is holding/zeroing the actuators because commands from
    /// the MPC are missing.
    pub const FAILSAFE: u32 = 1 << 0;
    /// Index of the Doppler velocity log in `sensor_age_s` and bit of `fresh`, `invalid`.
    pub const DVL: usize = 0;
    /// The attitude and heading reference.
    pub const AHRS: usize = 1;
    /// The pressure depth sensor.
    pub const DEPTH: usize = 2;
    /// The absolute position fix (USBL, GPS).
    pub const FIX: usize = 3;
    /// Every sensor's bit.
    pub const ALL_SENSORS: u32 = 0b1111;
}

impl Sample for Measurement {
    const SERVICE: &'static str = "measurement";

    header_accessors!();

    fn validate(&self) -> Result<(), SampleError> {
        self.header.validate()?;
        check_values("eta", &self.eta, &POSE_BOUNDS)?;
        check_values("nu", &self.nu, &BODY_VELOCITY_BOUNDS)?;
        check_values("nu_r", &self.nu_r, &BODY_VELOCITY_BOUNDS)?;
        check_values("actuators", &self.actuators, &ACTUATOR_BOUNDS)?;
        check_values("sensor_age_s", &self.sensor_age_s, &[SIM_TIME_S; 4])?;
        check_flags("flags", self.flags, Self::FAILSAFE)?;
        check_flags("fresh", self.fresh, Self::ALL_SENSORS)?;
        check_flags("invalid", self.invalid, Self::ALL_SENSORS)
    }
}

const _: () = assert!(size_of::<Measurement>() == 296 && align_of::<Measurement>() == 8);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::{assert_rejects_bad_values, assert_rejects_foreign_version};
    use core::mem::offset_of;

    fn good() -> Measurement {
        Measurement {
            header: Header { seq: 3, sim_time_s: 0.3, ..Header::default() },
            eta: [10.0, -5.0, 30.0, 0.05, -0.1, 7.0],
            nu: [1.5, 0.1, -0.05, 0.01, 0.02, -0.03],
            nu_r: [1.4, -0.3, -0.05, 0.01, 0.02, -0.03],
            actuators: [80.0, 0.1, -0.2],
            flags: Measurement::FAILSAFE,
            reserved: 0,
            sensor_age_s: [0.1, 0.0, 0.05, 7.5],
            fresh: 0b0110,
            invalid: 0b0001,
            invalid_readings: 2,
        }
    }

    #[test]
    fn layout() {
        assert_eq!(offset_of!(Measurement, header), 0);
        assert_eq!(offset_of!(Measurement, eta), 72);
        assert_eq!(offset_of!(Measurement, nu), 120);
        assert_eq!(offset_of!(Measurement, nu_r), 168);
        assert_eq!(offset_of!(Measurement, actuators), 216);
        assert_eq!(offset_of!(Measurement, flags), 240);
        assert_eq!(offset_of!(Measurement, reserved), 244);
        assert_eq!(offset_of!(Measurement, sensor_age_s), 248);
        assert_eq!(offset_of!(Measurement, fresh), 280);
        assert_eq!(offset_of!(Measurement, invalid), 284);
        assert_eq!(offset_of!(Measurement, invalid_readings), 288);
        assert_eq!(size_of::<Measurement>(), 296);
    }

    #[test]
    fn good_sample_passes() {
        assert_eq!(good().validate(), Ok(()));
        assert_eq!(Measurement::default().validate(), Ok(()));
    }

    #[test]
    fn every_value_is_checked() {
        assert_rejects_bad_values(
            good(),
            &[
                ("sim_time_s", |m| core::slice::from_mut(&mut m.header.sim_time_s)),
                ("eta", |m| &mut m.eta),
                ("nu", |m| &mut m.nu),
                ("nu_r", |m| &mut m.nu_r),
                ("actuators", |m| &mut m.actuators),
                ("sensor_age_s", |m| &mut m.sensor_age_s),
            ],
        );
    }

    #[test]
    fn physical_bounds_are_enforced() {
        type Corrupt = fn(&mut Measurement);
        let cases: [(Corrupt, &str, usize); 6] = [
            (|m| m.eta[2] = -2e6, "eta", 2),
            (|m| m.eta[3] = 2e6, "eta", 3),
            (|m| m.nu[0] = 25.0, "nu", 0),
            (|m| m.nu_r[1] = -25.0, "nu_r", 1),
            (|m| m.actuators[0] = -1.0, "actuators", 0),
            (|m| m.actuators[2] = 0.35, "actuators", 2),
        ];
        for (corrupt, name, idx) in cases {
            let mut m = good();
            corrupt(&mut m);
            assert!(
                matches!(m.validate(), Err(SampleError::OutOfRange { field, index, .. }) if field == name && index == idx),
                "{name}[{idx}] accepted: {m:?}"
            );
        }
    }

    #[test]
    fn continuous_angles_and_flights_above_the_surface_pass() {
        // The plant never wraps its angles: a vehicle that rolled over, or turned many
        // times, is still a valid measurement.
        for (i, angle) in [(3, 3.5), (3, -22.6), (4, -3.3), (5, 723.0), (5, -1e5)] {
            let mut m = good();
            m.eta[i] = angle;
            assert_eq!(m.validate(), Ok(()), "eta[{i}] = {angle}");
        }
        // Nor has it a free surface: a buoyant vehicle rises above it.
        let m = Measurement { eta: [0.0, 0.0, -1352.0, 0.0, 0.0, 0.0], ..good() };
        assert_eq!(m.validate(), Ok(()));
    }

    #[test]
    fn foreign_version_is_rejected() {
        assert_rejects_foreign_version(good());
    }

    #[test]
    fn undefined_flags_are_rejected() {
        let m = Measurement { flags: 1 << 7, ..good() };
        assert!(matches!(m.validate(), Err(SampleError::UnknownFlags { .. })));
        for m in [Measurement { fresh: 1 << 4, ..good() }, Measurement { invalid: 1 << 5, ..good() }] {
            assert!(matches!(m.validate(), Err(SampleError::UnknownFlags { .. })), "{m:?}");
        }
        let m = Measurement { sensor_age_s: [0.0, -0.1, 0.0, 0.0], ..good() };
        assert!(matches!(m.validate(), Err(SampleError::OutOfRange { field: "sensor_age_s", index: 1, .. })));
    }
}
