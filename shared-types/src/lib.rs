//! Fixed-layout samples exchanged by eddy's processes over iceoryx2
//! publish/subscribe.
//!
//! One control cycle `k` flows through three samples:
//!
//! ```text
//! simulator --Measurement--> observer --Estimate--> MPC --Command--> simulator
//!           \------------------Measurement--------->/
//! ```
//!
//! and, once the simulator has applied the command, it publishes the cycle's
//! [`Cycle`] record with every stage stamp for the latency tool.
//!
//! Every sample is `#[repr(C)]`, contains only `u32`/`u64`/`f64` scalars and
//! arrays (no heap, no pointers), has no implicit padding bytes and starts
//! with a [`Header`]. Its size and alignment are pinned by compile-time
//! assertions and every field offset by a unit test, so a layout change
//! cannot slip through unnoticed; bump [`LAYOUT_VERSION`] (and the pinned
//! iceoryx2 type names) when you change one on purpose.
//!
//! A receiver should call [`Sample::validate`] on every sample and feed the
//! header's `seq` through a [`SeqGuard`] before using it.

mod command;
mod cycle;
mod estimate;
mod header;
mod measurement;
pub mod validate;

pub use command::{Command, MpcStatus};
pub use cycle::Cycle;
pub use estimate::{Estimate, ObserverKind};
pub use header::{monotonic_ns, Header, StageStamps, LAYOUT_VERSION};
pub use measurement::Measurement;
pub use validate::{SampleError, SeqGuard, MAX_LEAD};

/// Common interface of the samples.
pub trait Sample {
    /// Suffix of the iceoryx2 service name this sample is published on,
    /// e.g. `"measurement"`; the full name is built by the processes.
    const SERVICE: &'static str;

    /// The header shared by all samples.
    fn header(&self) -> &Header;

    /// Mutable header, for stamping the pipeline stages.
    fn header_mut(&mut self) -> &mut Header;

    /// Checks that every value is finite and physically plausible and that
    /// the sample was written with this crate's [`LAYOUT_VERSION`].
    /// Sequence freshness is checked separately by a [`SeqGuard`].
    fn validate(&self) -> Result<(), SampleError>;
}

/// Implements the header accessors of [`Sample`] for a struct with a
/// `header: Header` field.
macro_rules! header_accessors {
    () => {
        fn header(&self) -> &$crate::Header {
            &self.header
        }

        fn header_mut(&mut self) -> &mut $crate::Header {
            &mut self.header
        }
    };
}
pub(crate) use header_accessors;

#[cfg(test)]
mod test_util;

#[cfg(test)]
mod tests {
    use super::*;
    use iceoryx2::prelude::ZeroCopySend;

    /// The pinned iceoryx2 type names carry the layout version, so a
    /// process built against another layout cannot even open the service.
    #[test]
    fn type_names_are_pinned_and_versioned() {
        // SAFETY: `type_name` is only unsafe to implement, not to call.
        let names = unsafe {
            [
                <Measurement as ZeroCopySend>::type_name(),
                <Estimate as ZeroCopySend>::type_name(),
                <Command as ZeroCopySend>::type_name(),
                <Cycle as ZeroCopySend>::type_name(),
            ]
        };
        let prefix = format!("eddy::v{LAYOUT_VERSION}::");
        assert_eq!(
            names.map(|n| n.strip_prefix(&prefix)),
            [Some("Measurement"), Some("Estimate"), Some("Command"), Some("Cycle")]
        );
    }

    /// What `publish_subscribe::<T>()` and `Publisher::loan()` require.
    fn is_iceoryx2_payload<T: core::fmt::Debug + Default + ZeroCopySend>() {}

    #[test]
    fn samples_are_iceoryx2_payloads() {
        is_iceoryx2_payload::<Measurement>();
        is_iceoryx2_payload::<Estimate>();
        is_iceoryx2_payload::<Command>();
        is_iceoryx2_payload::<Cycle>();
    }

    #[test]
    fn service_suffixes_are_distinct() {
        assert_eq!(
            [Measurement::SERVICE, Estimate::SERVICE, Command::SERVICE, Cycle::SERVICE],
            ["measurement", "estimate", "command", "cycle"]
        );
    }
}
