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
    /// Subscribers (and listeners) per service: observer, MPC, latency tool,
    /// recorder and a spare for a restart.
    pub max_subscribers: usize,
    /// Samples a subscriber buffers per publisher; when full, the oldest is
    /// overwritten (safe overflow is always on, so a stalled subscriber never
    /// blocks a publisher). A subscriber asks for its own, up to
    /// `max_subscriber_buffer_size`; the services' own ports take 4 (a
    /// stalled service wakes to at most 4 cycles of backlog).
    pub subscriber_buffer_size: usize,
    /// The largest buffer a subscriber may ask for: [`LISTENER_BUFFER`], the
    /// latency tool's (a listener off the cycle's path that must see every
    /// cycle even when it is descheduled for a while).
    pub max_subscriber_buffer_size: usize,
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
            max_subscriber_buffer_size: LISTENER_BUFFER,
            history_size: 0,
        }
    }
}

/// The buffer of a listener that must lose no sample: 256 cycles, 12.8 s of realtime and
/// at least 0.25 s of the fastest lockstep (about 1 ms a cycle). With 4, a 30 s lockstep run
/// on a loaded host lost cycle records in the latency tool whenever it was descheduled for
/// more than 4 cycles.
pub const LISTENER_BUFFER: usize = 256;

impl StackSettings {
    /// The settings of a listener that must see every sample ([`LISTENER_BUFFER`]).
    pub fn listener() -> Self {
        Self { subscriber_buffer_size: LISTENER_BUFFER, ..Self::default() }
    }
}
