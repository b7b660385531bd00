//! Observer → MPC: the estimated state and disturbance.

use iceoryx2::prelude::ZeroCopySend;

use crate::validate::{check_flags, check_values, SampleError, DISTURBANCE, EARTH_VELOCITY, POSE_BOUNDS};
use crate::{header_accessors, Header, Sample};

/// Which observer produced an [`Estimate`]; stored in [`Estimate::kind`].
#[repr(u32)]
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum ObserverKind {
    /// No observer.
    None = 0,
    /// Linear extended state observer.
    Leso = 1,
    /// Finite-time extended state observer.
    Fteso = 2,
}

impl TryFrom<u32> for ObserverKind {
    type Error = SampleError;

    fn try_from(value: u32) -> Result<Self, SampleError> {
        match value {
            0 => Ok(Self::None),
            1 => Ok(Self::Leso),
            2 => Ok(Self::Fteso),
            _ => Err(SampleError::UnknownVariant { enum_name: "ObserverKind", value }),
        }
    }
}

/// The observer's estimate for cycle `k`.
///
/// All per-DOF arrays are ordered (x, y, z, phi, theta, psi) in the NED
/// earth frame. `z1`, `z2`, `z3` are the observer's complete state, so a
/// newly started observer (next `header.generation`) can take over from it
/// without a transient.
#[repr(C)]
#[derive(Copy, Clone, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("eddy::v5::Estimate")]
pub struct Estimate {
    pub header: Header,
    /// [`ObserverKind`] as `u32`.
    pub kind: u32,
    /// Bit set of [`Estimate::SHADOW`], [`Estimate::TAKEOVER`] and [`Estimate::ABANDON`]; 0
    /// for an observer in charge.
    pub flags: u32,
    /// Estimated pose eta: m and rad.
    pub z1: [f64; 6],
    /// Estimated earth-frame velocity d(eta)/dt: m/s and rad/s.
    pub z2: [f64; 6],
    /// Estimated lumped disturbance as an earth-frame acceleration:
    /// m/s² and rad/s².
    pub z3: [f64; 6],
    /// Disturbance handed to the MPC: `z3`, possibly low-pass filtered (then it is also the
    /// filter's state, from which a hand-over continues the filter).
    pub d_hat: [f64; 6],
    /// Number of measurements this observer has rejected so far.
    pub rejected_inputs: u64,
}

impl Estimate {
    /// From an observer in shadow: a newer generation that runs beside the one in charge
    /// during a swap and must not be used for control.
    pub const SHADOW: u32 = 1 << 0;
    /// With [`Estimate::SHADOW`]: the shadow's announcement, sent once before its first
    /// estimate. `header.seq` is the cycle its generation takes over at; the state is the one
    /// it resumed from.
    pub const TAKEOVER: u32 = 1 << 1;
    /// With [`Estimate::SHADOW`]: the shadow gives up (its output was invalid) and will not
    /// take over; `header.seq` is the cycle it gave up at.
    pub const ABANDON: u32 = 1 << 2;
    const DEFINED_FLAGS: u32 = Self::SHADOW | Self::TAKEOVER | Self::ABANDON;

    /// Whether an observer in charge published this (no shadow flag).
    pub fn in_charge(&self) -> bool {
        self.flags & Self::SHADOW == 0
    }

    /// Whether this estimate is unusable: `Sample::validate` fails with every finite value of the
    /// observer's state (z1, z2, z3 and d̂) taken as in range. Those plausibility
    /// ranges are not applied: a finite estimate out of them is not corrupt but an observer that
    /// has diverged, and what the controller makes of that is the controller's choice, the same
    /// in the stack as in the in-process `eddy mission` (which the stack equals in lockstep). It
    /// can happen: in a current's start transient the FTESO's roll rate z2[3] comes near the
    /// validation's 100 rad/s (`docs/results.md`, Section 5).
    pub fn malformed(&self) -> bool {
        let mut probe = *self;
        for v in probe.z1.iter_mut().chain(&mut probe.z2).chain(&mut probe.z3).chain(&mut probe.d_hat) {
            if v.is_finite() {
                *v = 0.0;
            }
        }
        probe.validate().is_err()
    }

    /// The observer that produced this estimate.
    pub fn observer_kind(&self) -> Result<ObserverKind, SampleError> {
        ObserverKind::try_from(self.kind)
    }
}

impl Sample for Estimate {
    const SERVICE: &'static str = "estimate";

    header_accessors!();

    fn validate(&self) -> Result<(), SampleError> {
        self.header.validate()?;
        self.observer_kind()?;
        check_flags("flags", self.flags, Self::DEFINED_FLAGS)?;
        check_values("z1", &self.z1, &POSE_BOUNDS)?;
        check_values("z2", &self.z2, &[EARTH_VELOCITY; 6])?;
        check_values("z3", &self.z3, &[DISTURBANCE; 6])?;
        check_values("d_hat", &self.d_hat, &[DISTURBANCE; 6])
    }
}

const _: () = assert!(size_of::<Estimate>() == 280 && align_of::<Estimate>() == 8);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::{assert_rejects_bad_values, assert_rejects_foreign_version};
    use core::mem::offset_of;

    #[test]
    fn a_diverged_estimate_is_not_malformed_a_corrupt_one_is() {
        let e = Estimate { z2: [0.0, 0.0, 0.0, 103.0, 0.0, 0.0], z3: [2e3; 6], ..Estimate::default() };
        assert!(e.validate().is_err() && !e.malformed());
        for bad in [
            Estimate { z3: [f64::NAN; 6], ..e },
            Estimate { d_hat: [0.0, 0.0, 0.0, 0.0, 0.0, f64::NEG_INFINITY], ..e },
            Estimate { kind: 99, ..e },
            Estimate { flags: 1 << 20, ..e },
        ] {
            assert!(bad.malformed(), "{bad:?}");
        }
        let mut foreign = e;
        foreign.header.layout_version += 1;
        let mut timeless = e;
        timeless.header.sim_time_s = -1.0;
        assert!(foreign.malformed() && timeless.malformed());
    }

    fn good() -> Estimate {
        Estimate {
            header: Header { seq: 3, sim_time_s: 0.3, generation: 2, ..Header::default() },
            kind: ObserverKind::Fteso as u32,
            flags: 0,
            z1: [10.0, -5.0, 30.0, 0.05, -0.1, 7.0],
            z2: [1.5, 0.1, -0.05, 0.01, 0.02, -0.03],
            z3: [0.2, -0.1, 0.05, 0.0, 0.01, -0.02],
            d_hat: [0.19, -0.1, 0.05, 0.0, 0.01, -0.02],
            rejected_inputs: 1,
        }
    }

    #[test]
    fn layout() {
        assert_eq!(offset_of!(Estimate, header), 0);
        assert_eq!(offset_of!(Estimate, kind), 72);
        assert_eq!(offset_of!(Estimate, flags), 76);
        assert_eq!(offset_of!(Estimate, z1), 80);
        assert_eq!(offset_of!(Estimate, z2), 128);
        assert_eq!(offset_of!(Estimate, z3), 176);
        assert_eq!(offset_of!(Estimate, d_hat), 224);
        assert_eq!(offset_of!(Estimate, rejected_inputs), 272);
        assert_eq!(size_of::<Estimate>(), 280);
    }

    #[test]
    fn good_sample_passes() {
        assert_eq!(good().validate(), Ok(()));
        assert_eq!(Estimate::default().validate(), Ok(()));
    }

    #[test]
    fn every_value_is_checked() {
        assert_rejects_bad_values(
            good(),
            &[
                ("sim_time_s", |e| core::slice::from_mut(&mut e.header.sim_time_s)),
                ("z1", |e| &mut e.z1),
                ("z2", |e| &mut e.z2),
                ("z3", |e| &mut e.z3),
                ("d_hat", |e| &mut e.d_hat),
            ],
        );
    }

    #[test]
    fn foreign_version_is_rejected() {
        assert_rejects_foreign_version(good());
    }

    #[test]
    fn observer_kind_round_trips_and_rejects_unknown() {
        for kind in [ObserverKind::None, ObserverKind::Leso, ObserverKind::Fteso] {
            assert_eq!(ObserverKind::try_from(kind as u32), Ok(kind));
        }
        let e = Estimate { kind: 3, ..good() };
        assert_eq!(e.validate(), Err(SampleError::UnknownVariant { enum_name: "ObserverKind", value: 3 }));
    }

    #[test]
    fn undefined_flags_are_rejected() {
        let e = Estimate { flags: 1 << 3, ..good() };
        assert!(matches!(e.validate(), Err(SampleError::UnknownFlags { .. })));
    }
}
