//! The one input screen of the stack's services: what is refused before a service uses a
//! sample, and how a service that follows the simulator's cycles finds them again after a
//! jump (a restart, a long stall) instead of refusing every sample from then on.

use std::time::{Duration, Instant};

use eddy_shared_types::{Command, Estimate, Measurement, Sample};

pub use eddy_shared_types::MAX_LEAD;
/// Refused samples (old or ahead) in a row, each newer than the one before and within
/// [`MAX_LEAD`] of it, after which a following screen takes the stream as it is now.
pub const RESYNC_SAMPLES: u32 = 5;
/// The least time such a run of refused samples must span before a following screen
/// resynchronises: a burst of injected samples arrives within microseconds, a real stream
/// one sample per cycle.
pub const RESYNC_AFTER: Duration = Duration::from_millis(250);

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
/// invalid; one whose `seq` is not past the floor (the last cycle its service finished with
/// this input) as old; one more than [`MAX_LEAD`] past it as ahead. All three are counted.
///
/// A screen (the observer's, the MPC's: they follow the cycles the simulator sets)
/// resynchronises when the stream itself has moved: after [`RESYNC_SAMPLES`] refused samples in a row that follow each other, spanning at least
/// [`RESYNC_AFTER`], with no sample taken in between, it takes the last one and sets the floor
/// under it (counted in `resyncs`). A real stream interleaved with injected samples never
/// does: each sample it takes breaks the run. The simulator's screen
/// ([`Screen::clock_owner`]) never resynchronises: its floor is the cycle it flies.
#[derive(Clone, Debug, Default)]
pub struct Screen {
    floor: Option<u64>,
    owns_clock: bool,
    run: Option<Run>,
    pub invalid: u64,
    pub old: u64,
    pub ahead: u64,
    pub resyncs: u64,
}

/// Refused samples in a row that follow each other.
#[derive(Clone, Copy, Debug)]
struct Run {
    since: Instant,
    last: u64,
    samples: u32,
}

impl Screen {
    /// The screen of the service that sets the cycles (the simulator): it never resynchronises.
    pub fn clock_owner() -> Self {
        Self { owns_clock: true, ..Self::default() }
    }

    /// A usable sample past the floor and within the lead; anything else is counted.
    pub fn pass<T: Screened>(&mut self, s: &T) -> bool {
        self.usable(s) && self.fresh(s.header().seq)
    }

    /// Whether `s` is usable; counts it as invalid if not.
    pub fn usable<T: Screened>(&mut self, s: &T) -> bool {
        let ok = s.usable();
        self.invalid += u64::from(!ok);
        ok
    }

    /// Whether `seq` is past the floor and at most [`MAX_LEAD`] beyond it; counts it as old
    /// or ahead if not (unless it resynchronises the screen).
    pub fn fresh(&mut self, seq: u64) -> bool {
        self.fresh_at(seq, Instant::now())
    }

    fn fresh_at(&mut self, seq: u64, now: Instant) -> bool {
        let Some(floor) = self.floor else {
            self.run = None;
            return true;
        };
        if seq > floor && seq - floor <= MAX_LEAD {
            self.run = None;
            return true;
        }
        if !self.owns_clock && self.resync(seq, now) {
            self.resyncs += 1;
            self.floor = seq.checked_sub(1);
            return true;
        }
        if seq <= floor {
            self.old += 1;
        } else {
            self.ahead += 1;
        }
        false
    }

    /// Files refused `seq` in the current run; whether the run is long enough to resync.
    fn resync(&mut self, seq: u64, now: Instant) -> bool {
        let run = match self.run {
            Some(r) if seq > r.last && seq - r.last <= MAX_LEAD => Run { last: seq, samples: r.samples + 1, ..r },
            _ => Run { since: now, last: seq, samples: 1 },
        };
        let due = run.samples >= RESYNC_SAMPLES && now.duration_since(run.since) >= RESYNC_AFTER;
        self.run = (!due).then_some(run);
        due
    }

    /// Raises the floor to `seq` (the service is done with that cycle); never lowers it.
    pub fn done(&mut self, seq: u64) {
        if self.floor.is_none_or(|f| seq > f) {
            self.floor = Some(seq);
        }
    }

    /// The floor: the last cycle done, if any.
    pub fn floor(&self) -> Option<u64> {
        self.floor
    }

    /// Samples refused so far.
    pub fn refused(&self) -> u64 {
        self.invalid + self.old + self.ahead
    }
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

    #[test]
    fn a_far_future_sample_is_refused_and_the_real_ones_go_on() {
        for mut screen in [Screen::clock_owner(), Screen::default()] {
            screen.done(10);
            let t = Instant::now();
            for (i, far) in [10 + MAX_LEAD + 1, u64::MAX, u64::MAX - 7].into_iter().enumerate() {
                assert!(!screen.fresh_at(far, t), "{far} is ahead");
                let real = 11 + i as u64;
                assert!(screen.fresh_at(real, t + RESYNC_AFTER * i as u32), "the real cycle {real}");
                screen.done(real);
            }
            assert!(screen.fresh_at(13 + MAX_LEAD, t), "the lead is inclusive");
            assert_eq!((screen.ahead, screen.old, screen.resyncs, screen.floor()), (3, 0, 0, Some(13)));
        }
    }

    #[test]
    fn a_burst_of_consecutive_far_samples_does_not_resync() {
        let mut screen = Screen::default();
        screen.done(10);
        let t = Instant::now();
        for i in 0..20 {
            assert!(!screen.fresh_at(1_000_000 + i, t + Duration::from_micros(i)));
        }
        assert!(screen.fresh_at(11, t), "the real stream goes on");
        assert_eq!((screen.ahead, screen.resyncs), (20, 0));
    }

    #[test]
    fn a_following_screen_resyncs_to_a_stream_that_moved() {
        for (start, old) in [(10_000, false), (3, true)] {
            let mut screen = Screen::default();
            screen.done(500);
            let t = Instant::now();
            let period = Duration::from_millis(50);
            let taken: Vec<bool> =
                (0..RESYNC_SAMPLES as u64 + 1).map(|i| screen.fresh_at(start + i, t + period * i as u32)).collect();
            // 5 samples span 200 ms: the sixth (250 ms after the first) resynchronises.
            assert_eq!(taken, [false, false, false, false, false, true], "from {start}");
            screen.done(start + RESYNC_SAMPLES as u64);
            assert_eq!(screen.resyncs, 1);
            assert_eq!(if old { screen.old } else { screen.ahead }, 5);
            assert!(screen.fresh_at(start + 6, t + period * 6));
        }
    }

    #[test]
    fn the_simulators_screen_never_resyncs() {
        let mut screen = Screen::clock_owner();
        screen.done(500);
        let t = Instant::now();
        for i in 0..50 {
            assert!(!screen.fresh_at(3 + i, t + Duration::from_millis(50) * i as u32));
        }
        assert_eq!((screen.old, screen.resyncs), (50, 0));
    }

    #[test]
    fn a_taken_sample_breaks_the_run() {
        let mut screen = Screen::default();
        screen.done(500);
        let t = Instant::now();
        let period = Duration::from_millis(50);
        for i in 0..20u32 {
            assert!(!screen.fresh_at(10_000 + u64::from(i), t + period * i), "injected {i}");
            assert!(screen.fresh_at(501 + u64::from(i), t + period * i), "real {i}");
            screen.done(501 + u64::from(i));
        }
        assert_eq!((screen.ahead, screen.resyncs), (20, 0));
    }
}
