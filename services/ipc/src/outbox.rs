//! Sending end of a channel.

use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::ipc;
use iceoryx2::service::port_factory::{publish_subscribe, PortFactory as _};

use crate::channel::{Channel, Payload};
use crate::error::iceoryx;
use crate::IpcError;

/// Publishes samples of `T` and wakes the channel's listeners.
#[derive(Debug)]
pub struct Outbox<T: Payload> {
    publisher: Publisher<ipc::Service, T, ()>,
    notifier: Notifier<ipc::Service>,
    service: publish_subscribe::PortFactory<ipc::Service, T, ()>,
}

impl<T: Payload> Outbox<T> {
    pub(crate) fn new(channel: Channel<T>) -> Result<Self, IpcError> {
        let what = || format!("creating a {} outbox", T::SERVICE);
        Ok(Self {
            publisher: channel.pubsub.publisher_builder().create().map_err(iceoryx(what()))?,
            notifier: channel.event.notifier_builder().create().map_err(iceoryx(what()))?,
            service: channel.pubsub,
        })
    }

    /// How many subscribers the service has now (all processes, this one's included).
    pub fn subscribers(&self) -> usize {
        self.service.dynamic_config().number_of_subscribers()
    }

    /// Loans a `T::default()` sample in shared memory, lets `fill` write it
    /// in place, publishes it to every connected subscriber and notifies
    /// their listeners. The sample is never copied or serialised.
    pub fn send(&mut self, fill: impl FnOnce(&mut T)) -> Result<(), IpcError> {
        let mut sample = self.publisher.loan().map_err(iceoryx("loaning a sample"))?;
        fill(sample.payload_mut());
        sample.send().map_err(iceoryx("sending a sample"))?;
        self.notifier.notify().map_err(iceoryx("notifying listeners"))?;
        Ok(())
    }

    /// Connects to subscribers that appeared since the last call and hands
    /// them the history. `send` does this too; call it every cycle anyway,
    /// so an outbox that was idle connects to a restarted peer before its
    /// next sample.
    pub fn update_connections(&self) -> Result<(), IpcError> {
        self.publisher.update_connections().map_err(iceoryx("updating publisher connections"))?;
        self.notifier.update_connections().map_err(iceoryx("updating notifier connections"))
    }
}
