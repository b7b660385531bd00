//! The MPC's side of the service loop: the cycle's inputs being assembled (the newest
//! measurement, the estimates by cycle, a swap's announced take-over), screened, and the
//! command once they are complete or the estimate's timeout has passed.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use eddy_runtime::screen::MAX_LEAD;
use eddy_runtime::service::{Screen, Service, Wake};
use eddy_runtime::{Fault, POLL};
use eddy_shared_types::{monotonic_ns, Command, Estimate, Measurement};
use eddy_stack::stage::controller::measured_state;
use eddy_stack::stage::ControllerStage;

/// The inputs the MPC refused.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Refused {
    /// Measurements that failed `Sample::validate`.
    pub invalid_measurements: u64,
    /// Valid measurements of a finished cycle, or not newer than the one waiting.
    pub old_measurements: u64,
    /// Valid measurements too far ahead of the newest one taken (`screen::MAX_LEAD`).
    pub ahead_measurements: u64,
    /// Estimates that failed `Sample::validate`.
    pub invalid_estimates: u64,
    /// Valid estimates of a finished cycle, or of an older generation than the one in use.
    pub old_estimates: u64,
    /// Valid estimates too far ahead of the last cycle done.
    pub ahead_estimates: u64,
    /// Times a screen took its stream as it is now after a jump (`screen::RESYNC_SAMPLES`).
    pub resyncs: u64,
}

impl Pending {
    fn refused(&self) -> Refused {
        Refused {
            invalid_measurements: self.measurements.invalid,
            old_measurements: self.measurements.old,
            ahead_measurements: self.measurements.ahead,
            invalid_estimates: self.estimate_screen.invalid,
            old_estimates: self.estimate_screen.old + self.older_estimates,
            ahead_estimates: self.estimate_screen.ahead,
            resyncs: self.measurements.resyncs + self.estimate_screen.resyncs,
        }
    }
}

impl Refused {
    /// The line the MPC prints at its exit when it refused anything:
    /// `mpc: refused inputs: measurements A invalid, B old, C ahead; estimates D invalid, E old,
    /// F ahead; G resyncs`.
    pub fn report(&self) -> Option<String> {
        (*self != Self::default()).then(|| {
            format!(
                "mpc: refused inputs: measurements {} invalid, {} old, {} ahead; estimates {} invalid, {} old, {} ahead; \
                 {} resyncs",
                self.invalid_measurements,
                self.old_measurements,
                self.ahead_measurements,
                self.invalid_estimates,
                self.old_estimates,
                self.ahead_estimates,
                self.resyncs
            )
        })
    }
}

/// The cycle being assembled: the newest measurement and the estimates by cycle.
#[derive(Default)]
struct Pending {
    measurement: Option<(Measurement, Instant)>,
    estimates: BTreeMap<u64, Estimate>,
    generation: u32,
    /// A swap's announced generation and the cycle it takes over at.
    takeover: Option<(u32, u64)>,
    /// Whether the last cycle had the observer's estimate (not the fallback).
    observed: bool,
    /// Measurements: the floor is the newest one taken (waiting, or its cycle done).
    measurements: Screen,
    /// Estimates: the floor is the last cycle done.
    estimate_screen: Screen,
    /// Estimates of an older generation than the one in use.
    older_estimates: u64,
}

impl Pending {
    fn offer_measurement(&mut self, m: &Measurement) {
        if self.measurements.pass(m) {
            self.measurements.done(m.header.seq);
            self.measurement = Some((*m, Instant::now()));
        }
    }

    fn offer_estimate(&mut self, e: &Estimate) {
        if !self.estimate_screen.usable(e) {
            return;
        }
        if !e.in_charge() {
            let announced = e.flags & Estimate::TAKEOVER != 0 && e.header.generation > self.generation;
            let abandoned =
                e.flags & Estimate::ABANDON != 0 && self.takeover.is_some_and(|(g, _)| g == e.header.generation);
            if announced || abandoned {
                self.takeover = announced.then_some((e.header.generation, e.header.seq));
            }
            return; // a shadow's estimate is never used
        }
        if e.header.generation < self.generation {
            self.older_estimates += 1;
            return; // an older observer's
        }
        if !self.estimate_screen.fresh(e.header.seq) {
            return; // a finished cycle's
        }
        if e.header.generation > self.generation {
            self.generation = e.header.generation;
            self.estimates.clear();
            self.takeover = self.takeover.filter(|(g, _)| *g > self.generation);
        }
        self.estimates.insert(e.header.seq, *e);
    }

    /// How long to sleep: until the waiting measurement's fallback is due, at most [`POLL`].
    fn wait_limit(&self, timeout: Duration) -> Duration {
        self.measurement.map_or(POLL, |(_, since)| timeout.saturating_sub(since.elapsed()).min(POLL))
    }

    /// The measurement with its estimate once both are there, or with a fallback estimate once
    /// `timeout` has passed since the measurement arrived.
    fn ready(&mut self, timeout: Duration) -> Option<(Measurement, Estimate, bool)> {
        let (mut m, since) = self.measurement?;
        let seq = m.header.seq;
        let found = self.estimates.get(&seq).copied();
        let fallback = found.is_none();
        let awaited = self.takeover.is_some_and(|(_, at)| seq >= at);
        if (fallback || awaited) && since.elapsed() < timeout {
            return None;
        }
        if awaited {
            self.takeover = None; // the new generation did not come: the old one stays
        }
        let e = found.unwrap_or_else(|| measured_state(&m, self.generation));
        // The command carries every stage's stamps: the measurement's, the observer's, and the
        // moment the MPC had both inputs of the cycle.
        m.header.stamps.observer_received_ns = e.header.stamps.observer_received_ns;
        m.header.stamps.estimate_published_ns = e.header.stamps.estimate_published_ns;
        m.header.stamps.mpc_received_ns = monotonic_ns();
        self.estimates.retain(|&s, _| s > seq && s - seq <= MAX_LEAD);
        self.measurement = None;
        self.estimate_screen.done(seq);
        self.observed = !fallback;
        Some((m, e, fallback))
    }
}

/// The MPC in the service loop: the controller stage and the cycle being assembled.
pub struct Mpc {
    stage: ControllerStage,
    pending: Pending,
    /// How long a measurement waits for its estimate before the fallback.
    timeout: Duration,
    inject_delay: Duration,
}

impl Mpc {
    pub fn new(stage: ControllerStage, timeout: Duration, inject_delay: Duration) -> Self {
        Self { stage, pending: Pending::default(), timeout, inject_delay }
    }
}

/// Wake-ups: while the observer serves the cycles, its estimate of a cycle always follows the
/// measurement (it is computed from it), so the MPC sleeps until the estimate alone, one
/// wake-up per cycle. After a fallback it also wakes on measurements, so that the timeout of
/// the next fallback runs from the measurement's arrival.
impl Service for Mpc {
    type First = Measurement;
    type Second = Estimate;
    type Output = Command;

    fn wake(&self) -> Wake {
        if self.pending.observed {
            Wake::Second
        } else {
            Wake::Both
        }
    }

    fn wait_limit(&self) -> Duration {
        self.pending.wait_limit(self.timeout)
    }

    fn first(&mut self, m: &Measurement) {
        self.pending.offer_measurement(m);
    }

    fn second(&mut self, e: &Estimate) {
        self.pending.offer_estimate(e);
    }

    fn next(&mut self) -> Result<Option<Command>, Fault> {
        let Some((m, e, fallback)) = self.pending.ready(self.timeout) else { return Ok(None) };
        let mut command = self.stage.process(&m, &e).command;
        if fallback {
            command.flags |= Command::FALLBACK_NO_OBSERVER;
        }
        if !self.inject_delay.is_zero() {
            std::thread::sleep(self.inject_delay);
        }
        Ok(Some(command))
    }

    fn finish(&mut self) {
        if let Some(line) = self.pending.refused().report() {
            eddy_runtime::exit::say(&line);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_refused_line_names_every_count() {
        let r = Refused {
            invalid_measurements: 1,
            old_measurements: 22,
            ahead_measurements: 4,
            invalid_estimates: 333,
            old_estimates: 0,
            ahead_estimates: 5,
            resyncs: 6,
        };
        let want =
            "mpc: refused inputs: measurements 1 invalid, 22 old, 4 ahead; estimates 333 invalid, 0 old, 5 ahead; \
                    6 resyncs";
        assert_eq!(r.report().as_deref(), Some(want));
        assert_eq!(Refused::default().report(), None);
    }

    #[test]
    fn invalid_and_old_inputs_are_refused_and_counted() {
        let mut cycle = Pending::default();
        let mut m = Measurement::default();
        m.header.seq = 5;
        let mut bad = m;
        bad.eta[3] = f64::NAN;
        cycle.offer_measurement(&bad);
        assert!(cycle.measurement.is_none(), "a NaN measurement was taken");
        cycle.offer_measurement(&m);
        let mut e = Estimate::default();
        e.header.seq = 5;
        let mut bad = e;
        bad.d_hat[1] = f64::INFINITY;
        cycle.offer_estimate(&bad);
        assert!(cycle.estimates.is_empty(), "an Inf estimate was taken");
        cycle.offer_estimate(&e);
        let (got_m, got_e, fallback) = cycle.ready(Duration::ZERO).expect("the cycle is ready");
        assert_eq!((got_m.header.seq, got_e.header.seq, fallback), (5, 5, false));
        assert!(got_e.d_hat.iter().all(|x| x.is_finite()));
        cycle.offer_measurement(&m); // cycle 5 is done
        cycle.offer_estimate(&e);
        let want = Refused {
            invalid_measurements: 1,
            old_measurements: 1,
            invalid_estimates: 1,
            old_estimates: 1,
            ..Refused::default()
        };
        assert_eq!(cycle.refused(), want);
    }

    #[test]
    fn far_future_inputs_are_refused_and_the_cycle_goes_on() {
        let mut cycle = Pending::default();
        let at = |seq| {
            let mut m = Measurement::default();
            m.header.seq = seq;
            (m, Estimate { header: m.header, ..Estimate::default() })
        };
        for k in 5..8 {
            let (m, e) = at(k);
            let (far_m, far_e) = at(k + 1_000_000);
            cycle.offer_measurement(&m);
            cycle.offer_measurement(&far_m);
            cycle.offer_estimate(&far_e);
            cycle.offer_estimate(&e);
            let (got_m, got_e, fallback) = cycle.ready(Duration::ZERO).expect("the cycle is ready");
            assert_eq!((got_m.header.seq, got_e.header.seq, fallback), (k, k, false));
        }
        let r = cycle.refused();
        // The first far estimate came before any cycle was done: taken, then dropped as out of
        // reach of the cycle done.
        assert_eq!((r.ahead_measurements, r.ahead_estimates, r.resyncs), (3, 2, 0), "{r:?}");
        assert!(cycle.estimates.is_empty(), "{:?}", cycle.estimates.keys());
    }
}
