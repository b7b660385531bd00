//! MPC → simulator: the actuator command and how it was computed.

use iceoryx2::prelude::ZeroCopySend;

use crate::validate::{check_flags, check_values, SampleError, ACTUATOR_BOUNDS, DISTURBANCE, WEIGHT};
use crate::{header_accessors, Header, Sample};

/// Outcome of the MPC solve; stored in [`Command::status`].
#[repr(u32)]
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum MpcStatus {
    /// The SQP iteration converged.
    Converged = 0,
    /// Stopped at the SQP iteration limit; `u_c` is the last iterate.
    IterationLimit = 1,
    /// Stopped because the cycle's time budget ran out; `u_c` is the last
    /// iterate.
    TimeBudget = 2,
    /// The solver failed; `u_c` is a fallback.
    Failed = 3,
}

impl TryFrom<u32> for MpcStatus {
    type Error = SampleError;

    fn try_from(value: u32) -> Result<Self, SampleError> {
        match value {
            0 => Ok(Self::Converged),
            1 => Ok(Self::IterationLimit),
            2 => Ok(Self::TimeBudget),
            3 => Ok(Self::Failed),
            _ => Err(SampleError::UnknownVariant { enum_name: "MpcStatus", value }),
        }
    }
}

/// The actuator command of cycle `k`, with solver diagnostics.
#[repr(C)]
#[derive(Copy, Clone, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("eddy::v5::Command")]
pub struct Command {
    pub header: Header,
    /// Commanded thrust (N), stern plane delta_s (rad), rudder delta_r (rad).
    pub u_c: [f64; 3],
    /// [`MpcStatus`] as `u32`.
    pub status: u32,
    /// Bit set of [`Command::FALLBACK_NO_OBSERVER`].
    pub flags: u32,
    /// SQP iterations used this cycle.
    pub sqp_iterations: u32,
    /// Always 0; keeps the layout free of implicit padding.
    pub reserved: u32,
    /// Wall-clock duration of the solve, ns.
    pub solve_ns: u64,
    /// Adaptive state weights used this cycle, per DOF
    /// (x, y, z, phi, theta, psi).
    pub q_v: [f64; 6],
    /// Adaptive input weights used this cycle (thrust, delta_s, delta_r).
    pub r_weight: [f64; 3],
    /// Disturbance the MPC used, earth-frame acceleration per DOF
    /// (m/s², rad/s²); zero under [`Command::FALLBACK_NO_OBSERVER`].
    pub d_hat_used: [f64; 6],
}

impl Command {
    /// No valid estimate was available: the MPC used the measured state and
    /// `d_hat = 0`.
    pub const FALLBACK_NO_OBSERVER: u32 = 1 << 0;
    /// The MPC's QP from its shifted previous plan could not be solved and the cycle started
    /// again from holding the actuators (a cold start).
    pub const COLD_START: u32 = 1 << 1;

    /// The solver outcome.
    pub fn mpc_status(&self) -> Result<MpcStatus, SampleError> {
        MpcStatus::try_from(self.status)
    }
}

impl Sample for Command {
    const SERVICE: &'static str = "command";

    header_accessors!();

    fn validate(&self) -> Result<(), SampleError> {
        self.header.validate()?;
        self.mpc_status()?;
        check_flags("flags", self.flags, Self::FALLBACK_NO_OBSERVER | Self::COLD_START)?;
        check_values("u_c", &self.u_c, &ACTUATOR_BOUNDS)?;
        check_values("q_v", &self.q_v, &[WEIGHT; 6])?;
        check_values("r_weight", &self.r_weight, &[WEIGHT; 3])?;
        check_values("d_hat_used", &self.d_hat_used, &[DISTURBANCE; 6])
    }
}

const _: () = assert!(size_of::<Command>() == 240 && align_of::<Command>() == 8);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::{assert_rejects_bad_values, assert_rejects_foreign_version};
    use core::mem::offset_of;

    fn good() -> Command {
        Command {
            header: Header { seq: 3, sim_time_s: 0.3, ..Header::default() },
            u_c: [120.0, -0.2, 0.3],
            status: MpcStatus::IterationLimit as u32,
            flags: Command::FALLBACK_NO_OBSERVER,
            sqp_iterations: 5,
            reserved: 0,
            solve_ns: 1_200_000,
            q_v: [1.0, 1.0, 10.0, 0.0, 5.0, 2.0],
            r_weight: [1e-3, 0.1, 0.1],
            d_hat_used: [0.0; 6],
        }
    }

    #[test]
    fn layout() {
        assert_eq!(offset_of!(Command, header), 0);
        assert_eq!(offset_of!(Command, u_c), 72);
        assert_eq!(offset_of!(Command, status), 96);
        assert_eq!(offset_of!(Command, flags), 100);
        assert_eq!(offset_of!(Command, sqp_iterations), 104);
        assert_eq!(offset_of!(Command, reserved), 108);
        assert_eq!(offset_of!(Command, solve_ns), 112);
        assert_eq!(offset_of!(Command, q_v), 120);
        assert_eq!(offset_of!(Command, r_weight), 168);
        assert_eq!(offset_of!(Command, d_hat_used), 192);
        assert_eq!(size_of::<Command>(), 240);
    }

    #[test]
    fn good_sample_passes() {
        assert_eq!(good().validate(), Ok(()));
        assert_eq!(Command::default().validate(), Ok(()));
    }

    #[test]
    fn every_value_is_checked() {
        assert_rejects_bad_values(
            good(),
            &[
                ("sim_time_s", |c| core::slice::from_mut(&mut c.header.sim_time_s)),
                ("u_c", |c| &mut c.u_c),
                ("q_v", |c| &mut c.q_v),
                ("r_weight", |c| &mut c.r_weight),
                ("d_hat_used", |c| &mut c.d_hat_used),
            ],
        );
    }

    #[test]
    fn negative_weight_is_rejected() {
        let mut c = good();
        c.r_weight[1] = -0.1;
        assert!(matches!(c.validate(), Err(SampleError::OutOfRange { field: "r_weight", index: 1, .. })));
    }

    #[test]
    fn foreign_version_is_rejected() {
        assert_rejects_foreign_version(good());
    }

    #[test]
    fn mpc_status_round_trips_and_rejects_unknown() {
        use MpcStatus::*;
        for status in [Converged, IterationLimit, TimeBudget, Failed] {
            assert_eq!(MpcStatus::try_from(status as u32), Ok(status));
        }
        let c = Command { status: 4, ..good() };
        assert_eq!(c.validate(), Err(SampleError::UnknownVariant { enum_name: "MpcStatus", value: 4 }));
    }

    #[test]
    fn undefined_flags_are_rejected() {
        let c = Command { flags: 1 << 3, ..good() };
        assert!(matches!(c.validate(), Err(SampleError::UnknownFlags { .. })));
        let defined = Command::FALLBACK_NO_OBSERVER | Command::COLD_START;
        assert_eq!(Command { flags: defined, ..good() }.validate(), Ok(()));
    }
}
