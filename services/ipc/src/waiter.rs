//! Sleeping until one of several inboxes has something.

use core::time::Duration;
use std::cell::{Cell, RefCell};
use std::time::Instant;

use iceoryx2::prelude::{ipc, CallbackProgression, SignalHandlingMode, WaitSet, WaitSetAttachmentId, WaitSetBuilder};

use crate::error::iceoryx;
use crate::IpcError;

/// iceoryx2's event listener, the part of an [`crate::Inbox`] one waits on.
pub type Listener = iceoryx2::port::listener::Listener<ipc::Service>;

/// Something a [`Waiter`] can wait on.
pub trait Wakeable {
    /// The listener that is notified after every sample.
    fn listener(&self) -> &Listener;
    /// Whether samples are waiting (a look into shared memory, no system call).
    fn has_samples(&self) -> Result<bool, IpcError>;
}

/// How a [`Waiter`] waits.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum WaitMode {
    /// Learn when the next sample is due and sleep in the kernel until shortly before it, then
    /// poll shared memory for at most [`MAX_POLL`], then sleep again until notified: a sample
    /// that comes when predicted costs a hot hop instead of a kernel wake-up, and the core is
    /// busy only around the moments samples are due. The moment is predicted two ways, from
    /// the last arrival (a periodic stream: realtime) and from the start of the wait (the
    /// answer to what was just sent: lockstep), and the one that predicted the last arrivals
    /// better is used; so in lockstep a service polls briefly after it sent, then blocks.
    /// Each inbox has its own predictions (the MPC's estimate follows its measurement), and
    /// the thread sets its alarm as much earlier as it has been waking late.
    #[default]
    Deadline,
    /// Sleep in the kernel until notified (epoll): no CPU while waiting, and each wake-up costs
    /// the kernel's scheduling latency (measured in `docs/results.md`, Section 2.3).
    Block,
    /// Poll the inboxes' shared memory, yielding the core between polls: a sample is seen within
    /// microseconds, and the waiting process keeps a core busy (it yields it to any other
    /// runnable thread). For lockstep runs, where one process works at a time.
    Spin,
}

impl WaitMode {
    pub fn name(self) -> &'static str {
        match self {
            Self::Deadline => "deadline",
            Self::Block => "block",
            Self::Spin => "spin",
        }
    }
}

impl std::str::FromStr for WaitMode {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "deadline" => Ok(Self::Deadline),
            "block" => Ok(Self::Block),
            "spin" => Ok(Self::Spin),
            _ => Err(format!("unknown wait mode `{s}`: use deadline, block or spin")),
        }
    }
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
    mode: WaitMode,
    /// [`WaitMode::Deadline`]: when each inbox's samples came, to predict the next; by the
    /// address of the inbox's listener (a service's inboxes live as long as it does).
    dues: RefCell<Vec<(usize, Due)>>,
    /// [`WaitMode::Deadline`]: how late this thread wakes from a timed sleep (timer slack, an
    /// idle CPU's wake-up), so that it sets its alarm that much earlier.
    late: Cell<Predictor>,
}

impl Waiter {
    /// A blocking waiter that, like the node, installs no signal handlers.
    pub fn new() -> Result<Self, IpcError> {
        Self::with_mode(WaitMode::Block)
    }

    /// A waiter that waits as `mode` says.
    pub fn with_mode(mode: WaitMode) -> Result<Self, IpcError> {
        let waitset = WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(iceoryx("creating a WaitSet"))?;
        Ok(Self { waitset, mode, dues: RefCell::new(Vec::new()), late: Cell::new(Predictor::default()) })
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
    ///
    /// With [`WaitMode::Spin`] the same, polling: an inbox with samples counts as notified;
    /// with [`WaitMode::Deadline`] sleeping, then polling around the predicted arrival.
    pub fn wait(&self, inboxes: &[&dyn Wakeable], timeout: Duration) -> Result<Fired, IpcError> {
        assert!(inboxes.len() <= 64, "a Waiter watches at most 64 inboxes");
        match self.mode {
            WaitMode::Block => self.block(inboxes, timeout),
            WaitMode::Spin => spin(inboxes, timeout),
            WaitMode::Deadline => self.deadline(inboxes, timeout),
        }
    }

    /// [`WaitMode::Deadline`]: for each inbox's predicted arrival in turn, sleep until its poll
    /// window and poll through it; sleep for the rest. Only an inbox with samples counts as
    /// fired: a notification that came after its sample was seen (and drained) is no arrival.
    fn deadline(&self, inboxes: &[&dyn Wakeable], timeout: Duration) -> Result<Fired, IpcError> {
        let now = Instant::now();
        let until = now + timeout;
        let mut dues = self.dues.borrow_mut();
        let (mut slots, mut windows) = ([0; 64], [None; 64]);
        for (k, inbox) in inboxes.iter().enumerate() {
            slots[k] = slot(&mut dues, *inbox, now);
            windows[k] = dues[slots[k]].1.window();
        }
        let windows = &mut windows[..inboxes.len()];
        windows.sort_unstable_by_key(|w| w.map(|(open, _)| open));
        let mut fired = poll(inboxes)?;
        for &(open, close) in windows.iter().flatten() {
            let close = close.min(until);
            if !fired.is_empty() {
                break;
            }
            if open > Instant::now() {
                fired = self.sleep_until(inboxes, open.min(close))?;
            }
            let left = close.saturating_duration_since(Instant::now());
            if fired.is_empty() && !left.is_zero() {
                fired = spin(inboxes, left)?;
            }
        }
        if fired.is_empty() {
            fired = self.block_for_samples(inboxes, until)?;
        }
        let at = Instant::now();
        for (k, &i) in slots[..inboxes.len()].iter().enumerate() {
            if fired.contains(k) {
                dues[i].1.arrived(at);
            }
        }
        Ok(fired)
    }

    /// Sleeps until `at` unless samples come first, waking as early as this thread tends to
    /// wake late: on the WaitSet for the whole milliseconds (its epoll timeout is in ms,
    /// rounded up, which would overshoot a sub-ms poll window), then on a precise timer.
    fn sleep_until(&self, inboxes: &[&dyn Wakeable], at: Instant) -> Result<Fired, IpcError> {
        let mut late = self.late.get();
        let early = late.mean.map_or(Duration::ZERO, |m| Duration::from_nanos((m + 2.0 * late.error) as u64));
        let alarm = at.checked_sub(early.min(MAX_POLL / 2)).unwrap_or(at);
        let whole = Duration::from_millis(alarm.saturating_duration_since(Instant::now()).as_millis() as u64);
        if !whole.is_zero() {
            let fired = self.block_for_samples(inboxes, Instant::now() + whole)?;
            if !fired.is_empty() {
                return Ok(fired);
            }
        }
        let rest = alarm.saturating_duration_since(Instant::now());
        if !rest.is_zero() {
            std::thread::sleep(rest);
            late.learn(Instant::now().saturating_duration_since(alarm));
            self.late.set(late);
        }
        Ok(Fired::default())
    }

    /// Blocks until an inbox notified has samples, `until` passes, or a signal ends the wait.
    fn block_for_samples(&self, inboxes: &[&dyn Wakeable], until: Instant) -> Result<Fired, IpcError> {
        loop {
            let left = until.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Ok(Fired::default());
            }
            let notified = self.block(inboxes, left)?;
            let fired = with_samples(inboxes, notified)?;
            if notified.is_empty() || !fired.is_empty() {
                return Ok(fired);
            }
        }
    }

    fn block(&self, inboxes: &[&dyn Wakeable], timeout: Duration) -> Result<Fired, IpcError> {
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

/// The longest a [`WaitMode::Deadline`] waiter polls in one wait: 1 ms, 2 % of the 50 ms
/// period.
pub const MAX_POLL: Duration = Duration::from_micros(1_000);
/// The least half-width of the poll window around a predicted arrival.
const MIN_MARGIN: Duration = Duration::from_micros(150);

/// The slot of `inbox` in `dues` (added at its first wait), its current wait begun by `now`.
fn slot(dues: &mut Vec<(usize, Due)>, inbox: &dyn Wakeable, now: Instant) -> usize {
    let key = std::ptr::from_ref(inbox.listener()) as usize;
    let i = dues.iter().position(|(k, _)| *k == key).unwrap_or_else(|| {
        dues.push((key, Due::default()));
        dues.len() - 1
    });
    dues[i].1.since.get_or_insert(now);
    i
}

/// When an inbox's samples came, for [`WaitMode::Deadline`]: the gap after the start of a wait
/// and the gap after the previous arrival, each as a moving mean with its mean error.
#[derive(Clone, Copy, Debug, Default)]
struct Due {
    /// When the current wait began (the first call since the last arrival).
    since: Option<Instant>,
    last: Option<Instant>,
    after_wait: Predictor,
    after_arrival: Predictor,
}

/// A moving mean (1/8 weight for the newest) of a gap, and of its absolute error, in ns; an
/// error counts for at most [`MAX_POLL`], so that one outlier (the start, a stall) is soon
/// forgotten.
#[derive(Clone, Copy, Debug, Default)]
struct Predictor {
    mean: Option<f64>,
    error: f64,
}

impl Predictor {
    fn learn(&mut self, gap: Duration) {
        let gap = gap.as_nanos() as f64;
        match self.mean {
            Some(mean) => {
                let error = (gap - mean).abs().min(MAX_POLL.as_nanos() as f64);
                self.error += (error - self.error) / 8.0;
                self.mean = Some(mean + (gap - mean) / 8.0);
            }
            None => self.mean = Some(gap),
        }
    }
}

impl Due {
    /// Files an arrival seen at `at`, which ends the current wait.
    fn arrived(&mut self, at: Instant) {
        if let Some(since) = self.since.take() {
            self.after_wait.learn(at - since);
        }
        if let Some(last) = self.last {
            self.after_arrival.learn(at - last);
        }
        self.last = Some(at);
    }

    /// The poll window around the predicted arrival, by the better predictor: the prediction
    /// ± twice its mean error (at least [`MIN_MARGIN`]), at most [`MAX_POLL`] wide; none before
    /// anything was learnt.
    fn window(&self) -> Option<(Instant, Instant)> {
        let by_wait = self.since.zip(self.after_wait.mean).map(|(s, m)| (s, m, self.after_wait.error));
        let by_arrival = self.last.zip(self.after_arrival.mean).map(|(l, m)| (l, m, self.after_arrival.error));
        let (from, mean, error) = match (by_wait, by_arrival) {
            (Some(w), Some(a)) => {
                if a.2 < w.2 {
                    a
                } else {
                    w
                }
            }
            (w, a) => w.or(a)?,
        };
        let margin = Duration::from_nanos((2.0 * error) as u64).clamp(MIN_MARGIN, MAX_POLL / 2);
        let predicted = from + Duration::from_nanos(mean as u64);
        Some((predicted.checked_sub(margin).unwrap_or(from).max(from), predicted + margin))
    }
}

/// Those of the `notified` inboxes that have samples.
fn with_samples(inboxes: &[&dyn Wakeable], notified: Fired) -> Result<Fired, IpcError> {
    let mut fired = Fired::default();
    for (index, inbox) in inboxes.iter().enumerate() {
        if notified.contains(index) && inbox.has_samples()? {
            fired.0 |= 1 << index;
        }
    }
    Ok(fired)
}

/// One look at the inboxes: those with samples count as notified (their notifications drained).
fn poll(inboxes: &[&dyn Wakeable]) -> Result<Fired, IpcError> {
    let mut fired = Fired::default();
    for (index, inbox) in inboxes.iter().enumerate() {
        if inbox.has_samples()? {
            fired.0 |= 1 << index;
            inbox.listener().try_wait(|_| ()).map_err(iceoryx("draining a listener"))?;
        }
    }
    Ok(fired)
}

/// Polls until an inbox has samples or `timeout` passes. The notifications of the samples found
/// are drained, so that the listeners' queues stay short (a notification that comes after its
/// sample was seen is drained at the next find).
fn spin(inboxes: &[&dyn Wakeable], timeout: Duration) -> Result<Fired, IpcError> {
    let started = Instant::now();
    loop {
        let fired = poll(inboxes)?;
        if !fired.is_empty() || started.elapsed() >= timeout {
            return Ok(fired);
        }
        std::thread::yield_now();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: Duration = Duration::from_millis(1);

    #[test]
    fn a_periodic_stream_is_predicted_from_the_last_arrival() {
        let mut due = Due::default();
        let t0 = Instant::now();
        // Arrivals every 50 ms; the waits begin at varying moments after each (the service's
        // own work varies), so the gap after the last arrival is the steady one.
        for (k, work) in [3u32, 20, 7, 31, 12, 25, 5, 18, 9, 27].into_iter().enumerate() {
            let arrival = t0 + 50 * MS * k as u32;
            due.since = Some(arrival.checked_sub(50 * MS - work * MS).unwrap_or(t0));
            due.arrived(arrival);
        }
        let last = t0 + 50 * MS * 9;
        due.since = Some(last + 4 * MS);
        let (open, close) = due.window().expect("learnt");
        let next = last + 50 * MS;
        assert!(open <= next && next <= close, "{:?} … {:?} around {:?}", open - last, close - last, next - last);
        assert!(close - open <= MAX_POLL, "{:?}", close - open);
    }

    #[test]
    fn an_answer_is_predicted_from_the_start_of_the_wait() {
        let mut due = Due::default();
        let t0 = Instant::now();
        let mut at = t0;
        // Lockstep: the answer comes 150 µs after the wait begins, the cycles take 1 … 9 ms.
        for k in 0..10u32 {
            let since = at + MS * (1 + k % 9);
            at = since + Duration::from_micros(150);
            due.since = Some(since);
            due.arrived(at);
        }
        let since = at + 4 * MS;
        due.since = Some(since);
        let (open, close) = due.window().expect("learnt");
        assert_eq!(open, since, "polls at once after sending");
        assert!(close >= since + Duration::from_micros(150) && close - open <= MAX_POLL, "{:?}", close - open);
    }

    #[test]
    fn nothing_is_predicted_before_an_arrival() {
        assert!(Due::default().window().is_none());
    }
}
