//! What opening an existing service checks: the settings as minimum
//! requirements, and the payload type.

mod common;

use common::RunGuard;
use eddy_ipc::{StackSettings, Transport};
use eddy_shared_types::{Estimate, Header, Sample, SampleError};
use iceoryx2::prelude::ZeroCopySend;
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeCreateError, PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError,
};

/// What opening a service with the wrong type fails with.
const INCOMPATIBLE: PublishSubscribeOpenOrCreateError =
    PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(PublishSubscribeOpenError::IncompatibleTypes);

/// An `Estimate` of another size that kept the type name.
#[repr(C)]
#[derive(Debug, Default, ZeroCopySend)]
#[type_name("eddy::v5::Estimate")]
struct ShorterEstimate {
    header: Header,
    rest: [f64; 8],
}

/// An `Estimate`'s exact size and alignment under another type name.
#[repr(C)]
#[derive(Debug, Default, ZeroCopySend)]
#[type_name("eddy::v6::Estimate")]
struct RenamedEstimate {
    header: Header,
    rest: [u64; (size_of::<Estimate>() - size_of::<Header>()) / 8],
}

macro_rules! estimate_service {
    ($($t:ty),*) => {$(
        impl Sample for $t {
            const SERVICE: &'static str = Estimate::SERVICE;
            fn header(&self) -> &Header {
                &self.header
            }
            fn header_mut(&mut self) -> &mut Header {
                &mut self.header
            }
            fn validate(&self) -> Result<(), SampleError> {
                Ok(())
            }
        }
    )*};
}
estimate_service!(ShorterEstimate, RenamedEstimate);

#[test]
fn settings_are_minimum_requirements_when_opening() {
    let guard = RunGuard::new("open-settings");
    let created = StackSettings::default();
    let supervisor = Transport::new(&guard.run).unwrap();
    let _services = supervisor.create_services(&created).unwrap();
    let transport = Transport::new(&guard.run).unwrap();

    let less = StackSettings {
        max_publishers: 1,
        max_subscribers: 1,
        subscriber_buffer_size: 1,
        max_subscriber_buffer_size: 1,
        history_size: 0,
    };
    transport.inbox::<Estimate>(&less).unwrap();

    let more_publishers = StackSettings { max_publishers: created.max_publishers + 1, ..created };
    let err = transport.inbox::<Estimate>(&more_publishers).unwrap_err();
    assert_eq!(
        err.cause::<PublishSubscribeOpenOrCreateError>(),
        Some(&PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
            PublishSubscribeOpenError::DoesNotSupportRequestedAmountOfPublishers
        )),
        "{err}"
    );

    let err = supervisor.create_services(&created).unwrap_err();
    assert_eq!(err.cause::<PublishSubscribeCreateError>(), Some(&PublishSubscribeCreateError::AlreadyExists), "{err}");
}

#[test]
fn a_different_size_or_type_name_is_incompatible() {
    let guard = RunGuard::new("open-types");
    let settings = StackSettings::default();
    let transport = Transport::new(&guard.run).unwrap();
    let _estimates = transport.outbox::<Estimate>(&settings).unwrap();

    let err = transport.inbox::<ShorterEstimate>(&settings).unwrap_err();
    assert_eq!(err.cause(), Some(&INCOMPATIBLE), "{err}");
    let err = transport.inbox::<RenamedEstimate>(&settings).unwrap_err();
    assert_eq!(err.cause(), Some(&INCOMPATIBLE), "{err}");
}
