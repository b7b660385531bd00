//! Receiving end of a channel.

use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::ipc;
use iceoryx2::service::port_factory::{publish_subscribe, PortFactory as _};

use crate::channel::{Channel, Payload};
use crate::error::iceoryx;
use crate::{IpcError, Listener, Wakeable};

/// Receives samples of `T`, with the listener that tells when some arrived.
#[derive(Debug)]
pub struct Inbox<T: Payload> {
    subscriber: Subscriber<ipc::Service, T, ()>,
    listener: Listener,
    service: publish_subscribe::PortFactory<ipc::Service, T, ()>,
}

impl<T: Payload> Inbox<T> {
    /// An inbox that buffers `buffer` samples per publisher (the oldest is overwritten).
    pub(crate) fn new(channel: Channel<T>, buffer: usize) -> Result<Self, IpcError> {
        let what = || format!("creating a {} inbox", T::SERVICE);
        Ok(Self {
            subscriber: channel.pubsub.subscriber_builder().buffer_size(buffer).create().map_err(iceoryx(what()))?,
            listener: channel.event.listener_builder().create().map_err(iceoryx(what()))?,
            service: channel.pubsub,
        })
    }

    /// How many publishers the service has now (all processes).
    pub fn publishers(&self) -> usize {
        self.service.dynamic_config().number_of_publishers()
    }

    /// Calls `f` on every sample received since the last call, reading each
    /// in place in shared memory, and returns how many there were.
    ///
    /// Samples of one publisher come in send order, but each publisher has
    /// its own queue: with two publishers (an observer hand-over) the order
    /// across them is arbitrary, and samples an exited publisher left unread
    /// can still arrive. Select by header fields (`generation`, `seq`), never
    /// by arrival order.
    pub fn drain(&mut self, mut f: impl FnMut(&T)) -> Result<usize, IpcError> {
        let mut count = 0;
        while let Some(sample) = self.subscriber.receive().map_err(iceoryx("receiving a sample"))? {
            f(sample.payload());
            count += 1;
        }
        Ok(count)
    }

    /// Connects to publishers that appeared since the last call. `drain`
    /// does this too; call it every cycle anyway, so an inbox that was idle
    /// is connected to a restarted peer.
    pub fn update_connections(&self) -> Result<(), IpcError> {
        self.subscriber.update_connections().map_err(iceoryx("updating subscriber connections"))
    }
}

impl<T: Payload> Wakeable for Inbox<T> {
    fn listener(&self) -> &Listener {
        &self.listener
    }

    fn has_samples(&self) -> Result<bool, IpcError> {
        self.subscriber.has_samples().map_err(iceoryx("looking for samples"))
    }
}
