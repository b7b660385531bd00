//! A channel: the pub/sub service of one sample type plus the event service
//! of the same name that carries its wake-ups.
//!
//! iceoryx2 can only wait on listeners (event ports), never on subscribers,
//! so every sample is followed by a notification on the twin event service.

use core::fmt::Debug;

use eddy_shared_types::Sample;
use iceoryx2::node::Node;
use iceoryx2::prelude::{ipc, ServiceName, ZeroCopySend};
use iceoryx2::service::port_factory::{event, publish_subscribe};

use crate::error::iceoryx;
use crate::{IpcError, RunName, StackSettings};

/// What can travel through a channel: one of the fixed-layout samples of
/// `eddy-shared-types` (all of them qualify).
pub trait Payload: Sample + ZeroCopySend + Debug + Default + 'static {}

impl<T: Sample + ZeroCopySend + Debug + Default + 'static> Payload for T {}

/// Whether a channel must be new (the supervisor) or may already exist.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Opening {
    /// Fail with `AlreadyExists` if the service exists.
    Create,
    /// Open the service, checking `StackSettings` as minimum requirements,
    /// or create it with them if it does not exist yet.
    OpenOrCreate,
}

/// The two services of one sample type. Holding it keeps them alive.
#[derive(Debug)]
pub(crate) struct Channel<T: Payload> {
    pub(crate) pubsub: publish_subscribe::PortFactory<ipc::Service, T, ()>,
    pub(crate) event: event::PortFactory<ipc::Service>,
}

impl<T: Payload> Channel<T> {
    /// Creates or opens `<run>/<T::SERVICE>` on `node`.
    pub(crate) fn open(
        node: &Node<ipc::Service>,
        run: &RunName,
        settings: &StackSettings,
        opening: Opening,
    ) -> Result<Self, IpcError> {
        let name = service_name::<T>(run)?;
        let what = format!("{opening:?} service {name}");
        let pubsub = node
            .service_builder(&name)
            .publish_subscribe::<T>()
            .max_publishers(settings.max_publishers)
            .max_subscribers(settings.max_subscribers)
            .subscriber_max_buffer_size(settings.subscriber_buffer_size.max(settings.listener_buffer_size))
            .history_size(settings.history_size)
            .enable_safe_overflow(true);
        let event = node
            .service_builder(&name)
            .event()
            .max_notifiers(settings.max_publishers)
            .max_listeners(settings.max_subscribers);
        Ok(match opening {
            Opening::Create => Self {
                pubsub: pubsub.create().map_err(iceoryx(&what))?,
                event: event.create().map_err(iceoryx(&what))?,
            },
            Opening::OpenOrCreate => Self {
                pubsub: pubsub.open_or_create().map_err(iceoryx(&what))?,
                event: event.open_or_create().map_err(iceoryx(&what))?,
            },
        })
    }
}

/// `<run>/<T::SERVICE>`, e.g. `trial-7/measurement`.
fn service_name<T: Sample>(run: &RunName) -> Result<ServiceName, IpcError> {
    let name = format!("{run}/{}", T::SERVICE);
    ServiceName::new(&name).map_err(iceoryx(format!("service name {name:?}")))
}
