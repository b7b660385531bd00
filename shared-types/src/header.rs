//! The header every sample starts with, and the clock its stamps use.

use iceoryx2::prelude::ZeroCopySend;

use crate::validate::{check_values, SampleError, SIM_TIME_S};

/// Version of the sample layouts defined in this crate. Every sample carries
/// it in [`Header::layout_version`]; receivers reject any other value.
pub const LAYOUT_VERSION: u32 = 5;

/// When a sample of cycle `k` passed each pipeline stage, in nanoseconds of
/// `CLOCK_MONOTONIC` (see [`monotonic_ns`]), so stamps written by different
/// processes on the same machine can be subtracted directly.
///
/// `0` means "did not pass this stage (yet)". A stage copies the stamps of
/// the sample it reacts to and fills in its own, so the [`crate::Command`]
/// of cycle `k` carries the full measurement-to-actuation history.
#[repr(C)]
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, ZeroCopySend)]
#[type_name("eddy::v5::StageStamps")]
pub struct StageStamps {
    /// Simulator published the [`crate::Measurement`].
    pub measurement_published_ns: u64,
    /// Observer received the measurement.
    pub observer_received_ns: u64,
    /// Observer published the [`crate::Estimate`].
    pub estimate_published_ns: u64,
    /// MPC received the estimate (or, without observer, the measurement).
    pub mpc_received_ns: u64,
    /// MPC published the [`crate::Command`].
    pub command_published_ns: u64,
    /// Simulator received the command.
    pub command_received_ns: u64,
}

/// Identifies a sample: which control cycle, which simulated time, which
/// observer generation and which layout it was written with.
#[repr(C)]
#[derive(Copy, Clone, Debug, PartialEq, ZeroCopySend)]
#[type_name("eddy::v5::Header")]
pub struct Header {
    /// Control cycle `k`, starting at 0. Downstream stages keep the `seq`
    /// of the measurement they are answering.
    pub seq: u64,
    /// Simulated time of the measurement of cycle `k`, seconds.
    pub sim_time_s: f64,
    /// Pipeline timing of this cycle.
    pub stamps: StageStamps,
    /// Generation of the observer that produced the sample; increases with
    /// every observer hand-over. `0` for samples not from an observer.
    pub generation: u32,
    /// Always [`LAYOUT_VERSION`] of the writer.
    pub layout_version: u32,
}

impl Default for Header {
    /// Cycle 0 at time 0, no stamps, generation 0, current layout version.
    fn default() -> Self {
        Self { seq: 0, sim_time_s: 0.0, stamps: StageStamps::default(), generation: 0, layout_version: LAYOUT_VERSION }
    }
}

impl Header {
    /// Checks the layout version and the simulated time.
    pub fn validate(&self) -> Result<(), SampleError> {
        if self.layout_version != LAYOUT_VERSION {
            return Err(SampleError::LayoutVersion { found: self.layout_version, expected: LAYOUT_VERSION });
        }
        check_values("sim_time_s", &[self.sim_time_s], &[SIM_TIME_S])
    }
}

/// Current `CLOCK_MONOTONIC` time in nanoseconds.
///
/// Unlike [`std::time::Instant`], whose value is opaque, this is a plain
/// number on a clock shared by all processes of the machine, so it can be
/// stored in [`StageStamps`] and compared across processes. It never goes
/// backwards and is never 0 in practice (it counts from boot).
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `ts` is a valid, writable timespec for the duration of the call.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    assert_eq!(rc, 0, "clock_gettime(CLOCK_MONOTONIC) failed");
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

const _: () = assert!(size_of::<StageStamps>() == 48 && align_of::<StageStamps>() == 8);
const _: () = assert!(size_of::<Header>() == 72 && align_of::<Header>() == 8);

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::offset_of;

    #[test]
    fn stage_stamps_layout() {
        assert_eq!(offset_of!(StageStamps, measurement_published_ns), 0);
        assert_eq!(offset_of!(StageStamps, observer_received_ns), 8);
        assert_eq!(offset_of!(StageStamps, estimate_published_ns), 16);
        assert_eq!(offset_of!(StageStamps, mpc_received_ns), 24);
        assert_eq!(offset_of!(StageStamps, command_published_ns), 32);
        assert_eq!(offset_of!(StageStamps, command_received_ns), 40);
        assert_eq!(size_of::<StageStamps>(), 48);
    }

    #[test]
    fn header_layout() {
        assert_eq!(offset_of!(Header, seq), 0);
        assert_eq!(offset_of!(Header, sim_time_s), 8);
        assert_eq!(offset_of!(Header, stamps), 16);
        assert_eq!(offset_of!(Header, generation), 64);
        assert_eq!(offset_of!(Header, layout_version), 68);
        assert_eq!(size_of::<Header>(), 72);
    }

    #[test]
    fn default_header_is_valid() {
        assert_eq!(Header::default().layout_version, LAYOUT_VERSION);
        assert_eq!(Header::default().validate(), Ok(()));
    }

    #[test]
    fn bad_sim_time_is_rejected() {
        for t in [f64::NAN, f64::INFINITY, -1.0] {
            let header = Header { sim_time_s: t, ..Header::default() };
            assert!(header.validate().is_err(), "sim_time_s = {t} accepted");
        }
    }

    #[test]
    fn monotonic_ns_is_nonzero_and_monotonic() {
        let a = monotonic_ns();
        let b = monotonic_ns();
        assert!(a > 0 && b >= a);
    }
}
