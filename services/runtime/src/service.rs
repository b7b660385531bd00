//! The one service loop of the stack's processes and the one input screen: each cycle it
//! waits on the service's inboxes, drains them through the service's screens, and sends (with
//! the publication stamp) every output the service has ready. The service crates only
//! configure it: their ports, what they do with a screened sample, what they have to send.

use std::time::Duration;

use eddy_ipc::{Inbox, Outbox, Payload, Waiter, Wakeable};
use eddy_shared_types::{monotonic_ns, Command, Estimate, Measurement, Sample, SeqGuard};

use crate::{Fault, Shutdown, POLL};

/// Whether a sample is fit to use at all: [`Sample::validate`], for an estimate
/// [`Estimate::malformed`] (an observer's state may leave the plausibility ranges).
pub trait Screened: Sample {
    fn usable(&self) -> bool {
        self.validate().is_ok()
    }
}

impl Screened for Measurement {}
impl Screened for Command {}
impl Screened for Estimate {
    fn usable(&self) -> bool {
        !self.malformed()
    }
}

/// The input screen of one inbox: a sample that is not [`Screened::usable`] is refused as
/// invalid, one whose `seq` is not past the floor (the last cycle its service finished with
/// this input, a [`SeqGuard`]) as old; both are counted.
#[derive(Clone, Debug, Default)]
pub struct Screen {
    floor: SeqGuard,
    pub invalid: u64,
    pub old: u64,
}

impl Screen {
    /// A usable sample past the floor; anything else is counted.
    pub fn pass<T: Screened>(&mut self, s: &T) -> bool {
        self.usable(s) && self.fresh(s.header().seq)
    }

    /// Whether `s` is usable; counts it as invalid if not.
    pub fn usable<T: Screened>(&mut self, s: &T) -> bool {
        let ok = s.usable();
        self.invalid += u64::from(!ok);
        ok
    }

    /// Whether `seq` is past the floor; counts it as old if not.
    pub fn fresh(&mut self, seq: u64) -> bool {
        let ok = self.floor.last_seq().is_none_or(|f| seq > f);
        self.old += u64::from(!ok);
        ok
    }

    /// Raises the floor to `seq` (the service is done with that cycle); never lowers it.
    pub fn done(&mut self, seq: u64) {
        if self.floor.last_seq().is_none_or(|f| seq > f) {
            let _ = self.floor.accept(seq);
        }
    }

    /// The floor: the last cycle done, if any.
    pub fn floor(&self) -> Option<u64> {
        self.floor.last_seq()
    }

    /// Samples refused so far.
    pub fn refused(&self) -> u64 {
        self.invalid + self.old
    }
}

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_screen_refuses_invalid_and_old_samples() {
        let mut screen = Screen::default();
        let mut m = Measurement::default();
        m.header.seq = 4;
        assert!(screen.pass(&m));
        screen.done(4);
        assert!(!screen.pass(&m), "cycle 4 is done");
        m.header.seq = 5;
        m.eta[0] = f64::NAN;
        assert!(!screen.pass(&m));
        screen.done(2); // never lowers the floor
        assert_eq!((screen.invalid, screen.old, screen.floor()), (1, 1, Some(4)));
    }
}
