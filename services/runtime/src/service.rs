//! The one service loop of the stack's processes and the one input screen: each cycle it
//! waits on the service's inboxes, drains them through the service's screens, and sends (with
//! the publication stamp) every output the service has ready. The service crates only
//! configure it: their ports, what they do with a screened sample, what they have to send.

use std::time::Duration;

use eddy_ipc::{Inbox, Outbox, Payload, Waiter, Wakeable};
use eddy_shared_types::{monotonic_ns, Command, Estimate, Measurement};

pub use crate::screen::{Screen, Screened};

use crate::{Fault, Shutdown, POLL};

/// The publication stamp of an output sample.
pub trait Published {
    fn stamp_published(&mut self, ns: u64);
}

impl Published for Estimate {
    fn stamp_published(&mut self, ns: u64) {
        self.header.stamps.estimate_published_ns = ns;
    }
}

impl Published for Command {
    fn stamp_published(&mut self, ns: u64) {
        self.header.stamps.command_published_ns = ns;
    }
}

impl Published for Measurement {
    fn stamp_published(&mut self, ns: u64) {
        self.header.stamps.measurement_published_ns = ns;
    }
}

/// Which inboxes wake the loop (it always drains both).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wake {
    First,
    Second,
    Both,
}

/// What a service does in the loop: two inputs (drained in order, first then second) and one
/// output.
pub trait Service {
    type First: Payload;
    type Second: Payload;
    type Output: Payload + Published + Copy;

    /// Which inboxes to wait on now.
    fn wake(&self) -> Wake;
    /// How long to wait at most now (the loop checks the shutdown flag after it).
    fn wait_limit(&self) -> Duration {
        POLL
    }
    /// A sample of the first input, as drained (the service screens it).
    fn first(&mut self, sample: &Self::First);
    /// A sample of the second input, as drained.
    fn second(&mut self, sample: &Self::Second);
    /// After a drain (and once before the first wait): the next output to send, until none.
    fn next(&mut self) -> Result<Option<Self::Output>, Fault>;
    /// After `out` was sent: an error ends the loop (and the process, with its code).
    fn sent(&mut self, _out: &Self::Output) -> Result<(), Fault> {
        Ok(())
    }
    /// When the loop ends without a fault: what the service prints about its run.
    fn finish(&mut self) {}
}

/// The ports of a service.
pub struct Ports<S: Service> {
    pub first: Inbox<S::First>,
    pub second: Inbox<S::Second>,
    pub output: Outbox<S::Output>,
}

/// Runs `service` until SIGTERM / SIGINT: wait, drain, screen, stamp, send.
pub fn serve<S: Service>(
    service: &mut S,
    ports: &mut Ports<S>,
    waiter: &Waiter,
    shutdown: &Shutdown,
) -> Result<(), Fault> {
    send_ready(service, &mut ports.output)?;
    while !shutdown.requested() {
        ports.first.update_connections().map_err(Fault::transport)?;
        ports.second.update_connections().map_err(Fault::transport)?;
        ports.output.update_connections().map_err(Fault::transport)?;
        let both: [&dyn Wakeable; 2] = [&ports.first, &ports.second];
        let watched = match service.wake() {
            Wake::First => &both[..1],
            Wake::Second => &both[1..],
            Wake::Both => &both[..],
        };
        waiter.wait(watched, service.wait_limit()).map_err(Fault::transport)?;
        ports.first.drain(|s| service.first(s)).map_err(Fault::transport)?;
        ports.second.drain(|s| service.second(s)).map_err(Fault::transport)?;
        send_ready(service, &mut ports.output)?;
    }
    service.finish();
    Ok(())
}

fn send_ready<S: Service>(service: &mut S, output: &mut Outbox<S::Output>) -> Result<(), Fault> {
    while let Some(mut out) = service.next()? {
        out.stamp_published(monotonic_ns());
        output.send(|o| *o = out).map_err(Fault::transport)?;
        service.sent(&out)?;
    }
    Ok(())
}
