//! Simulator → latency tool: the record of one finished control cycle.

use iceoryx2::prelude::ZeroCopySend;

use crate::validate::{check_flags, SampleError};
use crate::{header_accessors, Header, Sample};

/// Cycle `k` as the simulator closed it, published right after it applied
/// the cycle's actuator command.
///
/// The header is the one of the [`crate::Command`] the simulator applied,
/// with `command_received_ns` filled in, so it holds all six stage stamps.
/// Without a command in time ([`Cycle::FAILSAFE`]) it is the header of the
/// cycle's [`crate::Measurement`]: only `measurement_published_ns` is set.
#[repr(C)]
#[derive(Copy, Clone, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("eddy::v5::Cycle")]
pub struct Cycle {
    pub header: Header,
    /// Bit set of [`Cycle::FAILSAFE`], [`Cycle::MISSED`], [`Cycle::REALTIME`].
    pub flags: u32,
    /// Always 0; keeps the layout free of implicit padding.
    pub reserved: u32,
}

impl Cycle {
    /// No valid command of the cycle arrived in time; the failsafe acted.
    pub const FAILSAFE: u32 = 1 << 0;
    /// The simulator runs in realtime and the command missed the cycle's
    /// deadline.
    pub const MISSED: u32 = 1 << 1;
    /// The simulator runs in realtime (absolute deadlines), not lockstep.
    pub const REALTIME: u32 = 1 << 2;
    const DEFINED_FLAGS: u32 = Self::FAILSAFE | Self::MISSED | Self::REALTIME;

    /// Whether every bit of `flag` is set.
    pub fn has(&self, flag: u32) -> bool {
        self.flags & flag == flag
    }

    /// Whether the cycle missed its deadline: the one definition, which the simulator writes
    /// (and counts in `run.json`'s `missed_deadlines`) and the latency tool reads. A deadline
    /// exists only in realtime: cycle `k`'s is the end of its period, `k + 1` periods after
    /// the run's epoch, and the cycle missed it when no valid command of cycle `k` had arrived
    /// by then (one that came later is late, and the failsafe flew the period). A cycle merely
    /// longer than the latency tool's budget (possible in lockstep) is not a miss; the tool
    /// counts those apart.
    pub fn missed(&self) -> bool {
        self.has(Self::MISSED)
    }
}

impl Sample for Cycle {
    const SERVICE: &'static str = "cycle";

    header_accessors!();

    fn validate(&self) -> Result<(), SampleError> {
        self.header.validate()?;
        check_flags("flags", self.flags, Self::DEFINED_FLAGS)
    }
}

const _: () = assert!(size_of::<Cycle>() == 80 && align_of::<Cycle>() == 8);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::{assert_rejects_bad_values, assert_rejects_foreign_version};
    use core::mem::offset_of;

    fn good() -> Cycle {
        Cycle {
            header: Header { seq: 3, sim_time_s: 0.15, ..Header::default() },
            flags: Cycle::FAILSAFE | Cycle::MISSED | Cycle::REALTIME,
            reserved: 0,
        }
    }

    #[test]
    fn layout() {
        assert_eq!(offset_of!(Cycle, header), 0);
        assert_eq!(offset_of!(Cycle, flags), 72);
        assert_eq!(offset_of!(Cycle, reserved), 76);
        assert_eq!(size_of::<Cycle>(), 80);
    }

    #[test]
    fn good_sample_passes() {
        assert_eq!(good().validate(), Ok(()));
        assert_eq!(Cycle::default().validate(), Ok(()));
    }

    #[test]
    fn every_value_is_checked() {
        assert_rejects_bad_values(good(), &[("sim_time_s", |c| core::slice::from_mut(&mut c.header.sim_time_s))]);
    }

    #[test]
    fn foreign_version_is_rejected() {
        assert_rejects_foreign_version(good());
    }

    #[test]
    fn flags_are_tested_and_undefined_ones_rejected() {
        let c = Cycle { flags: Cycle::REALTIME, ..good() };
        assert!(c.has(Cycle::REALTIME) && !c.has(Cycle::MISSED));
        assert!(!c.has(Cycle::FAILSAFE | Cycle::REALTIME));
        let c = Cycle { flags: 1 << 3, ..good() };
        assert!(matches!(c.validate(), Err(SampleError::UnknownFlags { .. })));
    }
}
