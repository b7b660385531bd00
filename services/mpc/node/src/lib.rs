//! The MPC service: for every cycle, waits for the measurement and the estimate of that cycle,
//! runs guidance and the adaptive MPC, and sends the command.
//!
//! Estimates are selected by generation, never by arrival order: from the cycle the MPC first
//! sees a newer generation in charge it uses only that one (the observer hand-over). A swap's
//! shadow observer is never used; its announcement names the cycle it takes over at, and
//! from that cycle the MPC waits for the new generation's estimate rather than take the old
//! one's (within the timeout; an abandonment cancels the wait). Without an estimate
//! of the cycle within `--estimate-timeout-ms` (the observer is missing or late) it falls back
//! to the measured state with d̂ = 0, flags the command, and counts it.
//!
//! Every input is screened before it is used: a measurement that fails `Sample::validate`
//! (NaN, Inf, outside the physical bounds, a foreign layout, unknown flags) is refused as
//! invalid, and so is an estimate that is [`Estimate::malformed`] (NaN, Inf, a foreign layout, an
//! unknown kind or flag, an implausible header); a measurement of a finished cycle, or an
//! estimate of a finished cycle or of an older generation, as old. Both are counted and the
//! counts printed when the MPC exits ([`Refused`]); a refused sample changes nothing, the
//! cycle waits for its real inputs.
//!
//! Wake-ups: while the observer serves the cycles, its estimate of a cycle always follows the
//! measurement (it is computed from it), so the MPC sleeps until the estimate alone, one
//! wake-up per cycle. After a fallback it also wakes on measurements, so that the timeout of
//! the next fallback runs from the measurement's arrival.

use std::collections::BTreeMap;
use std::io::Write as _;
use std::time::{Duration, Instant};

use eddy_ipc::{StackSettings, Wakeable};
use eddy_model::kinematics::eta_dot;
use eddy_runtime::{exit, ClockMode, Fault, NodeArgs, Shutdown, POLL};
use eddy_shared_types::{monotonic_ns, Command, Estimate, Measurement, Sample};
use nalgebra::Vector6;

/// Run the MPC service.
#[derive(Clone, Debug, clap::Parser)]
#[command(name = "eddy-mpc", after_long_help = exit::HELP)]
pub struct Args {
    #[command(flatten)]
    pub node: NodeArgs,
    /// How long to wait for the cycle's estimate before falling back to the measured state
    /// (ms) [default: 1000 in lockstep, 10 in realtime]
    #[arg(long)]
    pub estimate_timeout_ms: Option<u64>,
    /// Wall-clock budget of one MPC cycle (ms): no damping level or line-search trial starts
    /// after it, the plan found so far is sent (status TimeBudget); 0: none [default: none in
    /// lockstep, so that runs are reproducible; 30 in realtime, within the 50 ms period]
    #[arg(long)]
    pub time_budget_ms: Option<u64>,
    /// Testing: sleep this long (ms) in every cycle before sending, to inject latency
    #[arg(long, default_value_t = 0)]
    pub inject_delay_ms: u64,
}

pub fn main(args: &Args) -> std::process::ExitCode {
    exit::report("mpc", run(args))
}

fn run(args: &Args) -> Result<(), Fault> {
    let shutdown = Shutdown::install()?;
    let mut config = args.node.mission_config()?;
    let budget_ms = args.time_budget_ms.unwrap_or(match args.node.mode {
        ClockMode::Lockstep => 0,
        ClockMode::Realtime => 30,
    });
    config.mpc.time_budget = (budget_ms > 0).then(|| Duration::from_millis(budget_ms));
    let mut stage = config.controller_stage().map_err(|e| Fault::Config(e.to_string()))?;
    let timeout = Duration::from_millis(args.estimate_timeout_ms.unwrap_or(match args.node.mode {
        ClockMode::Lockstep => 1000,
        ClockMode::Realtime => 10,
    }));
    let transport = args.node.transport()?;
    let settings = StackSettings::default();
    let mut measurements = transport.inbox::<Measurement>(&settings).map_err(Fault::transport)?;
    let mut estimates = transport.inbox::<Estimate>(&settings).map_err(Fault::transport)?;
    let mut commands = transport.outbox::<Command>(&settings).map_err(Fault::transport)?;
    let waiter = args.node.waiter()?;
    let mut cycle = Cycle::default();
    while !shutdown.requested() {
        measurements.update_connections().map_err(Fault::transport)?;
        estimates.update_connections().map_err(Fault::transport)?;
        commands.update_connections().map_err(Fault::transport)?;
        let inboxes: [&dyn Wakeable; 2] = [&estimates, &measurements];
        let watched = if cycle.observed { &inboxes[..1] } else { &inboxes[..] };
        waiter.wait(watched, cycle.wait_limit(timeout)).map_err(Fault::transport)?;
        measurements.drain(|m| cycle.offer_measurement(m)).map_err(Fault::transport)?;
        estimates.drain(|e| cycle.offer_estimate(e)).map_err(Fault::transport)?;
        let Some((m, e, fallback)) = cycle.ready(timeout) else { continue };
        let mut command = stage.process(&m, &e).command;
        if fallback {
            command.flags |= Command::FALLBACK_NO_OBSERVER;
        }
        if args.inject_delay_ms > 0 {
            std::thread::sleep(Duration::from_millis(args.inject_delay_ms));
        }
        command.header.stamps.command_published_ns = monotonic_ns();
        commands.send(|out| *out = command).map_err(Fault::transport)?;
    }
    if let Some(line) = cycle.refused.report() {
        // One write, so that the line is whole among the other processes' exit messages.
        let _ = std::io::stderr().write_all(format!("{line}\n").as_bytes());
    }
    Ok(())
}

/// The inputs the MPC refused.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Refused {
    /// Measurements that failed `Sample::validate`.
    pub invalid_measurements: u64,
    /// Valid measurements of a finished cycle, or not newer than the one waiting.
    pub old_measurements: u64,
    /// Estimates that failed `Sample::validate`.
    pub invalid_estimates: u64,
    /// Valid estimates of a finished cycle, or of an older generation than the one in use.
    pub old_estimates: u64,
}

impl Refused {
    /// The line the MPC prints at its exit when it refused anything:
    /// `mpc: refused inputs: measurements A invalid, B old; estimates C invalid, D old`.
    pub fn report(&self) -> Option<String> {
        (*self != Self::default()).then(|| {
            format!(
                "mpc: refused inputs: measurements {} invalid, {} old; estimates {} invalid, {} old",
                self.invalid_measurements, self.old_measurements, self.invalid_estimates, self.old_estimates
            )
        })
    }
}

/// The cycle being assembled: the newest measurement and the estimates by cycle.
#[derive(Default)]
struct Cycle {
    measurement: Option<(Measurement, Instant)>,
    estimates: BTreeMap<u64, Estimate>,
    generation: u32,
    /// A swap's announced generation and the cycle it takes over at.
    takeover: Option<(u32, u64)>,
    done: Option<u64>,
    /// Whether the last cycle had the observer's estimate (not the fallback).
    observed: bool,
    refused: Refused,
}

impl Cycle {
    fn offer_measurement(&mut self, m: &Measurement) {
        if m.validate().is_err() {
            self.refused.invalid_measurements += 1;
        } else if self.done.is_none_or(|d| m.header.seq > d)
            && self.measurement.is_none_or(|(p, _)| m.header.seq > p.header.seq)
        {
            self.measurement = Some((*m, Instant::now()));
        } else {
            self.refused.old_measurements += 1;
        }
    }

    fn offer_estimate(&mut self, e: &Estimate) {
        if e.malformed() {
            self.refused.invalid_estimates += 1;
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
        if e.header.generation < self.generation || self.done.is_some_and(|d| e.header.seq <= d) {
            self.refused.old_estimates += 1;
            return; // an older observer's, or a finished cycle's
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
        self.estimates.retain(|&s, _| s > seq);
        self.measurement = None;
        self.done = Some(seq);
        self.observed = !fallback;
        Some((m, e, fallback))
    }
}

/// The fallback estimate: the measured state with d̂ = 0.
fn measured_state(m: &Measurement, generation: u32) -> Estimate {
    let x2 = eta_dot(&Vector6::from(m.eta), &Vector6::from(m.nu));
    let mut e = Estimate { z1: m.eta, z2: x2.into(), ..Estimate::default() };
    e.header.generation = generation;
    e
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_refused_line_names_every_count() {
        let r = Refused { invalid_measurements: 1, old_measurements: 22, invalid_estimates: 333, old_estimates: 0 };
        let want = "mpc: refused inputs: measurements 1 invalid, 22 old; estimates 333 invalid, 0 old";
        assert_eq!(r.report().as_deref(), Some(want));
        assert_eq!(Refused::default().report(), None);
    }

    #[test]
    fn invalid_and_old_inputs_are_refused_and_counted() {
        let mut cycle = Cycle::default();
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
        let want = Refused { invalid_measurements: 1, old_measurements: 1, invalid_estimates: 1, old_estimates: 1 };
        assert_eq!(cycle.refused, want);
    }
}
