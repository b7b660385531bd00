//! Plausibility checks for received samples: errors, physical bounds and
//! sequence freshness.
//!
//! The bounds are deliberately generous. They are not the vehicle's
//! operating envelope; they only catch corrupt, uninitialised or diverged
//! data (NaN, Inf, a pose on the far side of the planet) before it reaches a
//! controller or an actuator.

/// Why a sample was rejected.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum SampleError {
    /// A value is NaN or infinite.
    #[error("{field}[{index}] is not finite")]
    NonFinite { field: &'static str, index: usize },
    /// A value lies outside its plausible range `min..=max`.
    #[error("{field}[{index}] = {value} outside {min}..={max}")]
    OutOfRange { field: &'static str, index: usize, value: f64, min: f64, max: f64 },
    /// The sample was written with a different layout of this crate.
    #[error("layout version {found}, expected {expected}")]
    LayoutVersion { found: u32, expected: u32 },
    /// The sample is not newer than the last accepted one.
    #[error("stale sample: seq {seq} not newer than last accepted {last_seq}")]
    Stale { seq: u64, last_seq: u64 },
    /// A flag word has bits set that this layout does not define.
    #[error("{field} has undefined bits {bits:#x}")]
    UnknownFlags { field: &'static str, bits: u32 },
    /// A `u32` field does not hold a valid value of its enum.
    #[error("{value} is not a valid {enum_name}")]
    UnknownVariant { enum_name: &'static str, value: u32 },
}

/// Closed range `min..=max` a value must lie in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    pub min: f64,
    pub max: f64,
}

impl Bounds {
    /// `-limit..=limit`.
    pub const fn symmetric(limit: f64) -> Self {
        Self { min: -limit, max: limit }
    }

    /// Checks one value; `field` and `index` name it in the error.
    fn check(self, field: &'static str, index: usize, value: f64) -> Result<(), SampleError> {
        if !value.is_finite() {
            return Err(SampleError::NonFinite { field, index });
        }
        if value < self.min || value > self.max {
            let Self { min, max } = self;
            return Err(SampleError::OutOfRange { field, index, value, min, max });
        }
        Ok(())
    }
}

/// Slack on actuator limits so a command exactly at its limit survives
/// rounding.
pub const ACTUATOR_TOLERANCE: f64 = 1e-9;
/// Nominal maximum propeller thrust, N (thrust is never negative).
pub const THRUST_MAX_N: f64 = 200.0;
/// Nominal maximum stern-plane and rudder deflection: 20 degrees, in rad.
pub const FIN_MAX_RAD: f64 = 20.0_f64.to_radians();

/// Simulated time: 0 s to about 30 years.
pub const SIM_TIME_S: Bounds = Bounds { min: 0.0, max: 1e9 };
/// North and east position x, y: within 1000 km of the origin, m.
pub const POSITION_XY_M: Bounds = Bounds::symmetric(1e6);
/// Depth z (NED, positive down), m: bounded like the horizontal position. The plant has no
/// free surface, so a positively buoyant vehicle (the failsafe's thrust off, or a controller
/// that lost its depth) rises above z = 0 without limit: in 600 s of current120 with
/// leso-mpc it reached z = -1352 m, and a bound of 100 m above the surface rejected those
/// measurements and stalled the stack.
pub const DEPTH_M: Bounds = Bounds::symmetric(1e6);
/// Roll phi, pitch theta and yaw psi, rad.
///
/// The plant integrates its Euler angles continuously (never wrapped), so a vehicle that
/// rolls or turns through whole turns reports |phi| or |psi| beyond pi, and the observer's
/// `z1` follows them: a +-pi bound rejected real cycles. The angles are unbounded in
/// principle; 1e6 rad is the longest mission allowed (1e6 s) turning at 1 rad/s all the
/// way (the REMUS 100 turns at a few tenths of that), so the bound only catches corrupt or
/// diverged values, and f64 still resolves such an angle to 1e-10 rad. Measured over 600 s of
/// the nine missions (3 scenarios x 3 controllers): |phi| up to 22.6 rad (vortex, fteso-mpc),
/// |psi| up to 723 rad (current120, leso-mpc).
pub const ANGLE_RAD: Bounds = Bounds::symmetric(1e6);
/// Body-frame linear velocities u, v, w, m/s.
pub const LINEAR_SPEED_MPS: Bounds = Bounds::symmetric(20.0);
/// Body-frame angular rates p, q, r, rad/s.
pub const ANGULAR_RATE_RADPS: Bounds = Bounds::symmetric(20.0);
/// Earth-frame velocities (x, y, z rates in m/s, Euler-angle rates in rad/s)
/// of the observer state `z2`. Wider than the body-frame bounds because the
/// Euler-rate transform amplifies near pitch = ±pi/2.
pub const EARTH_VELOCITY: Bounds = Bounds::symmetric(100.0);
/// Lumped disturbance per DOF as an earth-frame acceleration
/// (m/s² or rad/s²): observer `z3`, `d_hat`, its filter state and the
/// `d_hat` used by the MPC.
pub const DISTURBANCE: Bounds = Bounds::symmetric(1e3);
/// Propeller thrust, N.
pub const THRUST_N: Bounds = Bounds { min: -ACTUATOR_TOLERANCE, max: THRUST_MAX_N + ACTUATOR_TOLERANCE };
/// Stern-plane (delta_s) and rudder (delta_r) deflection, rad.
pub const FIN_RAD: Bounds = Bounds::symmetric(FIN_MAX_RAD + ACTUATOR_TOLERANCE);
/// Adaptive MPC weights `q_v`, `r_weight`: non-negative.
pub const WEIGHT: Bounds = Bounds { min: 0.0, max: 1e9 };

/// Pose eta = (x, y, z, phi, theta, psi), NED.
pub const POSE_BOUNDS: [Bounds; 6] = [POSITION_XY_M, POSITION_XY_M, DEPTH_M, ANGLE_RAD, ANGLE_RAD, ANGLE_RAD];
/// Body velocity nu = (u, v, w, p, q, r).
pub const BODY_VELOCITY_BOUNDS: [Bounds; 6] =
    [LINEAR_SPEED_MPS, LINEAR_SPEED_MPS, LINEAR_SPEED_MPS, ANGULAR_RATE_RADPS, ANGULAR_RATE_RADPS, ANGULAR_RATE_RADPS];
/// Actuators (thrust, delta_s, delta_r).
pub const ACTUATOR_BOUNDS: [Bounds; 3] = [THRUST_N, FIN_RAD, FIN_RAD];

/// Checks that every `values[i]` is finite and within `bounds[i]`.
pub(crate) fn check_values<const N: usize>(
    field: &'static str,
    values: &[f64; N],
    bounds: &[Bounds; N],
) -> Result<(), SampleError> {
    values.iter().zip(bounds).enumerate().try_for_each(|(index, (&value, b))| b.check(field, index, value))
}

/// Checks that `flags` uses only the bits in `defined`.
pub(crate) fn check_flags(field: &'static str, flags: u32, defined: u32) -> Result<(), SampleError> {
    match flags & !defined {
        0 => Ok(()),
        bits => Err(SampleError::UnknownFlags { field, bits }),
    }
}

/// How many cycles past the newest cycle a receiver took a sample may be and still be taken:
/// 100 cycles, 5 s of the 50 ms period. Between two samples a receiver takes, its inputs move
/// on by one cycle, or by a few after a slow cycle (a service buffers 4 samples per
/// publisher); a valid sample further ahead is refused and counted as ahead, so that one
/// sample with a far-future `seq` cannot lift a receiver's floor over every real sample that
/// follows (a stall).
pub const MAX_LEAD: u64 = 100;

/// Rejects samples whose `seq` is not newer than the last accepted one
/// (duplicates, reordering, a restarted publisher replaying old cycles).
/// The first sample is always accepted.
#[derive(Clone, Debug, Default)]
pub struct SeqGuard {
    last_seq: Option<u64>,
    accepted: u64,
    rejected: u64,
    skipped: u64,
}

impl SeqGuard {
    /// Accepts `seq` if it is newer than the last accepted one.
    pub fn accept(&mut self, seq: u64) -> Result<(), SampleError> {
        match self.last_seq {
            Some(last_seq) if seq <= last_seq => {
                self.rejected += 1;
                Err(SampleError::Stale { seq, last_seq })
            }
            last => {
                self.skipped += last.map_or(0, |last| seq - last - 1);
                self.accepted += 1;
                self.last_seq = Some(seq);
                Ok(())
            }
        }
    }

    /// The last accepted `seq`, `None` before the first sample.
    pub fn last_seq(&self) -> Option<u64> {
        self.last_seq
    }

    /// Number of samples accepted so far.
    pub fn accepted(&self) -> u64 {
        self.accepted
    }

    /// Number of stale samples rejected so far.
    pub fn rejected(&self) -> u64 {
        self.rejected
    }

    /// Number of cycles jumped over between accepted samples (lost samples).
    pub fn skipped(&self) -> u64 {
        self.skipped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_reject_non_finite_and_out_of_range() {
        let b = [Bounds::symmetric(1.0); 2];
        assert_eq!(check_values("v", &[1.0, -1.0], &b), Ok(()));
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert_eq!(check_values("v", &[0.0, bad], &b), Err(SampleError::NonFinite { field: "v", index: 1 }));
        }
        assert_eq!(
            check_values("v", &[1.5, 0.0], &b),
            Err(SampleError::OutOfRange { field: "v", index: 0, value: 1.5, min: -1.0, max: 1.0 })
        );
    }

    #[test]
    fn actuator_limits_allow_tolerance_only() {
        let at_limit = [THRUST_MAX_N + 0.5e-9, -FIN_MAX_RAD, FIN_MAX_RAD];
        assert_eq!(check_values("u", &at_limit, &ACTUATOR_BOUNDS), Ok(()));
        for beyond in [
            [-1e-6, 0.0, 0.0],
            [THRUST_MAX_N + 1e-6, 0.0, 0.0],
            [0.0, FIN_MAX_RAD + 1e-6, 0.0],
            [0.0, 0.0, -FIN_MAX_RAD - 1e-6],
        ] {
            assert!(check_values("u", &beyond, &ACTUATOR_BOUNDS).is_err(), "{beyond:?}");
        }
    }

    #[test]
    fn undefined_flag_bits_are_rejected() {
        assert_eq!(check_flags("f", 0b01, 0b01), Ok(()));
        assert_eq!(check_flags("f", 0b11, 0b01), Err(SampleError::UnknownFlags { field: "f", bits: 0b10 }));
    }

    #[test]
    fn seq_guard_accepts_first_and_newer_only() {
        let mut guard = SeqGuard::default();
        assert_eq!(guard.accept(5), Ok(()));
        assert_eq!(guard.accept(6), Ok(()));
        assert_eq!(guard.accept(6), Err(SampleError::Stale { seq: 6, last_seq: 6 }));
        assert_eq!(guard.accept(2), Err(SampleError::Stale { seq: 2, last_seq: 6 }));
        assert_eq!(guard.accept(9), Ok(()));
        assert_eq!(guard.last_seq(), Some(9));
        assert_eq!((guard.accepted(), guard.rejected(), guard.skipped()), (3, 2, 2));
    }

    #[test]
    fn seq_guard_accepts_seq_zero_first() {
        let mut guard = SeqGuard::default();
        assert_eq!(guard.accept(0), Ok(()));
        assert!(guard.accept(0).is_err());
    }
}
