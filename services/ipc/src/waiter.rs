//! Sleeping until one of several inboxes has something.

use core::time::Duration;

use iceoryx2::prelude::{
    ipc, CallbackProgression, SignalHandlingMode, WaitSet, WaitSetAttachmentId, WaitSetBuilder,
};

use crate::error::iceoryx;
use crate::IpcError;

/// iceoryx2's event listener, the part of an [`crate::Inbox`] one waits on.
pub type Listener = iceoryx2::port::listener::Listener<ipc::Service>;

/// Something a [`Waiter`] can wait on.
pub trait Wakeable {
    /// The listener that is notified after every sample.
    fn listener(&self) -> &Listener;
}

/// Which of the inboxes passed to [`Waiter::wait`] were notified, by index.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Fired(u64);

impl Fired {
    /// Whether `inboxes[index]` was notified.
    pub fn contains(self, index: usize) -> bool {
        index < 64 && self.0 & (1 << index) != 0
    }

    /// Nothing was notified: the timeout passed or a signal interrupted the
    /// wait.
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }
}

/// Blocks a thread until one of several inboxes is notified, around an
/// iceoryx2 `WaitSet` (epoll on Linux).
///
/// The inboxes are attached for the duration of one [`Waiter::wait`] call,
/// so between calls the caller has them back for `drain(&mut self)`.
#[derive(Debug)]
pub struct Waiter {
    waitset: WaitSet<ipc::Service>,
}

impl Waiter {
    /// A waiter that, like the node, installs no signal handlers.
    pub fn new() -> Result<Self, IpcError> {
        let waitset = WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(iceoryx("creating a WaitSet"))?;
        Ok(Self { waitset })
    }

    /// Sleeps until at least one of `inboxes` (at most 64) is notified or
    /// `timeout` passes, and returns which were notified. A signal delivered
    /// to the thread ends the wait early with nothing fired, so the caller can
    /// check its own shutdown flag.
    ///
    /// The notified listeners are drained before this returns; otherwise the
    /// level-triggered WaitSet would wake at once again and spin. Drain the
    /// fired inboxes' samples afterwards: a sample that arrives in between
    /// costs at worst one extra, empty wake-up, never a lost one.
    pub fn wait(&self, inboxes: &[&dyn Wakeable], timeout: Duration) -> Result<Fired, IpcError> {
        assert!(inboxes.len() <= 64, "a Waiter watches at most 64 inboxes");
        let guards = inboxes
            .iter()
            .map(|inbox| self.waitset.attach_notification(inbox.listener()))
            .collect::<Result<Vec<_>, _>>()
            .map_err(iceoryx("attaching a listener to the WaitSet"))?;
        let mut fired = Fired::default();
        let mut drained = Ok(0);
        let on_event = |id: WaitSetAttachmentId<ipc::Service>| {
            for (index, guard) in guards.iter().enumerate() {
                if id.has_event_from(guard) {
                    fired.0 |= 1 << index;
                    drained = drained.and(inboxes[index].listener().try_wait(|_| ()));
                }
            }
            CallbackProgression::Continue
        };
        self.waitset
            .wait_and_process_once_with_timeout(on_event, timeout)
            .map_err(iceoryx("waiting on the WaitSet"))?;
        drained.map_err(iceoryx("draining a listener"))?;
        Ok(fired)
    }
}
