//! The limits every service of the stack is created with.

/// Settings of each of the stack's services (measurement, estimate,
/// command, cycle).
///
/// The supervisor creates the services with these values; every other
/// participant passes the same struct when it opens them, and iceoryx2 then
/// checks them as *minimum requirements*: opening fails
/// (`DoesNotSupportRequestedAmountOfPublishers`, `...MinBufferSize`, ...)
/// if the existing service offers less, and succeeds if it offers more.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StackSettings {
    /// Publishers (and notifiers) per service. The estimate service needs 2
    /// alive at once for an observer hand-over, plus one slot for a
    /// restarted process whose dead predecessor has not been cleaned yet.
    pub max_publishers: usize,
    /// Subscribers (and listeners) per service: two observers (a hand-over),
    /// MPC, supervisor, latency tool, flight recorder, `eddy top`, and a spare
    /// for a restarted process whose dead predecessor is not cleaned yet.
    pub max_subscribers: usize,
    /// Samples a subscriber buffers per publisher; when full, the oldest is
    /// overwritten (safe overflow is always on, so a stalled subscriber never
    /// blocks a publisher).
    pub subscriber_buffer_size: usize,
    /// Samples a listener's subscriber buffers per publisher ([`crate::Transport::listener_inbox`]:
    /// the flight recorder, `eddy top`): off the cycle's path, a listener may be descheduled
    /// for many cycles of a lockstep run without losing a sample. It is the services' maximum
    /// buffer; the cycle's own subscribers take `subscriber_buffer_size` of it.
    pub listener_buffer_size: usize,
    /// Samples a publisher keeps for late subscribers, delivered on the
    /// publisher's next `send` or `update_connections`. The stack's
    /// publishers send every cycle, so 0 (a late subscriber sees the next
    /// sample) costs nothing and never hands anyone a stale sample.
    pub history_size: usize,
}

impl Default for StackSettings {
    fn default() -> Self {
        Self {
            max_publishers: 3,
            max_subscribers: 8,
            subscriber_buffer_size: 4,
            listener_buffer_size: 64,
            history_size: 0,
        }
    }
}
